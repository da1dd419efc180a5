"""Particle size distributions (PSD) of a metal powder.

Every distribution is a small frozen dataclass describing the diameters [m] **by number** (the
fraction of particles smaller than d). A powder datasheet gives D10/D50/D90 **by volume** (the
fraction of the powder's mass in particles smaller than d); :class:`ByVolume` states a distribution
that way and turns it into the number distribution the packing needs, and every distribution reports
its own volume-weighted cumulative curve (:meth:`SizeDistribution.volume_cdf`) and quantiles
(:meth:`SizeDistribution.volume_quantile`). For number density f(d), the volume density is
``f_V(d) = d**3 f(d) / integral(x**3 f(x) dx)``; a lognormal keeps its shape and its median moves by
``exp(3 sigma_ln**2)`` (Hatch-Choate).

Spec strings (``parse_psd``), diameters in metres:

- ``mono:D``
- ``uniform:DMIN:DMAX``
- ``normal:MEAN:STD[:DMIN:DMAX]``
- ``lognormal:MEDIAN:SIGMA_LN[:DMIN:DMAX]`` (MEDIAN of the number distribution)
- a path to a CSV of two columns, diameter [m] and cumulative fraction by number (0..1)
- ``volume:<spec>``: the spec after the prefix describes the distribution by volume
- the preset ``316L-typical``: lognormal by number, median 21e-6 m, sigma_ln 0.35, cut to 15..45e-6 m

Without explicit bounds, ``normal`` and ``lognormal`` are cut 4 standard deviations from the centre
(a fraction 6.3e-5 of the particles), so that every distribution has a finite largest diameter.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from scipy.special import ndtr, ndtri

__all__ = [
    "PRESETS",
    "ByVolume",
    "LogNormal",
    "Mono",
    "Normal",
    "SizeDistribution",
    "Tabulated",
    "Uniform",
    "lognormal_from_datasheet",
    "parse_psd",
    "read_psd_csv",
]

#: largest diameter accepted [m]; a larger value is almost surely a unit mistake (micrometres typed)
MAX_DIAMETER = 1e-2
#: default cut of untruncated normal and lognormal distributions [standard deviations]
DEFAULT_TAIL_CUT = 4.0

_GRID_POINTS = 4097


class SizeDistribution:
    """Common behaviour of the size distributions; subclasses define ``bounds``, ``cdf``, ``quantile``
    and ``spec``.

    All diameters are in metres; arrays of diameters have any shape and the result has the same shape.
    """

    @property
    def bounds(self) -> tuple[float, float]:  # pragma: no cover - overridden
        """(smallest, largest) diameter [m] that can be drawn."""
        raise AttributeError("bounds")

    @property
    def spec(self) -> str:  # pragma: no cover - overridden
        """The spec string; ``parse_psd(self.spec)`` gives back an equal distribution."""
        raise AttributeError("spec")

    def cdf(self, d):  # pragma: no cover - overridden
        """Fraction by number of the particles with diameter <= d [m]."""
        raise AttributeError("cdf")

    def quantile(self, q):  # pragma: no cover - overridden
        """Diameter [m] below which a fraction q (0..1) of the particles lies, by number."""
        raise AttributeError("quantile")

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Draw n diameters [m], shape (n,), by inverse transform of n uniform numbers from rng."""
        if n < 0:
            raise ValueError(f"sample: n = {n} must be >= 0")
        return np.asarray(self.quantile(rng.random(int(n))), dtype=np.float64)

    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell edges (K+1,) [m] over the bounds and the number fraction in each cell (K,)."""
        lo, hi = self.bounds
        edges = np.geomspace(lo, hi, _GRID_POINTS)
        weights = np.diff(self.cdf(edges))
        return edges, np.clip(weights, 0.0, None)

    def moment(self, k: float) -> float:
        """Number-weighted moment E[d**k] [m**k] (k = 1: mean diameter, k = 3: 6/pi times the mean volume)."""
        lo, hi = self.bounds
        if hi == lo:
            return float(lo**k)
        edges, weights = self._grid()
        # Exact moment of d**k over each cell for a density uniform within the cell.
        if k == -1:
            cell = np.log(edges[1:] / edges[:-1]) / np.diff(edges)
        else:
            cell = (edges[1:] ** (k + 1) - edges[:-1] ** (k + 1)) / ((k + 1) * np.diff(edges))
        return float(np.sum(weights * cell) / np.sum(weights))

    @property
    def mean(self) -> float:
        """Number-mean diameter [m]."""
        return self.moment(1)

    @property
    def mean_volume(self) -> float:
        """Mean particle volume pi/6 E[d**3] [m**3]."""
        return math.pi / 6.0 * self.moment(3)

    def volume_cdf(self, d):
        """Fraction by volume (mass) of the powder in particles with diameter <= d [m]."""
        edges, weights = self._grid()
        mid = 0.5 * (edges[1:] + edges[:-1])
        cum = np.concatenate([[0.0], np.cumsum(weights * mid**3)])
        cum /= cum[-1]
        return np.interp(d, edges, cum, left=0.0, right=1.0)

    def volume_quantile(self, q):
        """Diameter [m] below which a fraction q of the powder's volume lies (q = 0.5: D50 by volume)."""
        edges, weights = self._grid()
        mid = 0.5 * (edges[1:] + edges[:-1])
        cum = np.concatenate([[0.0], np.cumsum(weights * mid**3)])
        cum /= cum[-1]
        return np.interp(q, cum, edges)


