"""Particle shifting: a small drift of each moving particle down the gradient of the particle
concentration, meant to keep a flowing melt's particles from clumping (Lind, Xu, Stansby and Rogers
2012, J. Comput. Phys. 231, 1499; Xu, Stansby and Laurence 2009, J. Comput. Phys. 228, 6703; under the
spot at dx = 25 um, A = 2 left 36 % of the melt within d0/2 of another at 1 ms, against 43 %: docs/flow.md):

    δr_i = -A h |u_i| dt ∇C_i                                             [m]

with C_i = Σ_j V_j W_ij and ∇C_i the marker's (``equations.marker``; it points to where particles
crowd), A = ``FlowOptions.particle_shifting`` (dimensionless, Lind et al. take 2; 0: off), so that
a melt at rest is not shifted. Near the free surface (C_i < 0.99) only the tangential part of ∇C_i is followed, n = ∇C_i/|∇C_i|: its normal part is the surface's
own and would push particles out of the melt (Lind et al. 2012, section 3.3). The shift rides on the
drift as a velocity u_s = δr/dt, so the neighbour list's skin counts it; densities and temperatures
stay with their particles (a shift of a fraction of u dt; the energy audit, which sums particles,
is unchanged).
"""

from __future__ import annotations

import warp as wp

from ..flow import FlowParams
from .phase import moves

__all__ = ["NEAR_SURFACE", "shifting_velocity"]

NEAR_SURFACE = 0.99
"""Below this marker C only the tangential part of ∇C is followed."""

_NEAR = wp.constant(NEAR_SURFACE)


@wp.kernel
def shifting_velocity(
    fp: FlowParams,
    flags: wp.array(dtype=wp.int32),
    phase: wp.array(dtype=wp.int8),
    color: wp.array(dtype=wp.float32),
    color_gradient: wp.array(dtype=wp.vec3),
    velocity: wp.array(dtype=wp.vec3),
    shift: wp.array(dtype=wp.vec3),
):
    """u_s,i = -A h |u_i| ∇C_i [m/s] (tangential near the surface) of every moving particle, 0 elsewhere."""
    i = wp.tid()
    shift[i] = wp.vec3(0.0, 0.0, 0.0)
    if not moves(flags[i], phase[i]):
        return
    g = color_gradient[i]
    if color[i] < _NEAR:
        length = wp.length(g)
        if length <= 0.0:
            return
        n = g / length
        g = g - n * wp.dot(n, g)
    shift[i] = -fp.shifting * wp.length(velocity[i]) * g
