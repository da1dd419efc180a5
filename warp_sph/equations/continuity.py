"""The continuity equation (SPEC.md section 2, seed eq. 2.1 with the sign repaired), with an optional
δ-SPH density diffusion.

    (dρ/dt)_i = ρ_i Σ_j (m_j/ρ_j) (u_i - u_j) · ∇_i W_ij                                  [kg/(m³ s)]
                - δ h c_z Σ_j' (m_j/ρ_j) 2 (ρ'_j - ρ'_i) (r_ij · ∇_i W_ij)/(r_ij² + η²)

∇_i W_ij = r_ij W'/r with W' <= 0, so particles approaching each other ((u_i - u_j) · r_ij < 0)
raise the density: a compressing flow compresses. Walls enter the first sum with their own velocity
(zero), as in Adami et al. (2012). Non-moving particles keep their density (rate 0).

The second sum is the density diffusion of Molteni and Colagrossi (2009), Comput. Phys. Commun.
180, 861, eq. (8) (δ-SPH; δ ≈ 0.1, ``FlowParams.density_diffusion`` = δ h c_z [m²/s], 0: off): a
Laplacian of the density (r_ij · ∇_i W_ij <= 0, so it moves ρ_i towards its neighbours'), which
damps the particle-scale pressure noise of a weakly compressible flow without touching a uniform
density. It acts on the dynamic density ρ' = ρ - ρ0(T) = p/c_z² (as Fourtakas et al. 2019, Comput.
Fluids 190, 346, diffuse ρ less its hydrostatic part), so that a melt at rest with a temperature-
dependent rest density ρ0(T) (``materials.rest_density``) is left at rest; for ρ0 constant it is
Molteni and Colagrossi's form. It runs over moving neighbours j' only (the wall's density is not
the melt's), the pair terms V_i V_j (ρ'_j - ρ'_i) F_ij are antisymmetric, so Σ_i V_i (dρ/dt)_i is
unchanged by it, and the hydrostatic density ρ0 g z/c_z² (5e-3 kg/m³ across a 0.1 mm pool at
c_z = 40 m/s) is too small for its free-surface bias (Antuono et al. 2010) to matter.
"""

from __future__ import annotations

import warp as wp

from ..flow import FlowParams
from ..materials import MaterialParams, rest_density
from ..model import KernelParams
from ..neighbors import Neighbors, PairKernel, minimum_image
from ..smoothing import cubic_grad
from .phase import moves

__all__ = ["continuity", "density_diffusion_pair"]


@wp.func
def density_diffusion_pair(vj: float, coefficient: float, dynamic_i: float, dynamic_j: float, d: wp.vec3,
                           r: float, grad: wp.vec3, eta2: float):
    """-δ h c_z V_j 2 (ρ'_j - ρ'_i) (r_ij · ∇_i W_ij)/(r² + η²) [kg/(m³ s)] for coefficient δ h c_z
    [m²/s], V_j [m³] and dynamic densities ρ' [kg/m³]."""
    return -coefficient * vj * 2.0 * (dynamic_j - dynamic_i) * wp.dot(d, grad) / (r * r + eta2)


@wp.struct
class _DensityRate:
    divergence: float
    diffusion: float


@wp.func
def _continuity_pair(kp: KernelParams, fp: FlowParams, mat: MaterialParams, flags: wp.array(dtype=wp.int32),
                     phase: wp.array(dtype=wp.int8), x: wp.array(dtype=wp.vec3), velocity: wp.array(dtype=wp.vec3),
                     density: wp.array(dtype=wp.float32), temperature: wp.array(dtype=wp.float32),
                     mass: wp.array(dtype=wp.float32), xi: wp.vec3, ui: wp.vec3, dynamic_i: float,
                     acc: _DensityRate, j: int):
    """acc plus particle j's term of Σ_j (m_j/ρ_j) (u_i - u_j) · ∇_i W_ij [1/s] and, if j moves, of
    the density diffusion [kg/(m³ s)]."""
    out = acc
    d = minimum_image(xi - x[j], kp.period)
    r = wp.length(d)
    if r < kp.support:
        grad = cubic_grad(d, r, kp.inv_h, kp.norm)
        vj = mass[j] / density[j]
        out.divergence = acc.divergence + vj * wp.dot(ui - velocity[j], grad)
        if fp.density_diffusion > 0.0 and moves(flags[j], phase[j]):
            dynamic_j = density[j] - rest_density(mat, temperature[j])
            out.diffusion = acc.diffusion + density_diffusion_pair(vj, fp.density_diffusion, dynamic_i, dynamic_j,
                                                                   d, r, grad, kp.eta2)
    return out


def _make_continuity(query: bool):
    @wp.kernel
    def continuity(
        kp: KernelParams,
        fp: FlowParams,
        mat: MaterialParams,
        flags: wp.array(dtype=wp.int32),
        phase: wp.array(dtype=wp.int8),
        x: wp.array(dtype=wp.vec3),
        velocity: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=wp.float32),
        temperature: wp.array(dtype=wp.float32),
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
        dynamic_i = density[i] - rest_density(mat, temperature[i])
        acc = _DensityRate()
        acc.divergence = wp.float32(0.0)
        acc.diffusion = wp.float32(0.0)
        if wp.static(query):
            for j in wp.hash_grid_query(nb.grid, xi, nb.radius):
                if j != i:
                    acc = _continuity_pair(kp, fp, mat, flags, phase, x, velocity, density, temperature, mass, xi,
                                           ui, dynamic_i, acc, j)
        else:
            for k in range(nb.count[i]):
                acc = _continuity_pair(kp, fp, mat, flags, phase, x, velocity, density, temperature, mass, xi, ui,
                                       dynamic_i, acc, nb.index[k, i])
        density_rate[i] = density[i] * acc.divergence + acc.diffusion

    return continuity


continuity = PairKernel(_make_continuity)