def _check_diameter(spec: str, name: str, value: float) -> float:
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"psd '{spec}': {name} = {value!r} must be a positive diameter in metres")
    if value > MAX_DIAMETER:
        raise ValueError(f"psd '{spec}': {name} = {value!r} m is larger than {MAX_DIAMETER} m "
                         "(diameters are in metres)")
    return float(value)


def _check_bounds(spec: str, dmin: float, dmax: float) -> None:
    _check_diameter(spec, "DMIN", dmin)
    _check_diameter(spec, "DMAX", dmax)
    if dmin > dmax:
        raise ValueError(f"psd '{spec}': DMIN {dmin!r} > DMAX {dmax!r}")


@dataclass(frozen=True)
class Mono(SizeDistribution):
    """All particles of one diameter [m]."""

    diameter: float

    def __post_init__(self):
        _check_diameter(self.spec, "D", self.diameter)

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.diameter, self.diameter)

    @property
    def spec(self) -> str:
        return f"mono:{self.diameter!r}"

    def cdf(self, d):
        return np.where(np.asarray(d) >= self.diameter, 1.0, 0.0)

    def quantile(self, q):
        return np.full(np.shape(q), self.diameter, dtype=np.float64)

    def moment(self, k: float) -> float:
        return float(self.diameter**k)

    def volume_cdf(self, d):
        return self.cdf(d)

    def volume_quantile(self, q):
        return self.quantile(q)


@dataclass(frozen=True)
class Uniform(SizeDistribution):
    """Diameters uniform by number between dmin and dmax [m]."""

    dmin: float
    dmax: float

    def __post_init__(self):
        _check_bounds(self.spec, self.dmin, self.dmax)

    @property
    def bounds(self) -> tuple[float, float]:
        return (self.dmin, self.dmax)

    @property
    def spec(self) -> str:
        return f"uniform:{self.dmin!r}:{self.dmax!r}"

    def cdf(self, d):
        if self.dmax == self.dmin:
            return np.where(np.asarray(d) >= self.dmin, 1.0, 0.0)
        return np.clip((np.asarray(d, dtype=np.float64) - self.dmin) / (self.dmax - self.dmin), 0.0, 1.0)

    def quantile(self, q):
        return self.dmin + np.asarray(q, dtype=np.float64) * (self.dmax - self.dmin)

    def moment(self, k: float) -> float:
        if self.dmax == self.dmin:
            return float(self.dmin**k)
        if k == -1:
            return math.log(self.dmax / self.dmin) / (self.dmax - self.dmin)
        return (self.dmax ** (k + 1) - self.dmin ** (k + 1)) / ((k + 1) * (self.dmax - self.dmin))


def _truncated(spec: str, centre_lo: float, centre_hi: float, dmin, dmax):
    lo = centre_lo if dmin is None else dmin
    hi = centre_hi if dmax is None else dmax
    _check_bounds(spec, lo, hi)
    return lo, hi


