"""Viscous dissipation in the melt, per unit mass (SPEC.md section 2), consistent with the Morris
viscosity of ``equations.momentum``:

    Φ_i = -1/2 Σ_j m_j (μ_i + μ_j)/(ρ_i ρ_j) |u_i - u_j|² (r_ij · ∇_i W_ij)/(r_ij² + η²) / M   [W/kg]

Every term is >= 0 (r_ij · ∇_i W_ij = r W' <= 0). Between moving particles Σ_i m_i Φ_i equals the
kinetic energy the viscous forces remove, -Σ_i m_i u_i · a_i^visc, exactly (each pair's loss is
split equally between its two particles). For one μ this is μ Σ_j m_j/(ρ_i ρ_j) |u_ij|² (...), half
the factor the seed prints (SPEC.md): with the seed's factor 2 the melt would gain twice the
energy the flow loses. Walls enter with their ghost velocity; only moving particles are heated.
The sum is taken in the conduction pass (``equations.heat.conduction``), over the same pairs.
"""

from __future__ import annotations

import warp as wp

from ..model import KernelParams
from ..neighbors import minimum_image
from ..smoothing import cubic_grad

__all__ = ["dissipation_pair"]


@wp.func
def dissipation_pair(kp: KernelParams, x: wp.array(dtype=wp.vec3), viscous_velocity: wp.array(dtype=wp.vec3),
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
