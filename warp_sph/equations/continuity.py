"""The continuity equation (SPEC.md section 2, seed eq. 2.1 with the sign repaired).

    (dρ/dt)_i = ρ_i Σ_j (m_j/ρ_j) (u_i - u_j) · ∇_i W_ij            [kg/(m³ s)]

∇_i W_ij = r_ij W'/r with W' <= 0, so particles approaching each other ((u_i - u_j) · r_ij < 0)
raise the density: a compressing flow compresses. Walls enter with their own velocity (zero), as
in Adami et al. (2012). Non-moving particles keep their density (rate 0).
"""

from __future__ import annotations

import warp as wp

from ..model import KernelParams
from ..neighbors import Neighbors, PairKernel, minimum_image
from ..smoothing import cubic_grad
from .phase import moves

__all__ = ["continuity"]


@wp.func
def _continuity_pair(kp: KernelParams, x: wp.array(dtype=wp.vec3), velocity: wp.array(dtype=wp.vec3),
                     density: wp.array(dtype=wp.float32), mass: wp.array(dtype=wp.float32), xi: wp.vec3,
                     ui: wp.vec3, j: int):
    """Particle j's term of Σ_j (m_j/ρ_j) (u_i - u_j) · ∇_i W_ij [1/s]."""
    d = minimum_image(xi - x[j], kp.period)
    r = wp.length(d)
    if r < kp.support:
        return mass[j] / density[j] * wp.dot(ui - velocity[j], cubic_grad(d, r, kp.inv_h, kp.norm))
    return wp.float32(0.0)


def _make_continuity(query: bool):
    @wp.kernel
    def continuity(
        kp: KernelParams,
        flags: wp.array(dtype=wp.int32),
        phase: wp.array(dtype=wp.int8),
        x: wp.array(dtype=wp.vec3),
        velocity: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=wp.float32),
        mass: wp.array(dtype=wp.float32),
        nb: Neighbors,
        density_rate: wp.array(dtype=wp.float32),
    ):
        """Write dρ/dt [kg/(m³ s)] of every particle (0 for those that do not move)."""
        i = wp.tid()
        if not moves(flags[i], phase[i]):
            density_rate[i] = 0.0
            return
        xi = x[i]
        ui = velocity[i]
        acc = wp.float32(0.0)
        if wp.static(query):
            for j in wp.hash_grid_query(nb.grid, xi, nb.radius):
                if j != i:
                    acc += _continuity_pair(kp, x, velocity, density, mass, xi, ui, j)
        else:
            for k in range(nb.count[i]):
                acc += _continuity_pair(kp, x, velocity, density, mass, xi, ui, nb.index[k, i])
        density_rate[i] = density[i] * acc

    return continuity


continuity = PairKernel(_make_continuity)