class _TruncatedGaussian(SizeDistribution):
    """A distribution by number whose standardised variable z(d) is a standard normal, truncated to
    [lo, hi]: Normal (z linear in d) and LogNormal (z linear in ln d) differ only in z and its inverse.

    A subclass gives ``_prefix`` (the spec's name), ``_parameters()`` (the spec's two numbers),
    ``_z(d)`` and its inverse ``_diameter(z)``, and fields ``dmin``, ``dmax``, ``_lo``, ``_hi``."""

    def _truncate(self, lo: float, hi: float) -> None:
        """Set the truncation [lo, hi] [m] (defaults already applied) after checking it holds mass."""
        lo, hi = _truncated(self.spec, lo, hi, self.dmin, self.dmax)
        if ndtr(self._z(hi)) - ndtr(self._z(lo)) < 1e-12:
            raise ValueError(f"psd '{self.spec}': [DMIN, DMAX] holds no probability")
        object.__setattr__(self, "_lo", lo)
        object.__setattr__(self, "_hi", hi)

    @property
    def bounds(self) -> tuple[float, float]:
        return (self._lo, self._hi)

    @property
    def spec(self) -> str:
        a, b = self._parameters()
        s = f"{self._prefix}:{a!r}:{b!r}"
        if self.dmin is not None or self.dmax is not None:
            lo, hi = getattr(self, "_lo", self.dmin), getattr(self, "_hi", self.dmax)
            s += f":{lo!r}:{hi!r}"
        return s

    def _limits(self):
        return (ndtr(self._z(self._lo)), ndtr(self._z(self._hi)))

    def cdf(self, d):
        a, b = self._limits()
        return np.clip((ndtr(self._z(np.asarray(d, dtype=np.float64))) - a) / (b - a), 0.0, 1.0)

    def quantile(self, q):
        a, b = self._limits()
        d = self._diameter(ndtri(a + np.asarray(q, dtype=np.float64) * (b - a)))
        return np.clip(d, self._lo, self._hi)


@dataclass(frozen=True)
class Normal(_TruncatedGaussian):
    """Normal distribution by number of mean and standard deviation std [m], truncated to
    [dmin, dmax] [m] (default: mean -+ 4 std, and above 1e-3 mean)."""

    mean_diameter: float
    std: float
    dmin: float | None = None
    dmax: float | None = None
    _lo: float = field(init=False, repr=False, compare=False)
    _hi: float = field(init=False, repr=False, compare=False)
    _prefix = "normal"

    def __post_init__(self):
        _check_diameter(self.spec, "MEAN", self.mean_diameter)
        if not math.isfinite(self.std) or self.std <= 0.0:
            raise ValueError(f"psd '{self.spec}': STD = {self.std!r} must be positive")
        self._truncate(max(self.mean_diameter - DEFAULT_TAIL_CUT * self.std, 1e-3 * self.mean_diameter),
                       self.mean_diameter + DEFAULT_TAIL_CUT * self.std)

    def _parameters(self):
        return (self.mean_diameter, self.std)

    def _z(self, d):
        return (d - self.mean_diameter) / self.std

    def _diameter(self, z):
        return self.mean_diameter + self.std * z


@dataclass(frozen=True)
class LogNormal(_TruncatedGaussian):
    """Lognormal distribution by number: ln d is normal with mean ln(median) and standard deviation
    sigma_ln; truncated to [dmin, dmax] [m] (default: median * exp(-+4 sigma_ln))."""

    median: float
    sigma_ln: float
    dmin: float | None = None
    dmax: float | None = None
    _lo: float = field(init=False, repr=False, compare=False)
    _hi: float = field(init=False, repr=False, compare=False)
    _prefix = "lognormal"

    def __post_init__(self):
        _check_diameter(self.spec, "MEDIAN", self.median)
        if not math.isfinite(self.sigma_ln) or self.sigma_ln <= 0.0:
            raise ValueError(f"psd '{self.spec}': SIGMA_LN = {self.sigma_ln!r} must be positive")
        cut = math.exp(DEFAULT_TAIL_CUT * self.sigma_ln)
        self._truncate(self.median / cut, self.median * cut)

    def _parameters(self):
        return (self.median, self.sigma_ln)

    def _z(self, d):
        with np.errstate(divide="ignore"):
            return np.log(np.maximum(d, 0.0) / self.median) / self.sigma_ln

    def _diameter(self, z):
        return self.median * np.exp(self.sigma_ln * z)


