"""Size distributions: spec parsing, inverse transforms, moments against closed forms, by-volume
conversion (Hatch-Choate), tabulated CSV input and bad input."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.special import ndtr
from scipy.stats import kstest

from powder.distributions import (
    PRESETS,
    ByVolume,
    LogNormal,
    Mono,
    Normal,
    Tabulated,
    Uniform,
    lognormal_from_datasheet,
    parse_psd,
)

SPECS = [
    "mono:2.5e-05",
    "uniform:1.7e-05:2.5e-05",
    "normal:2.5e-05:3e-06",
    "normal:2.5e-05:3e-06:2e-05:3.2e-05",
    "lognormal:2.1e-05:0.35",
    "lognormal:2.1e-05:0.35:1.5e-05:4.5e-05",
    "volume:lognormal:3e-05:0.3:1.5e-05:6e-05",
    "volume:uniform:1.7e-05:2.5e-05",
]


@pytest.mark.parametrize("spec", SPECS)
def test_spec_round_trip(spec):
    dist = parse_psd(spec)
    assert dist.spec == spec
    assert parse_psd(dist.spec) == dist


@pytest.mark.parametrize("spec", SPECS[1:])
def test_sampler_matches_cdf(spec):
    # One-sample KS of the inverse-transform sampler against the distribution's own cdf.
    dist = parse_psd(spec)
    sample = dist.sample(4000, np.random.default_rng(7))
    lo, hi = dist.bounds
    assert sample.min() >= lo and sample.max() <= hi
    assert kstest(sample, dist.cdf).pvalue > 0.01


@settings(max_examples=50, deadline=None)
@given(q=st.floats(0.001, 0.999), spec=st.sampled_from(SPECS[1:]))
def test_quantile_inverts_cdf(q, spec):
    dist = parse_psd(spec)
    assert dist.cdf(dist.quantile(q)) == pytest.approx(q, abs=1e-6)


def test_means_against_closed_forms():
    assert Uniform(17e-6, 25e-6).mean == pytest.approx(21e-6, rel=1e-12)
    assert Mono(25e-6).mean_volume == pytest.approx(math.pi / 6 * 25e-6**3, rel=1e-12)
    # Truncated normal: E = mu + s (phi(a) - phi(b)) / (Phi(b) - Phi(a)); the generic moment integrates
    # the cdf numerically over 4096 cells.
    mu, s, lo, hi = 25e-6, 4e-6, 22e-6, 40e-6
    a, b = (lo - mu) / s, (hi - mu) / s

    def pdf(x):
        return math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)

    exact = mu + s * (pdf(a) - pdf(b)) / (ndtr(b) - ndtr(a))
    assert Normal(mu, s, lo, hi).mean == pytest.approx(exact, rel=1e-6)
    # Truncated lognormal: E = m exp(s^2/2) (Phi(b - s) - Phi(a - s)) / (Phi(b) - Phi(a)), a = ln(lo/m)/s.
    m, s, lo, hi = 21e-6, 0.35, 15e-6, 45e-6
    a, b = math.log(lo / m) / s, math.log(hi / m) / s
    exact = m * math.exp(s * s / 2) * (ndtr(b - s) - ndtr(a - s)) / (ndtr(b) - ndtr(a))
    assert LogNormal(m, s, lo, hi).mean == pytest.approx(exact, rel=1e-6)


def test_preset_316l():
    dist = parse_psd("316L-typical")
    assert isinstance(dist, LogNormal)
    assert (dist.median, dist.sigma_ln, dist.bounds) == (21e-6, 0.35, (15e-6, 45e-6))
    assert parse_psd(PRESETS["316L-typical"]) == dist


def test_hatch_choate_by_volume():
    # By number, the volume-weighted median of a lognormal is median * exp(3 sigma^2) (no truncation to
    # speak of at 6 sigma); ByVolume inverts that.
    m, s = 20e-6, 0.3
    wide = (m * math.exp(-6 * s), m * math.exp(12 * s))
    number = LogNormal(m, s, *wide)
    assert number.volume_quantile(0.5) == pytest.approx(m * math.exp(3 * s * s), rel=1e-4)
    by_volume = ByVolume(LogNormal(m * math.exp(3 * s * s), s, *wide))
    assert by_volume.quantile(0.5) == pytest.approx(m, rel=1e-6)


def test_by_volume_tabulated_round_trip():
    # ByVolume of a non-lognormal is tabulated: the d^3-weighted cdf of its samples is the given one.
    volume = Uniform(17e-6, 25e-6)
    dist = ByVolume(volume)
    d = np.sort(dist.sample(40000, np.random.default_rng(3)))
    weighted = np.cumsum(d**3) / np.sum(d**3)
    assert np.max(np.abs(weighted - volume.cdf(d))) < 0.01
    grid = np.linspace(17e-6, 25e-6, 9)
    assert np.allclose(dist.volume_cdf(grid), volume.cdf(grid), atol=1e-12)
    # By number it leans to the small end: the number median is below the volume median.
    assert dist.quantile(0.5) < volume.quantile(0.5)


def test_datasheet_lognormal():
    d10, d50, d90 = 18e-6, 30e-6, 55e-6  # not exactly lognormal: d10 d90 != d50^2
    dist = lognormal_from_datasheet(d10, d50, d90)
    assert dist.volume_quantile(0.5) == pytest.approx(d50, rel=1e-12)
    # ln D90 - ln D10 = 2 z90 sigma sets sigma; the model's D10, D90 lie symmetric about D50 in ln d
    # (the default cut at 4 sigma moves these quantiles by about 1e-4 relative).
    assert dist.volume_quantile(0.1) == pytest.approx(d50 * math.sqrt(d10 / d90), rel=1e-3)
    assert dist.volume_quantile(0.9) == pytest.approx(d50 * math.sqrt(d90 / d10), rel=1e-3)
    # the number distribution behind it has the Hatch-Choate median
    sigma = math.log(d90 / d10) / (2 * 1.2815515655446004)
    assert dist.quantile(0.5) == pytest.approx(d50 * math.exp(-3 * sigma**2), rel=2e-3)


def test_csv_table(tmp_path):
    path = tmp_path / "psd.csv"
    path.write_text("diameter_m, cumulative\n# comment\n1.5e-5, 0.0\n2.0e-5, 0.5\n2.5e-5, 0.5\n3.0e-5, 1.0\n")
    dist = parse_psd(str(path))
    assert isinstance(dist, Tabulated) and dist.spec == str(path)
    assert dist.cdf(1.75e-5) == pytest.approx(0.25)
    # No particles between 20 and 25 um: the flat run of the cumulative curve.
    d = dist.sample(20000, np.random.default_rng(1))
    assert not np.any((d > 2.0001e-5) & (d < 2.4999e-5))
    assert dist.quantile(0.75) == pytest.approx(2.75e-5)
    assert dist.mean == pytest.approx(0.5 * 1.75e-5 + 0.5 * 2.75e-5, rel=1e-12)


@pytest.mark.parametrize("spec, words", [
    ("mono:-1e-6", ["mono:-1e-06", "D"]),
    ("mono:0", ["D"]),
    ("uniform:3e-5:2e-5", ["DMIN", "DMAX"]),
    ("normal:2e-5:-1e-6", ["STD"]),
    ("lognormal:2e-5:0.3:4e-5:3e-5", ["DMIN", "DMAX"]),
    ("uniform:2e-5", ["uniform:DMIN:DMAX"]),
    ("mono:abc", ["D", "abc"]),
    ("mono:25", ["25", "metres"]),
    ("gamma:1:2", ["gamma:1:2", "unknown"]),
    ("volume:volume:mono:2e-5", ["volume"]),
])
def test_bad_specs(spec, words):
    with pytest.raises(ValueError) as info:
        parse_psd(spec)
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_bad_csv(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.csv"):
        parse_psd(str(tmp_path / "missing.csv"))
    cases = {
        "garbage.csv": "d,c\n1e-5,0\nxyz,0.5\n",
        "percent.csv": "1e-5,0\n2e-5,50\n3e-5,100\n",
        "decreasing.csv": "1e-5,0\n2e-5,0.8\n3e-5,0.5\n",
        "short.csv": "1e-5,0\n",
        "binary.csv": None,
    }
    for name, text in cases.items():
        path = tmp_path / name
        if text is None:
            path.write_bytes(b"\xff\xfe\x00\x81\x00")
        else:
            path.write_text(text)
        with pytest.raises(ValueError) as info:
            parse_psd(str(path))
        assert name in str(info.value) and "\n" not in str(info.value)
