"""Convection and radiation through the free surface (SPEC.md section 1).

Fluxes [W/m²]:  q_C = α_C (T - T_∞)  (Newton cooling),  q_R = σ_SB ε (T⁴ - T_∞⁴)  (Stefan-Boltzmann).
On a surface particle (C <= 0.95) the flux becomes a volume rate with the surface delta δ_i [1/m],
so the loss rate per unit mass is (q_C + q_R) δ_i / ρ_i [W/kg] (``surface_delta``):

    δ_i = |∇C_i| / S + a_s max(0, 1 - (C_i - C_0) / (β (C_f - C_0))),   β = 1/2

The first term is the normalised delta (``marker.surface_delta_normalisation``): a flat free surface
of the lattice loses exactly q per unit area, and a lattice ball of radius R >= 4 dx within 8 % of
its sphere's area. It misses the area of small droplets and is 0 for a lone particle, which is all
surface. The second term gives a lone particle the area per volume of its own sphere, a_s =
(36π)^(1/3)/dx in 3D (a disc's 2 sqrt(π)/dx in 2D), and fades out as neighbours fill its kernel:
C_0 is a lattice particle's own term of C and C_f the C of the top layer under a flat surface, so
the term is 0 where C exceeds C_0 + β (C_f - C_0) (0.41 in 3D at h = 1.5 dx), on every flat or
gently curved surface. With β = 1/2, of a sphere's area (3D, h = 1.5 dx) a lone particle gets 100 %,
a pair 87 %, a 7-particle ball 96 % (19 % without the term), a ball of R = 2.5 dx 79 % (unchanged), of
R = 4 dx 95 % (92 %), of R = 10 dx 102 % (unchanged).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import warp as wp

from ..smoothing import cubic_w_numpy
from .marker import surface_delta_normalisation

__all__ = ["DROPLET_FADE", "STEFAN_BOLTZMANN", "SurfaceArea", "SurfaceLosses", "surface_area", "surface_delta"]

DROPLET_FADE = 0.5
"""β of the droplet term of the surface delta (module docstring)."""

STEFAN_BOLTZMANN = 5.670374419e-8  # W/(m² K⁴)


@wp.struct
class SurfaceArea:
    """Device constants of the surface delta (module docstring): 1/S, C_0, 1/(β (C_f - C_0)), a_s [1/m]."""

    inv_norm: float
    self_share: float
    inv_fade: float
    sphere: float


def surface_area(dim: int, h_over_dx: float, dx: float) -> SurfaceArea:
    """The :class:`SurfaceArea` of a model of dimension ``dim`` (2 or 3), h/dx and spacing dx [m]."""
    if not dx > 0.0:
        raise ValueError(f"the particle spacing dx must be positive, got {dx}")
    self_share = float(cubic_w_numpy(np.zeros(1), h_over_dx, dim)[0])
    reach = int(np.ceil(2.0 * h_over_dx)) + 1
    lateral = np.arange(-reach, reach + 1, dtype=np.float64)
    axes = [lateral] * (dim - 1) + [-np.arange(reach + 1, dtype=np.float64)]
    top_layer = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    flat = float(np.sum(cubic_w_numpy(np.linalg.norm(top_layer, axis=1), h_over_dx, dim)))
    a = SurfaceArea()
    a.inv_norm = 1.0 / surface_delta_normalisation(dim, h_over_dx)
    a.self_share = self_share
    a.inv_fade = 1.0 / (DROPLET_FADE * (flat - self_share))
    a.sphere = ((36.0 * math.pi) ** (1.0 / 3.0) if dim == 3 else 2.0 * math.sqrt(math.pi)) / dx
    return a


@wp.func
def surface_delta(a: SurfaceArea, color: float, color_gradient: wp.vec3):
    """δ [1/m] of a surface particle with marker C = ``color`` and gradient ∇C [1/m] (module docstring)."""
    exposed = wp.max(1.0 - (color - a.self_share) * a.inv_fade, 0.0)
    return wp.length(color_gradient) * a.inv_norm + a.sphere * exposed


@wp.func
def surface_flux_rate(flux: float, a: SurfaceArea, color: float, color_gradient: wp.vec3, density: float):
    """A flux q [W/m²] through the free surface as a rate per unit mass of a surface particle,
    q δ/ρ [W/kg] (``surface_delta``)."""
    return flux * surface_delta(a, color, color_gradient) / density


@wp.kernel
def _surface_losses(
    convection: float,
    emissivity: float,
    ambient: float,
    area: SurfaceArea,
    melt_only: int,
    surface: wp.array(dtype=wp.int8),
    phase: wp.array(dtype=wp.int8),
    temperature: wp.array(dtype=wp.float32),
    color: wp.array(dtype=wp.float32),
    color_gradient: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=wp.float32),
    loss_rate: wp.array(dtype=wp.float32),
):
    i = wp.tid()
    if surface[i] == wp.int8(0):
        return
    if melt_only != 0 and phase[i] == wp.int8(0):
        return
    t = temperature[i]
    flux = convection * (t - ambient) + emissivity * 5.670374419e-8 * (t * t * t * t - ambient * ambient * ambient * ambient)
    loss_rate[i] = loss_rate[i] + surface_flux_rate(flux, area, color[i], color_gradient[i], density[i])


@dataclasses.dataclass
class SurfaceLosses:
    """A heat source for :class:`warp_sph.Solver` that removes heat through the free surface.

    Attributes:
        convection: heat transfer coefficient α_C [W/(m² K)].
        emissivity: ε (dimensionless, 0..1).
        ambient: T_∞ [K].
        dim, h_over_dx, dx: of the model (they set the surface delta; dx [m]).
        melt_only: lose heat only from molten surface particles (the seed's statement), rather than
            from every surface particle.
    """

    convection: float
    emissivity: float
    ambient: float
    dim: int
    h_over_dx: float
    dx: float
    melt_only: bool = False

    def __post_init__(self):
        if not self.convection >= 0.0:
            raise ValueError(f"losses.convection: must be >= 0 W/(m^2 K), got {self.convection}")
        if not 0.0 <= self.emissivity <= 1.0:
            raise ValueError(f"losses.emissivity: must be in [0, 1], got {self.emissivity}")
        if not self.ambient > 0.0:
            raise ValueError(f"losses.ambient: must be > 0 K, got {self.ambient}")
        self.area = surface_area(self.dim, self.h_over_dx, self.dx)

    def add_heating(self, state, source_rate, loss_rate) -> None:
        wp.launch(
            _surface_losses,
            dim=state.position.shape[0],
            inputs=[self.convection, self.emissivity, self.ambient, self.area, int(self.melt_only),
                    state.surface, state.phase, state.temperature, state.color, state.color_gradient, state.density,
                    loss_rate],
            device=state.position.device,
        )