@dataclass(frozen=True, eq=False)
class Tabulated(SizeDistribution):
    """Piecewise-linear cumulative distribution by number through the points (diameters [m],
    cumulative fraction); the density is uniform between two points. ``label`` is the spec (the CSV
    path for a file)."""

    diameters: tuple[float, ...]
    cumulative: tuple[float, ...]
    label: str = "table"

    def __post_init__(self):
        d = np.asarray(self.diameters, dtype=np.float64)
        c = np.asarray(self.cumulative, dtype=np.float64)
        where = f"psd '{self.label}'"
        if d.ndim != 1 or d.shape != c.shape or d.size < 2:
            raise ValueError(f"{where}: needs at least two rows of (diameter, cumulative fraction)")
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(c))):
            raise ValueError(f"{where}: non-finite value in the table")
        for value in d:
            _check_diameter(self.label, "diameter", float(value))
        if np.any(np.diff(d) <= 0.0):
            raise ValueError(f"{where}: diameters must increase strictly")
        if np.any(c < 0.0) or np.any(c > 1.0):
            raise ValueError(f"{where}: cumulative fractions must lie in [0, 1] (not percent)")
        if np.any(np.diff(c) < 0.0) or c[-1] <= c[0]:
            raise ValueError(f"{where}: cumulative fractions must not decrease and must rise")

    @property
    def _table(self) -> tuple[np.ndarray, np.ndarray]:
        d = np.asarray(self.diameters, dtype=np.float64)
        c = np.asarray(self.cumulative, dtype=np.float64)
        # The first row is the smallest diameter, the last the largest: rescale to 0..1.
        return d, (c - c[0]) / (c[-1] - c[0])

    @property
    def bounds(self) -> tuple[float, float]:
        return (float(self.diameters[0]), float(self.diameters[-1]))

    @property
    def spec(self) -> str:
        return self.label

    def cdf(self, d):
        x, c = self._table
        return np.interp(d, x, c, left=0.0, right=1.0)

    def quantile(self, q):
        x, c = self._table
        # A flat run (no particles between its diameters) keeps its two end points only: np.interp then
        # maps q below the run's level below the gap and q above it above the gap.
        flat = np.diff(c) == 0.0
        keep = np.ones(len(c), dtype=bool)
        keep[1:-1] = ~(flat[:-1] & flat[1:])
        return np.interp(q, c[keep], x[keep])

    def _grid(self):
        x, c = self._table
        return x, np.diff(c)

    def __eq__(self, other):
        return (isinstance(other, Tabulated) and self.label == other.label
                and self.diameters == other.diameters and self.cumulative == other.cumulative)

    def __hash__(self):
        return hash((self.label, self.diameters, self.cumulative))


@dataclass(frozen=True, eq=False)
class ByVolume(SizeDistribution):
    """The number distribution of a powder whose distribution **by volume** is ``volume_dist``.

    Number density f(d) proportional to f_V(d) / d**3. A lognormal stays lognormal with the median
    divided by exp(3 sigma_ln**2) (same bounds); any other shape is tabulated on 4096 geometric cells.
    """

    volume_dist: SizeDistribution
    _number: SizeDistribution = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        v = self.volume_dist
        if isinstance(v, ByVolume):
            raise TypeError(f"psd '{self.spec}': volume: given twice")
        if isinstance(v, Mono):
            number: SizeDistribution = v
        elif isinstance(v, LogNormal):
            lo, hi = v.bounds
            number = LogNormal(v.median * math.exp(-3.0 * v.sigma_ln**2), v.sigma_ln, lo, hi)
        else:
            edges, weights = v._grid()
            mid = 0.5 * (edges[1:] + edges[:-1])
            cum = np.concatenate([[0.0], np.cumsum(weights / mid**3)])
            number = Tabulated(tuple(edges), tuple(cum / cum[-1]), label=self.spec)
        object.__setattr__(self, "_number", number)

    @property
    def bounds(self) -> tuple[float, float]:
        return self._number.bounds

    @property
    def spec(self) -> str:
        return "volume:" + self.volume_dist.spec

    def cdf(self, d):
        return self._number.cdf(d)

    def quantile(self, q):
        return self._number.quantile(q)

    def moment(self, k: float) -> float:
        return self._number.moment(k)

    def _grid(self):
        return self._number._grid()

    def volume_cdf(self, d):
        return self.volume_dist.cdf(d)

    def volume_quantile(self, q):
        return self.volume_dist.quantile(q)

    def __eq__(self, other):
        return isinstance(other, ByVolume) and self.volume_dist == other.volume_dist

    def __hash__(self):
        return hash(("volume", self.volume_dist))


