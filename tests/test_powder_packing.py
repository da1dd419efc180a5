"""Rain-and-settle packing: geometry (no overlap, every sphere held), Visscher-Bolsterli bulk figures,
reproducibility, the recoater cut, the relaxation and the layer packing fraction's definition."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from powder import generate_bed, parse_psd, rain_and_settle, recoater_cut
from powder.metrics import (
    coordination_numbers,
    max_overlap,
    packing_fraction,
    packing_profile,
    psd_report,
    slab_volume,
    support_check,
)
from powder.packing import rain_to_height
from powder.relax import relax


def _pile(spec, box, n, seed, periodic=True):
    rng = np.random.default_rng(seed)
    return rain_and_settle(parse_psd(spec).sample(n, rng), box, rng, periodic=periodic)


@pytest.mark.parametrize("spec, box, n, periodic", [
    ("mono:1e-3", (8e-3, 8e-3), 1500, True),
    ("uniform:0.5e-3:1e-3", (6e-3, 5e-3), 1500, True),
    ("lognormal:21e-6:0.35:15e-6:45e-6", (0.3e-3, 0.25e-3), 1500, True),
    ("uniform:0.3e-3:1e-3", (2.5e-3, 3.5e-3), 800, True),  # under 4 diameters: several images
    ("mono:1e-3", (5e-3, 4e-3), 800, False),  # walls
    ("uniform:0.4e-3:1e-3", (5e-3, 6e-3), 800, False),
])
def test_exact_settle_geometry(spec, box, n, periodic):
    pile = _pile(spec, box, n, seed=11, periodic=periodic)
    c, r = pile.centers, pile.radii
    assert np.all(pile.status > 0)  # no sphere gave up
    assert max_overlap(c, r, box, periodic) <= 1e-9
    assert np.all(support_check(c, r, box, periodic, tolerance=1e-9))
    assert np.all(c[:, 2] >= r * (1 - 1e-12))
    if periodic:
        assert np.all((c[:, :2] >= 0) & (c[:, :2] < np.array(box)))
    else:
        assert np.all(c[:, :2] - r[:, None] >= -1e-12 * r[:, None])
        assert np.all(c[:, :2] + r[:, None] <= np.array(box) + 1e-12 * r[:, None])


def test_bulk_visscher_bolsterli():
    # Visscher & Bolsterli (1972): rain-and-settle of equal spheres packs at phi = 0.58 with each sphere
    # on three supports, hence a mean coordination of 2 * 3 = 6 in the bulk. Box 12 x 12 d, ~27 d deep;
    # the bulk slab leaves 4 d at the floor and at the top.
    d = 1e-3
    pile = rain_and_settle(np.full(4000, d), (12 * d, 12 * d), seed=5)
    c, r = pile.centers, pile.radii
    top = c[:, 2].max()
    assert top > 24 * d
    z0, z1 = 4 * d, top - 4 * d
    phi = packing_profile(c, r, pile.box, [z0, z1])[0]
    assert phi == pytest.approx(0.58, abs=0.01)
    z = coordination_numbers(c, r, pile.box, tolerance=1e-7)
    bulk = (c[:, 2] > z0) & (c[:, 2] < z1)
    assert z[bulk].mean() == pytest.approx(6.0, abs=0.1)
    # the floor layer is looser than the bulk (a wall effect), the profile flat inside
    profile = packing_profile(c, r, pile.box, np.arange(z0, z1, 2 * d))
    assert np.all(np.abs(profile - phi) < 0.04)
    assert packing_profile(c, r, pile.box, [0.0, d])[0] < phi - 0.03


def test_reproducible_bit_for_bit():
    a = generate_bed("uniform:17e-6:25e-6", seed=3)
    b = generate_bed("uniform:17e-6:25e-6", seed=3)
    assert a.centers.tobytes() == b.centers.tobytes() and a.radii.tobytes() == b.radii.tobytes()
    assert a.packing_fraction == b.packing_fraction
    c = generate_bed("uniform:17e-6:25e-6", seed=4)
    assert c.centers.shape != a.centers.shape or not np.array_equal(c.centers, a.centers)


def test_seed_bed_layers():
    # The seed's bed: 0.5 x 0.16 mm, H = 30 um; phi_layer over 5 seeds must spread by <= 0.015.
    for spec in ("mono:25e-6", "uniform:17e-6:25e-6"):
        beds = [generate_bed(spec, box=(0.5e-3, 0.16e-3), layer_height=0.03e-3, seed=s) for s in range(5)]
        phis = np.array([b.packing_fraction for b in beds])
        assert np.std(phis) <= 0.015
        for bed in beds:
            assert np.all(bed.centers[:, 2] + bed.radii <= bed.layer_height)
            assert max_overlap(bed.centers, bed.radii, bed.box) <= 0.005
            assert bed.packing_fraction == pytest.approx(
                np.sum(4 / 3 * math.pi * bed.radii**3) / (0.5e-3 * 0.16e-3 * 0.03e-3), rel=1e-12)


def test_recoater_cut_and_psd_bias():
    dist = parse_psd("lognormal:21e-6:0.35:15e-6:45e-6")
    bed = generate_bed(dist, box=(0.4e-3, 0.4e-3), layer_height=0.05e-3, seed=2, relax=False)
    full = rain_to_height(dist, (0.4e-3, 0.4e-3), 0.05e-3, np.random.default_rng(2))
    kept = full.centers[:, 2] + full.radii <= 0.05e-3
    assert np.array_equal(np.sort(bed.radii), np.sort(full.radii[kept]))
    assert np.array_equal(np.sort(bed.rained_diameters), np.sort(2 * full.radii))
    lower = recoater_cut(bed, 0.04e-3)
    assert len(lower) < len(bed) and np.all(lower.centers[:, 2] + lower.radii <= 0.04e-3)
    report = psd_report(dist, bed.rained_diameters, bed.diameters)
    # The rained spheres follow the requested PSD (two-sample KS does not reject at alpha = 0.01) ...
    assert report["ks_before_pvalue"] > 0.01
    # ... the cut keeps the small spheres of the upper layer and drops the big ones.
    assert report["cut_bias_mean"] < 0 and report["cut_bias_d50_volume"] < 0


def test_rained_psd_ks_uniform():
    bed = generate_bed("uniform:17e-6:25e-6", box=(0.5e-3, 0.5e-3), layer_height=0.06e-3, seed=9)
    report = psd_report(parse_psd("uniform:17e-6:25e-6"), bed.rained_diameters, bed.diameters)
    assert report["rained_count"] > 2000
    assert report["ks_before_pvalue"] > 0.01


def test_relaxation_keeps_the_packing():
    d = 25e-6
    pile = rain_and_settle(np.full(2500, d), (0.3e-3, 0.3e-3), seed=1)
    moved = relax(pile.centers, pile.radii, pile.box)
    assert max_overlap(moved, pile.radii, pile.box) <= 0.005
    shift = moved - pile.centers
    shift[:, :2] -= np.array(pile.box) * np.round(shift[:, :2] / np.array(pile.box))
    assert np.max(np.linalg.norm(shift, axis=1)) < 0.02 * d
    # gravity compacts (never lifts) the pile on average
    assert np.mean(shift[:, 2]) < 0
    top = pile.centers[:, 2].max()
    before = packing_profile(pile.centers, pile.radii, pile.box, [2 * d, top - 3 * d])[0]
    after = packing_profile(moved, pile.radii, pile.box, [2 * d, top - 3 * d])[0]
    assert after == pytest.approx(before, abs=0.005)


def test_relaxation_removes_overlap():
    # Two spheres pushed 3 % into each other on the substrate are pushed apart to within 0.5 %.
    r = 10e-6
    centers = np.array([[50e-6, 50e-6, r], [50e-6 + 2 * r * 0.97, 50e-6, r]])
    radii = np.array([r, r])
    assert max_overlap(centers, radii, (100e-6, 100e-6)) == pytest.approx(0.03, rel=1e-9)
    moved = relax(centers, radii, (100e-6, 100e-6), steps=3000)
    assert max_overlap(moved, radii, (100e-6, 100e-6)) <= 0.005


@settings(max_examples=40, deadline=None)
@given(z=st.floats(-3.0, 3.0), r=st.floats(0.1, 2.0), cut=st.floats(-2.0, 2.0))
def test_slab_volumes_add_up(z, r, cut):
    # V(a <= z <= b) + V(b <= z <= c) = V(a <= z <= c), and a slab holding the sphere has all of it.
    whole = slab_volume([z], [r], -10.0, 10.0)[0]
    assert whole == pytest.approx(4 / 3 * math.pi * r**3, rel=1e-12)
    parts = slab_volume([z], [r], -10.0, cut)[0] + slab_volume([z], [r], cut, 10.0)[0]
    assert parts == pytest.approx(whole, rel=1e-12)
    if abs(cut - z) < 1e-12:
        assert slab_volume([z], [r], -10.0, cut)[0] == pytest.approx(whole / 2)


def test_packing_fraction_simple_cubic():
    # Spheres of diameter d on a square grid of pitch d, H = d: phi = (pi/6 d^3) / d^3 = pi/6.
    d, n = 1e-5, 6
    x, y = np.meshgrid((np.arange(n) + 0.5) * d, (np.arange(n) + 0.5) * d)
    centers = np.stack([x.ravel(), y.ravel(), np.full(n * n, d / 2)], axis=1)
    radii = np.full(n * n, d / 2)
    assert packing_fraction(centers, radii, (n * d, n * d), d) == pytest.approx(math.pi / 6, rel=1e-12)
    # With H = 2 d the same spheres fill half as much; with H = d / 2 the half spheres give pi/6 again.
    assert packing_fraction(centers, radii, (n * d, n * d), 2 * d) == pytest.approx(math.pi / 12, rel=1e-12)
    assert packing_fraction(centers, radii, (n * d, n * d), d / 2) == pytest.approx(math.pi / 6, rel=1e-12)


@pytest.mark.parametrize("kwargs, words", [
    ({"psd": "mono:-25e-6"}, ["mono:-2.5e-05", "D"]),
    ({"psd": "uniform:25e-6:17e-6"}, ["DMIN", "DMAX"]),
    ({"psd": "mono:25e-6", "layer_height": 10e-6}, ["layer_height", "smallest"]),
    ({"psd": "mono:25e-6", "box": (0.5e-3, 40e-6)}, ["box", "too small"]),
    ({"psd": "mono:25e-6", "box": (0.5e-3, -1.0)}, ["box"]),
    ({"psd": "mono:25e-6", "seed": -1}, ["seed"]),
    ({"psd": "mono:25e-6", "layer_height": float("nan")}, ["layer_height"]),
    ({"psd": "mono:25e-6", "box": (1.0, 1.0), "layer_height": 1e-3}, ["spheres"]),
])
def test_bad_bed_input(kwargs, words):
    with pytest.raises(ValueError) as info:
        generate_bed(**kwargs)
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message


def test_support_check_itself():
    # Three touching spheres on the substrate and a fourth in their pocket (a regular tetrahedron of edge
    # d: the top centre is d sqrt(2/3) above the others) is held; moved sideways onto one sphere, or
    # lifted, it is not.
    d, r = 1.0, 0.5
    base = np.array([[0.0, 0.0, r], [d, 0.0, r], [d / 2, d * math.sqrt(3) / 2, r]]) + [5.0, 5.0, 0.0]
    apex = base.mean(axis=0) + [0.0, 0.0, d * math.sqrt(2.0 / 3.0)]
    radii = np.full(4, r)
    box = (20.0, 20.0)
    assert np.all(support_check(np.vstack([base, apex]), radii, box))
    off = base[0] + [0.3 * d, 0.0, math.sqrt(d**2 - (0.3 * d) ** 2)]  # touching sphere 0 only
    assert list(support_check(np.vstack([base, off]), radii, box)) == [True, True, True, False]
    lifted = apex + [0.0, 0.0, 1e-6]
    assert not support_check(np.vstack([base, lifted]), radii, box)[3]
    assert max_overlap(np.vstack([base, apex - [0.0, 0.0, 0.01]]), radii, box) == pytest.approx(
        0.01 * math.sqrt(2.0 / 3.0), rel=0.01)


def test_layer_is_complete_when_raining_stops():
    # Raining stops after two batches that all came to rest above H; ten more batches must not put a
    # single sphere under the blade (else the layer would depend on when raining stopped).
    from powder.packing import RainSettler

    dist, box, height = parse_psd("uniform:17e-6:25e-6"), (0.5e-3, 0.16e-3), 0.03e-3
    for seed in range(3):
        rng = np.random.default_rng(seed)
        pile = rain_to_height(dist, box, height, rng)
        settler = RainSettler(box, dist.bounds[1], expected_height=4 * height)
        settler.drop(2 * pile.radii, _replay_uniforms(seed, dist, box, len(pile.radii)))
        assert np.array_equal(settler.packing().centers, pile.centers)  # same rain, replayed
        batch = math.ceil(box[0] * box[1] / dist.moment(2))
        for _ in range(10):
            d = dist.sample(batch, rng)
            settler.drop(d, rng.random((batch, 2)))
        more = settler.packing()
        assert np.sum(more.centers[:, 2] + more.radii <= height) == np.sum(pile.centers[:, 2] + pile.radii <= height)


def _replay_uniforms(seed, dist, box, count):
    """The drop points rain_to_height drew: per batch, diameters first, then (batch, 2) uniforms."""
    rng = np.random.default_rng(seed)
    batch = math.ceil(box[0] * box[1] / dist.moment(2))
    uniforms = []
    while sum(len(u) for u in uniforms) < count:
        dist.sample(batch, rng)
        uniforms.append(rng.random((batch, 2)))
    return np.concatenate(uniforms)[:count]
