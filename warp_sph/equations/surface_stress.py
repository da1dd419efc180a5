"""The surface force as the divergence of a surface stress: momentum-conserving surface tension with
Marangoni (``flow.SurfaceForce.STRESS``, an alternative to the CSF of ``equations.surface``).

The continuum surface stress of Lafaurie et al. (1994), J. Comput. Phys. 113, 134,

    S_i = σ(T̃_i) δ_i (I - n_i ⊗ n_i)                                      [N/m²]
    ∇ · S = σ κ n δ + (∇_s σ) δ   (n into the melt, κ > 0 on a convex drop)

is discretised with the symmetric SPH divergence of a stress (the form of the pressure term; Hu and
Adams 2006, J. Comput. Phys. 213, 844; Adami, Hu and Adams 2010, J. Comput. Phys. 229, 5011):

    (du/dt)_i += Σ_j m_j (S_i/ρ_i² + S_j/ρ_j²) · ∇_i W_ij                   [m/s²]

n_i = ∇C_i/|∇C_i| and the surface delta δ_i = |∇C_i|/s are those of the CSF (``equations.surface``,
``flow.SurfaceDelta``), T̃ the temperature clipped to the σ law's ceiling; S vanishes off the
free surface, and solid surface particles carry it too (they hold the melt's surface at the pool's
rim; ``surface.on_free_surface``), though only moving particles are accelerated. With no particles outside a free surface the pair sum transmits only a
fraction Θ of the tension σ that the layer carries: Θ = 0.728 (2D), 0.740 (3D) at h = 1.5 d0 on a flat
lattice surface (:func:`surface_stress_lattice_moment`), and a static disc of R = 10 d0 held 0.70 of
its Laplace pressure. S is divided by Θ (``FlowParams.stress_scale`` = 1/Θ), as the pressure gradient
and the delta are by their lattice moments. Unlike the CSF force, whose sum over a fragment of a few particles is
not zero (it pushes the fragment as a whole: about σ/(ρ d0²) = 6e6 m/s² for 316L at d0 = 6 um),
the pair terms here are antisymmetric, so the surface force of any isolated piece of melt sums to
zero exactly and can only reshape it. The curvature is implicit (κ is not computed).

The stress is a tension: its pair terms attract, as a negative pressure would, and like one they
clump particles whose spacing falls below d0, where the cubic spline's gradient fades (the tensile
instability; Swegle et al. 1995). Monaghan's (2000) artificial stress, J. Comput. Phys. 159, 290
(Gray, Monaghan and Swift 2001, Comput. Methods Appl. Mech. Eng. 190, 6641), adds to each pair the
repulsive stress -ε S/ρ² scaled by f^4, f = W(r_ij)/W(d0):

    (du/dt)_i += Σ_j m_j (1 - ε f_ij^4) (S_i/ρ_i² + S_j/ρ_j²) · ∇_i W_ij

(ε = ``FlowOptions.surface_stress_repulsion``, 0: off), which leaves the pairs at d0 and beyond
nearly as they are (f <= 1) and turns the closer ones repulsive (f(0) = 1.8 at h = 1.5 d0). Θ
below is computed with the same factor, so a flat lattice surface still transmits σ.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from ..flow import FlowParams
from ..model import KernelParams
from ..neighbors import Neighbors, PairKernel, minimum_image
from ..smoothing import cubic_dwdr_numpy, cubic_grad, cubic_w_numpy, monaghan_f4, spacing_weight
from ..surface_tension import SurfaceTensionParams, surface_tension
from .marker import SURFACE_THRESHOLD, surface_delta_normalisation, surface_weight_numpy
from .phase import moves
from .surface import surface_member_gradient, weighted_surface_delta

__all__ = ["surface_stress", "surface_stress_force", "surface_stress_lattice_moment"]


def surface_stress_lattice_moment(dim: int, h_over_dx: float, threshold: float = SURFACE_THRESHOLD,
                                  repulsion: float = 0.0) -> float:
    """Θ: the tension the pair sum transmits across a plane normal to a flat free surface of the simple
    cubic lattice, per unit length, for the stress σ δ_k (I - n n) with σ = 1 (dimensionless).

    Lattice units (d0 = 1, ρ = 1): rows k at depth z_k = -(k + 1/2), flagged where C_k <= threshold,
    δ_k = |∇C_k|/S (``marker.surface_delta_normalisation``, so Σ_k δ_k = 1); the force of the
    particles at x < 0 on those at x > 0 of one lateral row is Σ_j Σ_i (δ_i + δ_j) W'(r_ij) x_ji/r_ij,
    which would be -1 for a two-sided layer; each pair weighed by the artificial stress's
    1 - ε (W(r_ij)/W(d0))^4 with ε = ``repulsion``.
    """
    reach = int(np.ceil(2.0 * h_over_dx)) + 1
    norm = surface_delta_normalisation(dim, h_over_dx, threshold, weighted=True)
    depth = -(np.arange(4 * reach) + 0.5)
    lateral = np.arange(-reach, reach + 1, dtype=np.float64)
    cloud = np.stack(np.meshgrid(*([lateral] * (dim - 1) + [depth]), indexing="ij"), axis=-1).reshape(-1, dim)
    delta = np.zeros(len(depth))
    for k, z in enumerate(depth[: 2 * reach]):
        d = np.zeros(dim)
        d[-1] = z
        d = d - cloud
        r = np.linalg.norm(d, axis=1)
        inside = r > 0.0
        c = float(np.sum(cubic_w_numpy(r, h_over_dx, dim)))
        if c <= threshold:
            grad = np.sum(cubic_dwdr_numpy(r[inside], h_over_dx, dim)[:, None] * d[inside] / r[inside, None], axis=0)
            delta[k] = float(surface_weight_numpy(c)) * np.linalg.norm(grad) / norm
    columns = np.arange(-reach, reach) + 0.5
    w_spacing = spacing_weight(dim, h_over_dx)
    left = [columns[columns < 0]] + [lateral] * (dim - 2)
    force = 0.0
    for zj, delta_j in zip(depth, delta):
        for xj in columns[columns > 0]:
            rj = np.zeros(dim)
            rj[0], rj[-1] = xj, zj
            for zi, delta_i in zip(depth, delta):
                if delta_i + delta_j == 0.0:
                    continue
                ri = np.stack(np.meshgrid(*(left + [np.array([zi])]), indexing="ij"), axis=-1).reshape(-1, dim)
                d = rj - ri
                r = np.linalg.norm(d, axis=1)
                weight = 1.0 - repulsion * (cubic_w_numpy(r, h_over_dx, dim) / w_spacing) ** 4
                force += (delta_i + delta_j) * float(np.sum(weight * cubic_dwdr_numpy(r, h_over_dx, dim) * d[:, 0] / r))
    return -force


@wp.kernel
def surface_stress(
    fp: FlowParams,
    st: SurfaceTensionParams,
    flags: wp.array(dtype=wp.int32),
    surface: wp.array(dtype=wp.int8),
    active: wp.array(dtype=wp.int8),
    temperature: wp.array(dtype=wp.float32),
    color: wp.array(dtype=wp.float32),
    color_gradient: wp.array(dtype=wp.vec3),
    delta_density: wp.array(dtype=wp.float32),
    stress: wp.array(dtype=wp.vec4),
):
    """Write S_i = t_i (I - n_i n_i) with t_i = σ(T̃_i) w(C_i) δ_i/Θ [N/m²] of every particle of the
    free surface near the motion (``surface.surface_member_gradient``: solid ones too, which hold the
    melt's surface at the pool's rim) as (t_i, n_i) [N/m², unit vector], (0, 0, 0, 0) elsewhere."""
    i = wp.tid()
    gl = surface_member_gradient(flags, surface, active, color_gradient, i)
    if gl <= 0.0:
        stress[i] = wp.vec4(0.0)
        return
    n = color_gradient[i] / gl
    t = fp.stress_scale * surface_tension(st, temperature[i]) * weighted_surface_delta(fp, color[i], gl,
                                                                                        delta_density[i])
    stress[i] = wp.vec4(t, n[0], n[1], n[2])


@wp.func
def stress_dot(s: wp.vec4, g: wp.vec3):
    """S · g = t (g - n (n · g)) for S = (t, n) of ``surface_stress``."""
    n = wp.vec3(s[1], s[2], s[3])
    return s[0] * (g - n * wp.dot(n, g))


@wp.func
def _stress_pair(kp: KernelParams, fp: FlowParams, x: wp.array(dtype=wp.vec3), density: wp.array(dtype=wp.float32),
                 mass: wp.array(dtype=wp.float32), stress: wp.array(dtype=wp.vec4), xi: wp.vec3, si: wp.vec4,
                 rho_i: float, j: int):
    """m_j (1 - ε f_ij^4) (S_i/ρ_i² + S_j/ρ_j²) · ∇_i W_ij [m/s²] (module docstring); nothing to read
    further where neither particle carries a stress (the inside of the melt)."""
    sj = stress[j]
    if si[0] == 0.0 and sj[0] == 0.0:
        return wp.vec3(0.0, 0.0, 0.0)
    d = minimum_image(xi - x[j], kp.period)
    r = wp.length(d)
    if r < kp.support:
        rho_j = density[j]
        g = cubic_grad(d, r, kp.inv_h, kp.norm)
        weight = 1.0 - fp.stress_repulsion * monaghan_f4(r, kp.inv_h, kp.norm, fp.inv_w_spacing)
        return weight * mass[j] * (stress_dot(si, g) / (rho_i * rho_i) + stress_dot(sj, g) / (rho_j * rho_j))
    return wp.vec3(0.0, 0.0, 0.0)


def _make_surface_stress_force(query: bool):
    @wp.kernel
    def surface_stress_force(
        kp: KernelParams,
        fp: FlowParams,
        flags: wp.array(dtype=wp.int32),
        phase: wp.array(dtype=wp.int8),
        x: wp.array(dtype=wp.vec3),
        density: wp.array(dtype=wp.float32),
        mass: wp.array(dtype=wp.float32),
        stress: wp.array(dtype=wp.vec4),
        nb: Neighbors,
        acceleration: wp.array(dtype=wp.vec3),
    ):
        """Add the divergence of the surface stress [m/s²] to ``acceleration`` of moving particles."""
        i = wp.tid()
        if not moves(flags[i], phase[i]):
            return
        xi = x[i]
        rho_i = density[i]
        si = stress[i]
        acc = wp.vec3(0.0, 0.0, 0.0)
        if wp.static(query):
            for j in wp.hash_grid_query(nb.grid, xi, nb.radius):
                if j != i:
                    acc += _stress_pair(kp, fp, x, density, mass, stress, xi, si, rho_i, j)
        else:
            for k in range(nb.count[i]):
                acc += _stress_pair(kp, fp, x, density, mass, stress, xi, si, rho_i, nb.index[k, i])
        acceleration[i] = acceleration[i] + acc

    return surface_stress_force


surface_stress_force = PairKernel(_make_surface_stress_force)
