"""Surface tension coefficient σ(T) of a melt, as named variants (SPEC.md sections 1 and 4.4).

* :class:`ConstantSurfaceTension`: σ = σ0, dσ/dT = 0 (the square droplet, SPEC.md 4.2).
* :class:`LinearSurfaceTension`: σ = σ0 + (dσ/dT)(T - T0), the usual Marangoni model (SPEC.md 4.3).
* :class:`SahooSurfaceTension`: Sahoo, DebRoy and McNallan (1988), Metall. Trans. B 19, 483, for a
  binary Fe-S alloy,

      σ(T) = σ0 - A (T - T0) - R T Γs ln(1 + kl aS exp(-ΔH0/(R T)))

  with σ0 [N/m] at the melting point T0 [K], A [N/(m K)], Γs the surface excess at saturation
  [kmol/m²], kl the segregation entropy factor (dimensionless), aS the sulphur activity
  (dimensionless), ΔH0 the standard heat of adsorption [J/kmol] and R = 8314.5 J/(kmol K). Its
  derivative, with K = kl exp(-ΔH0/(R T)),

      dσ/dT = -A - R Γs ln(1 + K aS) - Γs K aS ΔH0 / (T (1 + K aS))

  is positive below a critical temperature (inward Marangoni flow) when ΔH0 < 0.

Each variant turns into the device struct :class:`SurfaceTensionParams`, read by the ``wp.func``
:func:`surface_tension` and :func:`surface_tension_slope`; the host methods ``sigma_at`` and
``slope_at`` evaluate the same formulas in float64 for tests and figures.

A temperature ceiling T_max (``to_warp(max_temperature=...)``, the scenario key
``flow.surface_tension_max_temperature``) evaluates every law at T̃ = min(T, T_max): σ(T̃) and
dσ/dT(T̃), and the surface force takes ∇T̃ (``equations.surface``), so the Marangoni stress
∇_s σ = (dσ/dT)(T̃) ∇_s T̃ vanishes where the melt is hotter than T_max. The fits are measured on
melts below their boiling point (Sahoo et al. 1988: up to about 2300 K); beyond it the model has no
evaporation to keep the surface near boiling, and extrapolating σ(T) there (316L boils at about
3090 K) drives a Marangoni flow the fit says nothing about.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import warp as wp

__all__ = [
    "SURFACE_TENSION_CONSTANT",
    "SURFACE_TENSION_LINEAR",
    "SURFACE_TENSION_NONE",
    "SURFACE_TENSION_SAHOO",
    "ConstantSurfaceTension",
    "LinearSurfaceTension",
    "SahooSurfaceTension",
    "SurfaceTensionParams",
    "clipped_temperature",
    "no_surface_tension",
    "surface_tension",
    "surface_tension_slope",
]

SURFACE_TENSION_NONE = 0
SURFACE_TENSION_CONSTANT = 1
SURFACE_TENSION_LINEAR = 2
SURFACE_TENSION_SAHOO = 3


@wp.struct
class SurfaceTensionParams:
    """Device form of a σ(T) model: ``model`` (one of ``SURFACE_TENSION_*``), the temperature ceiling
    ``max_temperature`` [K] of its evaluation (1e30: none) and its constants (SI, see the classes of
    this module; unused fields are 0)."""

    model: int
    max_temperature: float
    sigma0: float
    slope: float
    reference_temperature: float
    gas_constant: float
    surface_excess: float
    segregation: float
    activity: float
    adsorption_enthalpy: float


@wp.func
def _sahoo_log_term(p: SurfaceTensionParams, T: float):
    """ln(1 + kl aS exp(-ΔH0/(R T))), evaluated without overflowing float32 at low T."""
    y = -p.adsorption_enthalpy / (p.gas_constant * T) + wp.log(p.segregation * p.activity)
    return wp.max(y, 0.0) + wp.log(1.0 + wp.exp(-wp.abs(y)))


@wp.func
def clipped_temperature(p: SurfaceTensionParams, T: float):
    """T̃ = min(T, T_max) [K], the temperature the σ(T) law is evaluated at."""
    return wp.min(T, p.max_temperature)


@wp.func
def surface_tension(p: SurfaceTensionParams, temperature: float):
    """σ(T̃) [N/m] at temperature T [K] (T̃ = min(T, T_max))."""
    T = clipped_temperature(p, temperature)
    if p.model == SURFACE_TENSION_CONSTANT:
        return p.sigma0
    if p.model == SURFACE_TENSION_LINEAR:
        return p.sigma0 + p.slope * (T - p.reference_temperature)
    if p.model == SURFACE_TENSION_SAHOO:
        return (
            p.sigma0
            + p.slope * (T - p.reference_temperature)
            - p.gas_constant * T * p.surface_excess * _sahoo_log_term(p, T)
        )
    return 0.0


@wp.func
def surface_tension_slope(p: SurfaceTensionParams, temperature: float):
    """dσ/dT [N/(m K)] at T̃ = min(T, T_max) for temperature T [K]."""
    T = clipped_temperature(p, temperature)
    if p.model == SURFACE_TENSION_LINEAR:
        return p.slope
    if p.model == SURFACE_TENSION_SAHOO:
        y = -p.adsorption_enthalpy / (p.gas_constant * T) + wp.log(p.segregation * p.activity)
        fraction = 1.0 / (1.0 + wp.exp(-y))  # K aS / (1 + K aS)
        return (
            p.slope
            - p.gas_constant * p.surface_excess * _sahoo_log_term(p, T)
            - p.surface_excess * fraction * p.adsorption_enthalpy / T
        )
    return 0.0


NO_CEILING = 1.0e30
"""``max_temperature`` [K] of a law evaluated at every temperature."""


def _params(model: int, max_temperature: float | None = None, **values: float) -> SurfaceTensionParams:
    if max_temperature is not None:
        _check("flow.surface_tension_max_temperature", max_temperature, positive=True)
    p = SurfaceTensionParams()
    p.model = model
    p.max_temperature = NO_CEILING if max_temperature is None else float(max_temperature)
    for name in ("sigma0", "slope", "reference_temperature", "gas_constant", "surface_excess",
                 "segregation", "activity", "adsorption_enthalpy"):
        setattr(p, name, float(values.get(name, 0.0)))
    return p


def no_surface_tension() -> SurfaceTensionParams:
    """The device struct of a melt without surface tension (σ = 0)."""
    return _params(SURFACE_TENSION_NONE)


def _check(name: str, value: float, positive: bool = False) -> None:
    if not math.isfinite(value) or (positive and value <= 0.0):
        kind = "a positive" if positive else "a finite"
        raise ValueError(f"{name}: must be {kind} number, got {value}")


@dataclasses.dataclass(frozen=True)
class ConstantSurfaceTension:
    """σ = ``sigma`` [N/m] at every temperature."""

    sigma: float

    def __post_init__(self):
        _check("surface_tension.sigma", self.sigma, positive=True)

    def to_warp(self, max_temperature: float | None = None) -> SurfaceTensionParams:
        """The device struct; ``max_temperature`` [K] the ceiling T_max (None: none)."""
        return _params(SURFACE_TENSION_CONSTANT, max_temperature, sigma0=self.sigma)

    def sigma_at(self, T) -> np.ndarray:
        """σ [N/m] at temperatures T [K] (any shape)."""
        return np.full(np.shape(T), self.sigma, dtype=np.float64)

    def slope_at(self, T) -> np.ndarray:
        """dσ/dT [N/(m K)] at temperatures T [K]."""
        return np.zeros(np.shape(T), dtype=np.float64)


@dataclasses.dataclass(frozen=True)
class LinearSurfaceTension:
    """σ = ``sigma0`` + ``slope`` (T - ``reference_temperature``): σ0 [N/m], slope dσ/dT [N/(m K)],
    reference temperature T0 [K]."""

    sigma0: float
    slope: float
    reference_temperature: float

    def __post_init__(self):
        _check("surface_tension.sigma", self.sigma0, positive=True)
        _check("surface_tension.slope", self.slope)
        _check("surface_tension.reference_temperature", self.reference_temperature, positive=True)

    def to_warp(self, max_temperature: float | None = None) -> SurfaceTensionParams:
        """The device struct; ``max_temperature`` [K] the ceiling T_max (None: none)."""
        return _params(SURFACE_TENSION_LINEAR, max_temperature, sigma0=self.sigma0, slope=self.slope,
                       reference_temperature=self.reference_temperature)

    def sigma_at(self, T) -> np.ndarray:
        return self.sigma0 + self.slope * (np.asarray(T, dtype=np.float64) - self.reference_temperature)

    def slope_at(self, T) -> np.ndarray:
        return np.full(np.shape(T), self.slope, dtype=np.float64)


@dataclasses.dataclass(frozen=True)
class SahooSurfaceTension:
    """The Sahoo et al. (1988) law of the module docstring; defaults are the 316L values of SPEC.md
    4.4 (σ0 [N/m], A [N/(m K)], T0 [K], Γs [kmol/m²], kl, aS, ΔH0 [J/kmol], R [J/(kmol K)])."""

    sigma0: float = 1.943
    temperature_coefficient: float = 0.5e-3
    reference_temperature: float = 1773.0
    surface_excess: float = 1.3e-8
    segregation: float = 0.0032
    activity: float = 0.0022
    adsorption_enthalpy: float = -1.66e8
    gas_constant: float = 8314.5

    def __post_init__(self):
        _check("surface_tension.sigma", self.sigma0, positive=True)
        _check("surface_tension.slope", self.temperature_coefficient)
        _check("surface_tension.reference_temperature", self.reference_temperature, positive=True)
        for name in ("surface_excess", "segregation", "activity", "gas_constant"):
            _check(f"surface_tension.{name}", getattr(self, name), positive=True)
        _check("surface_tension.adsorption_enthalpy", self.adsorption_enthalpy)

    def to_warp(self, max_temperature: float | None = None) -> SurfaceTensionParams:
        """The device struct; ``max_temperature`` [K] the ceiling T_max (None: none)."""
        return _params(
            SURFACE_TENSION_SAHOO, max_temperature, sigma0=self.sigma0, slope=-self.temperature_coefficient,
            reference_temperature=self.reference_temperature, gas_constant=self.gas_constant,
            surface_excess=self.surface_excess, segregation=self.segregation, activity=self.activity,
            adsorption_enthalpy=self.adsorption_enthalpy,
        )

    def _k_activity(self, T: np.ndarray) -> np.ndarray:
        return self.segregation * self.activity * np.exp(-self.adsorption_enthalpy / (self.gas_constant * T))

    def sigma_at(self, T) -> np.ndarray:
        T = np.asarray(T, dtype=np.float64)
        ka = self._k_activity(T)
        return (self.sigma0 - self.temperature_coefficient * (T - self.reference_temperature)
                - self.gas_constant * T * self.surface_excess * np.log1p(ka))

    def slope_at(self, T) -> np.ndarray:
        T = np.asarray(T, dtype=np.float64)
        ka = self._k_activity(T)
        return (-self.temperature_coefficient - self.gas_constant * self.surface_excess * np.log1p(ka)
                - self.surface_excess * ka / (1.0 + ka) * self.adsorption_enthalpy / T)
