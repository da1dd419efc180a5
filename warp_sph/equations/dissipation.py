"""Viscous dissipation in the melt, per unit mass (SPEC.md section 2), consistent with the Morris
viscosity of ``equations.momentum``:

    Φ_i = -1/2 Σ_j m_j (μ_i + μ_j)/(ρ_i ρ_j) |u_i - u_j|² (r_ij · ∇_i W_ij)/(r_ij² + η²) / M   [W/kg]

Every term is >= 0 (r_ij · ∇_i W_ij = r W' <= 0). Between moving particles Σ_i m_i Φ_i equals the
kinetic energy the viscous forces remove, -Σ_i m_i u_i · a_i^visc, exactly (each pair's loss is
split equally between its two particles). For one μ this is μ Σ_j m_j/(ρ_i ρ_j) |u_ij|² (...), half
the factor the seed prints (SPEC.md): with the seed's factor 2 the melt would gain twice the
energy the flow loses. Walls enter with their ghost velocity; only moving particles are heated.
"""

from __future__ import annotations

import warp as wp

from ..flow import FlowParams
from ..materials import MaterialParams
from ..model import KernelParams
from ..neighbors import Neighbors, PairKernel, minimum_image
from ..smoothing import cubic_grad
from .phase import moves

__all__ = ["viscous_heating"]


@wp.func
def _dissipation_pair(kp: KernelParams, x: wp.array(dtype=wp.vec3), viscous_velocity: wp.array(dtype=wp.vec3),
                      density: wp.array(dtype=wp.float32), mass: wp.array(dtype=wp.float32), xi: wp.vec3,
                      ui: wp.vec3, rho_i: float, mu_sum: float, j: int):
    """Particle j's term of Σ_j m_j (μ_i + μ_j)/(ρ_i ρ_j) |u_ij|² (r_ij · ∇_i W_ij)/(r² + η²) (<= 0)."""
    d = minimum_image(xi - x[j], kp.period)
    r = wp.length(d)
    if r < kp.support:
        uij = ui - viscous_velocity[j]
        grad = cubic_grad(d, r, kp.inv_h, kp.norm)
        pair = mass[j] * mu_sum / (rho_i * density[j]) * wp.dot(d, grad) / (r * r + kp.eta2)
        return pair * wp.dot(uij, uij)
    return wp.float32(0.0)


def _make_viscous_heating(query: bool):
    @wp.kernel
    def viscous_heating(
        kp: KernelParams,
        fp: FlowParams,
        mat: MaterialParams,
        flags: wp.array(dtype=wp.int32),
        phase: wp.array(dtype=wp.int8),
        x: wp.array(dtype=wp.vec3),
        viscous_velocity: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=wp.float32),
        mass: wp.array(dtype=wp.float32),
        nb: Neighbors,
        heat_rate: wp.array(dtype=wp.float32),
    ):
        """Add Φ_i [W/kg] to ``heat_rate`` of every moving particle."""
        i = wp.tid()
        if not moves(flags[i], phase[i]):
            return
        xi = x[i]
        ui = viscous_velocity[i]
        rho_i = density[i]
        mu_sum = 2.0 * mat.viscosity
        acc = wp.float32(0.0)
        if wp.static(query):
            for j in wp.hash_grid_query(nb.grid, xi, nb.radius):
                if j != i:
                    acc += _dissipation_pair(kp, x, viscous_velocity, density, mass, xi, ui, rho_i, mu_sum, j)
        else:
            for k in range(nb.count[i]):
                acc += _dissipation_pair(kp, x, viscous_velocity, density, mass, xi, ui, rho_i, mu_sum,
                                         nb.index[k, i])
        heat_rate[i] = heat_rate[i] - 0.5 * fp.viscous_scale * acc

    return viscous_heating


viscous_heating = PairKernel(_make_viscous_heating)
