"""Convection and radiation through the free surface (SPEC.md section 1).

Fluxes [W/m²]:  q_C = α_C (T - T_∞)  (Newton cooling),  q_R = σ_SB ε (T⁴ - T_∞⁴)  (Stefan-Boltzmann).
On a surface particle (C <= 0.95) the flux becomes a volume rate with the normalised surface delta
δ_i = |∇C_i| / S [1/m] (``marker.surface_delta_normalisation``), so the loss rate per unit mass is
(q_C + q_R) δ_i / ρ_i [W/kg]; a flat free surface of the lattice then loses exactly q per unit area.
"""

from __future__ import annotations

import dataclasses

import warp as wp

from .marker import surface_delta_normalisation

__all__ = ["STEFAN_BOLTZMANN", "SurfaceLosses"]

STEFAN_BOLTZMANN = 5.670374419e-8  # W/(m² K⁴)


@wp.func
def surface_flux_rate(flux: float, color_gradient: wp.vec3, inv_norm: float, density: float):
    """A flux q [W/m²] through the free surface as a rate per unit mass of a surface particle,
    q δ/ρ [W/kg], with the surface delta δ = |∇C| ``inv_norm`` [1/m]."""
    return flux * (wp.length(color_gradient) * inv_norm) / density


@wp.kernel
def _surface_losses(
    convection: float,
    emissivity: float,
    ambient: float,
    inv_norm: float,
    melt_only: int,
    surface: wp.array(dtype=wp.int8),
    phase: wp.array(dtype=wp.int8),
    temperature: wp.array(dtype=wp.float32),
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
    loss_rate[i] = loss_rate[i] + surface_flux_rate(flux, color_gradient[i], inv_norm, density[i])


@dataclasses.dataclass
class SurfaceLosses:
    """A heat source for :class:`warp_sph.Solver` that removes heat through the free surface.

    Attributes:
        convection: heat transfer coefficient α_C [W/(m² K)].
        emissivity: ε (dimensionless, 0..1).
        ambient: T_∞ [K].
        dim, h_over_dx: of the model (they set the surface delta's normalisation).
        melt_only: lose heat only from molten surface particles (the seed's statement), rather than
            from every surface particle.
    """

    convection: float
    emissivity: float
    ambient: float
    dim: int
    h_over_dx: float
    melt_only: bool = False

    def __post_init__(self):
        if not self.convection >= 0.0:
            raise ValueError(f"losses.convection: must be >= 0 W/(m^2 K), got {self.convection}")
        if not 0.0 <= self.emissivity <= 1.0:
            raise ValueError(f"losses.emissivity: must be in [0, 1], got {self.emissivity}")
        if not self.ambient > 0.0:
            raise ValueError(f"losses.ambient: must be > 0 K, got {self.ambient}")
        self.inv_norm = 1.0 / surface_delta_normalisation(self.dim, self.h_over_dx)

    def add_heating(self, state, source_rate, loss_rate) -> None:
        wp.launch(
            _surface_losses,
            dim=state.position.shape[0],
            inputs=[self.convection, self.emissivity, self.ambient, self.inv_norm, int(self.melt_only),
                    state.surface, state.phase, state.temperature, state.color_gradient, state.density,
                    loss_rate],
            device=state.position.device,
        )
