"""Solid particles as a wall for the melt: Adami, Hu and Adams (2012), J. Comput. Phys. 231, 7057.

A particle that does not move (solid, or ``FLAG_FIXED``; ``equations.phase``) is given, from the
moving particles f around it, a pressure and a ghost velocity (their eqs. 22 and 27, wall at rest):

    p_w = (Σ_f p_f W_wf + g · Σ_f ρ_f r_wf W_wf) / Σ_f W_wf          [Pa]
    ũ_w = -Σ_f u_f W_wf / Σ_f W_wf                                   [m/s]

r_wf = r_w - r_f. The pressure holds the melt against gravity without a gap (hydrostatics to
second order); it is clipped at zero, since for wall particles above a free surface (a wall
sticking out of the melt) the hydrostatic extrapolation is a suction that pulls the melt up the
wall (as in Adami et al.'s free-surface cases). The ghost velocity, used only in the viscous term,
places the no-slip condition midway between the last melt and the first wall particle. A wall
particle without moving neighbours gets p = 0 and ũ = 0. For moving particles the ghost velocity is
the velocity itself, so that the viscous kernels read one array.
"""

from __future__ import annotations

import warp as wp

from ..flow import FlowParams
from ..model import KernelParams
from ..neighbors import minimum_image
from ..smoothing import cubic_w
from .phase import moves

__all__ = ["wall_pressure_velocity"]


@wp.kernel
def wall_pressure_velocity(
    kp: KernelParams,
    fp: FlowParams,
    flags: wp.array(dtype=wp.int32),
    phase: wp.array(dtype=wp.int8),
    x: wp.array(dtype=wp.vec3),
    velocity: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=wp.float32),
    nbr_count: wp.array(dtype=wp.int32),
    nbr_index: wp.array2d(dtype=wp.int32),
    pressure: wp.array(dtype=wp.float32),
    viscous_velocity: wp.array(dtype=wp.vec3),
):
    """Wall pressure [Pa] into ``pressure`` and the velocity [m/s] the viscous term sees into
    ``viscous_velocity`` (ghost velocity for walls, own velocity for moving particles)."""
    i = wp.tid()
    if moves(flags[i], phase[i]):
        viscous_velocity[i] = velocity[i]
        return
    xi = x[i]
    weight = wp.float32(0.0)
    p_sum = wp.float32(0.0)
    head = wp.vec3(0.0, 0.0, 0.0)
    u_sum = wp.vec3(0.0, 0.0, 0.0)
    for k in range(nbr_count[i]):
        j = nbr_index[k, i]
        if moves(flags[j], phase[j]):
            d = minimum_image(xi - x[j], kp.period)
            r = wp.length(d)
            if r < kp.support:
                w = cubic_w(r, kp.inv_h, kp.norm)
                weight += w
                p_sum += pressure[j] * w
                head += density[j] * w * d
                u_sum += velocity[j] * w
    if weight > 0.0:
        pressure[i] = wp.max((p_sum + wp.dot(fp.gravity, head)) / weight, 0.0)
        viscous_velocity[i] = -u_sum / weight
    else:
        pressure[i] = 0.0
        viscous_velocity[i] = wp.vec3(0.0, 0.0, 0.0)