def lognormal_from_datasheet(d10: float, d50: float, d90: float, dmin: float | None = None,
                             dmax: float | None = None) -> ByVolume:
    """Lognormal powder from the D10, D50, D90 [m] **by volume** of a datasheet.

    sigma_ln = ln(D90 / D10) / (2 * 1.2816) (1.2816 is the 90 % normal quantile) and median by volume =
    D50; D10 and D90 only set sigma_ln, so a datasheet that is not lognormal is matched at D50 only.
    Returns the number distribution (a :class:`ByVolume`), truncated to [dmin, dmax] if given.
    """
    spec = f"datasheet D10={d10!r} D50={d50!r} D90={d90!r}"
    for name, value in (("D10", d10), ("D50", d50), ("D90", d90)):
        _check_diameter(spec, name, value)
    if not d10 < d50 < d90:
        raise ValueError(f"psd '{spec}': needs D10 < D50 < D90")
    sigma = math.log(d90 / d10) / (2.0 * float(ndtri(0.9)))
    return ByVolume(LogNormal(d50, sigma, dmin, dmax))


#: named powders; each value is a spec string
PRESETS: dict[str, str] = {
    "316L-typical": "lognormal:2.1e-05:0.35:1.5e-05:4.5e-05",
}


def _floats(spec: str, fields: list[str], names: tuple[str, ...]) -> list[float]:
    values = []
    for name, text in zip(names, fields):
        try:
            values.append(float(text))
        except ValueError:
            raise ValueError(f"psd '{spec}': {name} = '{text}' is not a number") from None
    return values


def read_psd_csv(path: str) -> Tabulated:
    """Read a CSV of (diameter [m], cumulative fraction by number) rows; '#' starts a comment and a
    first line that is not numeric is taken as a header."""
    try:
        with open(path, encoding="utf-8") as stream:
            lines = stream.read().splitlines()
    except UnicodeDecodeError:
        raise ValueError(f"psd file '{path}': not a text CSV") from None
    rows = []
    header_allowed = True
    for number, line in enumerate(lines, start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.replace(";", ",").split(",")]
        try:
            if len(cells) != 2:
                raise ValueError
            rows.append((float(cells[0]), float(cells[1])))
        except ValueError:
            if header_allowed:
                header_allowed = False
                continue
            raise ValueError(f"psd file '{path}', line {number}: expected 'diameter, cumulative fraction'") from None
        header_allowed = False
    if len(rows) < 2:
        raise ValueError(f"psd file '{path}': needs at least two rows of (diameter, cumulative fraction)")
    d, c = zip(*rows)
    return Tabulated(tuple(d), tuple(c), label=path)


def parse_psd(spec: str) -> SizeDistribution:
    """Build a size distribution from its spec string (module docstring lists the forms).

    Raises ValueError naming the spec and the bad field; FileNotFoundError for a missing CSV.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"psd: empty or non-string spec {spec!r}")
    spec = spec.strip()
    if spec in PRESETS:
        return parse_psd(PRESETS[spec])
    if spec.startswith("volume:"):
        inner = spec[len("volume:"):].strip()
        if inner.startswith("volume:"):
            raise ValueError(f"psd '{spec}': volume: given twice")
        return ByVolume(parse_psd(inner))
    kind, _, rest = spec.partition(":")
    fields = rest.split(":") if rest else []
    shapes = {
        "mono": (("D",), ()),
        "uniform": (("DMIN", "DMAX"), ()),
        "normal": (("MEAN", "STD"), ("DMIN", "DMAX")),
        "lognormal": (("MEDIAN", "SIGMA_LN"), ("DMIN", "DMAX")),
    }
    if kind in shapes:
        required, optional = shapes[kind]
        if len(fields) not in (len(required), len(required) + len(optional)):
            form = ":".join((kind,) + required) + (f"[:{':'.join(optional)}]" if optional else "")
            raise ValueError(f"psd '{spec}': expected {form}")
        values = _floats(spec, fields, required + optional)
        if kind == "mono":
            return Mono(values[0])
        if kind == "uniform":
            return Uniform(values[0], values[1])
        cls = Normal if kind == "normal" else LogNormal
        return cls(*values)
    if os.path.exists(spec) or spec.lower().endswith((".csv", ".txt")):
        if not os.path.isfile(spec):
            raise FileNotFoundError(f"psd file '{spec}' not found")
        return read_psd_csv(spec)
    raise ValueError(f"psd '{spec}': unknown spec (expected mono:D, uniform:DMIN:DMAX, "
                     f"normal:MEAN:STD[:DMIN:DMAX], lognormal:MEDIAN:SIGMA_LN[:DMIN:DMAX], a CSV path, "
                     f"volume:<spec> or one of {sorted(PRESETS)})")
