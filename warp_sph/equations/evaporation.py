"""Evaporative cooling of the melt's free surface: the Hertz-Knudsen-Langmuir flux with Knight's
back-flux factor, a heat loss the seed's model lacks (it lets a laser-heated melt climb to 5000-6000 K).

    p_sat(T) = p_a exp(L_v M/R (1/T_b - 1/T))             Clausius-Clapeyron [Pa]
    ṁ(T)    = (1 - β_r) p_sat(T) sqrt(M/(2π R T))          net evaporated mass flux [kg/(m² s)]
    q_ev(T) = L_v ṁ(T)                                    heat flux carried off [W/m²]

T_b the boiling temperature at the ambient pressure p_a [Pa], L_v the latent heat of vaporisation
[J/kg], M the molar mass [kg/mol], R = 8.314462618 J/(mol K). β_r = 0.18 is the fraction of the
vapour that recondenses in the Knudsen layer of a strongly evaporating surface (Knight 1979, AIAA J.
17, 519; Anisimov 1968, Sov. Phys. JETP 27, 182); the same law is the evaporation model of Klassen,
Scharowsky and Körner (2014), J. Phys. D 47, 275303, and of Khairallah et al. (2016), Acta Mater.
108, 36, for 316L. As for convection and radiation (``equations.surface_losses``), the flux becomes
a rate per unit mass on surface particles (C <= 0.95) with the surface delta δ_i [1/m] of
``surface_losses.surface_delta``: loss_i = q_ev(T_i) δ_i/ρ_i [W/kg], so a flat lattice surface loses
exactly q_ev per unit area and a lone droplet q_ev times its sphere's area. The recoil pressure of the vapour (0.54 p_sat, Anisimov) is not applied.

Defaults, for 316L: T_b = 3090 K, and iron's L_v = 340 kJ/mol = 6.09e6 J/kg and M = 55.85 g/mol
(CRC Handbook of Chemistry and Physics; 316L is two thirds iron). At these values q_ev is 3.0e8 W/m² at T_b,
1.32e9 at 3500 K, 5.3e9 at 4000 K and 3.7e10 at 5000 K.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import warp as wp

from .surface_losses import SurfaceArea, surface_area, surface_flux_rate

__all__ = ["Evaporation", "EvaporationParams", "EvaporativeCooling", "evaporation_heat_flux",
           "saturation_pressure"]

GAS_CONSTANT = 8.314462618  # J/(mol K)


@wp.struct
class EvaporationParams:
    """Device constants: T_b [K], p_a [Pa], L_v M/R [K], L_v [J/kg] and (1 - β_r) sqrt(M/(2π R))
    [s K^(1/2)/m]."""

    boiling_temperature: float
    ambient_pressure: float
    clausius: float
    vaporisation_heat: float
    knudsen: float


@wp.func
def saturation_pressure(p: EvaporationParams, T: float):
    """p_sat(T) = p_a exp(L_v M/R (1/T_b - 1/T)) [Pa] at temperature T [K]."""
    return p.ambient_pressure * wp.exp(p.clausius * (1.0 / p.boiling_temperature - 1.0 / T))


@wp.func
def evaporation_heat_flux(p: EvaporationParams, T: float):
    """q_ev = L_v (1 - β_r) p_sat(T) sqrt(M/(2π R T)) [W/m²] at temperature T [K]."""
    return p.vaporisation_heat * p.knudsen * saturation_pressure(p, T) / wp.sqrt(T)


@wp.kernel
def _evaporative_cooling(
    p: EvaporationParams,
    area: SurfaceArea,
    surface: wp.array(dtype=wp.int8),
    temperature: wp.array(dtype=wp.float32),
    color: wp.array(dtype=wp.float32),
    color_gradient: wp.array(dtype=wp.vec3),
    density: wp.array(dtype=wp.float32),
    loss_rate: wp.array(dtype=wp.float32),
):
    """Add q_ev(T_i) δ_i/ρ_i [W/kg] to ``loss_rate`` of every surface particle."""
    i = wp.tid()
    if surface[i] == wp.int8(0):
        return
    flux = evaporation_heat_flux(p, temperature[i])
    loss_rate[i] = loss_rate[i] + surface_flux_rate(flux, area, color[i], color_gradient[i], density[i])


@dataclasses.dataclass(frozen=True)
class Evaporation:
    """The evaporation law of the module docstring.

    Attributes:
        boiling_temperature: T_b [K] at ``ambient_pressure``.
        vaporisation_heat: L_v [J/kg].
        molar_mass: M [kg/mol].
        ambient_pressure: p_a [Pa].
        recondensation: β_r, the recondensed fraction of the vapour (dimensionless, 0..1).
    """

    boiling_temperature: float = 3090.0
    vaporisation_heat: float = 6.09e6
    molar_mass: float = 0.05585
    ambient_pressure: float = 101325.0
    recondensation: float = 0.18

    def __post_init__(self):
        for name in ("boiling_temperature", "vaporisation_heat", "molar_mass", "ambient_pressure"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"flow.{name}: must be a positive number, got {value}")
        if not 0.0 <= self.recondensation < 1.0:
            raise ValueError(f"flow.recondensation: must be in [0, 1), got {self.recondensation}")

    def to_warp(self) -> EvaporationParams:
        """The device constants."""
        p = EvaporationParams()
        p.boiling_temperature = float(self.boiling_temperature)
        p.ambient_pressure = float(self.ambient_pressure)
        p.clausius = float(self.vaporisation_heat * self.molar_mass / GAS_CONSTANT)
        p.vaporisation_heat = float(self.vaporisation_heat)
        p.knudsen = float((1.0 - self.recondensation) * math.sqrt(self.molar_mass / (2.0 * math.pi * GAS_CONSTANT)))
        return p

    def heat_flux_at(self, T) -> np.ndarray:
        """q_ev [W/m²] at temperatures T [K] (float64, any shape)."""
        T = np.asarray(T, dtype=np.float64)
        clausius = self.vaporisation_heat * self.molar_mass / GAS_CONSTANT
        p_sat = self.ambient_pressure * np.exp(clausius * (1.0 / self.boiling_temperature - 1.0 / T))
        return (self.vaporisation_heat * (1.0 - self.recondensation) * p_sat
                * np.sqrt(self.molar_mass / (2.0 * math.pi * GAS_CONSTANT * T)))


class EvaporativeCooling:
    """A heat source for :class:`warp_sph.Solver` (``add_heating``) that removes q_ev through the free
    surface of a model of dimension ``dim`` at h/dx = ``h_over_dx`` and spacing ``dx`` [m]."""

    def __init__(self, evaporation: Evaporation, dim: int, h_over_dx: float, dx: float):
        self.evaporation = evaporation
        self.params = evaporation.to_warp()
        self.area = surface_area(dim, h_over_dx, dx)

    def add_heating(self, state, source_rate, loss_rate) -> None:
        wp.launch(
            _evaporative_cooling,
            dim=state.position.shape[0],
            inputs=[self.params, self.area, state.surface, state.temperature, state.color, state.color_gradient,
                    state.density, loss_rate],
            device=state.position.device,
        )
