"""Sampling beds and meshes onto lattices: site geometry, grain ids, masses, the volume error and its
convergence with dx, periodic wrapping, watertight-mesh sampling and bad input."""

import itertools
import math

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from powder import Bed, generate_bed, sample_bed, sample_mesh
from powder.discretize import grain_volume_errors, make_lattice


def _bed(centers, radii, box, periodic=True):
    centers = np.asarray(centers, dtype=float).reshape(-1, 3)
    return Bed(centers=centers, radii=np.asarray(radii, dtype=float), box=box, layer_height=1.0, seed=0,
               psd="test", packing_fraction=0.0, periodic=periodic)


@pytest.fixture(scope="module")
def seed_bed():
    return generate_bed("uniform:17e-6:25e-6", box=(0.5e-3, 0.16e-3), layer_height=0.03e-3, seed=1)


@pytest.mark.parametrize("lattice", ["sc", "hcp"])
def test_particles_belong_to_their_grain(seed_bed, lattice):
    dx, lz, rho = 2.5e-6, 0.04e-3, 8020.0
    ps = sample_bed(seed_bed, dx, lz, rho, lattice)
    grain = ps.grain >= 0
    c = seed_bed.centers[ps.grain[grain]]
    delta = ps.position[grain] - c
    delta[:, :2] -= np.array(seed_bed.box) * np.round(delta[:, :2] / np.array(seed_bed.box))
    assert np.all(np.linalg.norm(delta, axis=1) < seed_bed.radii[ps.grain[grain]])
    sub = ~grain
    assert np.all(ps.position[sub, 2] < 0) and np.all(ps.position[sub, 2] > -lz - dx)
    assert np.all(ps.position[grain, 2] > 0)
    assert np.all((ps.position[:, :2] >= 0) & (ps.position[:, :2] < np.array(seed_bed.box)))
    assert ps.grain.dtype == np.int64 and set(np.unique(ps.grain)) <= set(range(-1, len(seed_bed)))
    lat = make_lattice(lattice, dx, seed_bed.box, periodic=True)
    assert np.allclose(ps.volume, lat.cell_volume) and np.allclose(ps.mass, rho * ps.volume)
    # no two particles share a site; every site of a periodic lattice is at least dx (hcp: ~dx) apart
    shifted = ps.position + [0.0, 0.0, 0.5]
    nearest, _ = cKDTree(shifted, boxsize=[*seed_bed.box, 1.0]).query(shifted, k=2)
    assert nearest[:, 1].min() > 0.97 * dx
    # the block is whole layers of the whole box
    layers = round(lz / lat.az)
    assert sub.sum() == layers * lat.nx * lat.ny


def test_simple_cubic_cell_and_hcp_cell():
    assert make_lattice("sc", 2e-6).cell_volume == pytest.approx(8e-18)
    hcp = make_lattice("hcp", 2e-6)
    assert hcp.cell_volume == pytest.approx(8e-18 / math.sqrt(2))
    # an unstretched hcp block: 12 nearest neighbours at dx inside
    bed = _bed(np.zeros((0, 3)), np.zeros(0), (40e-6, 40e-6), periodic=False)
    ps = sample_bed(bed, 2e-6, 20e-6, 1000.0, "hcp")
    tree = cKDTree(ps.position)
    middle = np.argmin(np.linalg.norm(ps.position - [20e-6, 20e-6, -10e-6], axis=1))
    dist, _ = tree.query(ps.position[middle], k=14)
    assert np.allclose(dist[1:13], 2e-6, rtol=1e-9) and dist[13] > 2e-6 * 1.1


def test_volume_error_shrinks_with_dx():
    rng = np.random.default_rng(4)
    d = 20e-6
    n = 40
    centers = np.column_stack([rng.uniform(0, 400e-6, n), rng.uniform(0, 400e-6, n), rng.uniform(d, 5 * d, n)])
    bed = _bed(centers, np.full(n, d / 2), (400e-6, 400e-6))  # overlaps do not matter for this count
    rms, bias = [], []
    for k in (4, 8, 16, 32):
        dx = d / k
        ps = sample_bed(bed, dx, 0.0, 1.0)
        err = grain_volume_errors(ps, bed)
        rms.append(np.sqrt(np.mean(err**2)))
        bias.append(abs(ps.volume_error))
    assert all(a > b for a, b in itertools.pairwise(rms))
    # lattice counting error of a sphere ~ (dx / d)^(3/2) or faster: 8x finer gives at least 10x smaller
    assert rms[-1] < rms[0] / 10
    assert bias[-1] < 0.01


def test_single_sphere_counts():
    # A sphere of radius 1.5 dx centred on a site of the sc lattice holds exactly the sites with
    # i^2 + j^2 + k^2 < 2.25: the centre, 6 face and 12 edge neighbours (the 8 corners lie at sqrt 3).
    dx = 1e-6
    bed = _bed([[10.5e-6, 10.5e-6, 10.5e-6]], [1.5e-6], (20e-6, 20e-6))
    ps = sample_bed(bed, dx, 0.0, 1.0)
    assert len(ps) == 19 and np.all(ps.grain == 0)
    assert ps.volume_error == pytest.approx(19 * dx**3 / (4 / 3 * math.pi * 1.5e-6**3) - 1)


def test_periodic_wrap_of_a_sphere_across_the_side():
    dx = 1e-6
    inside = sample_bed(_bed([[10.5e-6, 10.5e-6, 6e-6]], [5e-6], (20e-6, 20e-6)), dx, 0.0, 1.0)
    across = sample_bed(_bed([[0.5e-6, 19.5e-6, 6e-6]], [5e-6], (20e-6, 20e-6)), dx, 0.0, 1.0)
    assert len(across) == len(inside)
    assert np.all((across.position[:, :2] >= 0) & (across.position[:, :2] < 20e-6))


def test_mesh_sampling():
    dx = 2e-6
    block = trimesh.creation.box(extents=(100e-6, 60e-6, 40e-6))
    block.apply_translation((50e-6, 30e-6, -20e-6))
    ps = sample_mesh(block, dx, 8020.0)
    assert len(ps) == 50 * 30 * 20 and ps.volume_error == pytest.approx(0.0, abs=1e-12)
    assert np.all(ps.grain == -1) and np.allclose(ps.mass, 8020.0 * dx**3)
    # a sphere mesh: the error shrinks with dx
    ball = trimesh.creation.icosphere(subdivisions=4, radius=30e-6)
    errors = [abs(sample_mesh(ball, h, 1.0).volume_error) for h in (6e-6, 3e-6, 1.5e-6)]
    assert errors[-1] < errors[0] and errors[-1] < 0.01
    with pytest.raises(ValueError, match="watertight"):
        open_mesh = trimesh.Trimesh(block.vertices, block.faces[:-2])
        sample_mesh(open_mesh, dx, 1.0)


def test_mesh_as_substrate(seed_bed):
    dx = 2.5e-6
    part = trimesh.creation.box(extents=(0.5e-3, 0.16e-3, 20e-6))
    part.apply_translation((0.25e-3, 0.08e-3, -10e-6))
    with_mesh = sample_bed(seed_bed, dx, 0.0, 8020.0, substrate_mesh=part)
    with_block = sample_bed(seed_bed, dx, 20e-6, 8020.0)
    assert np.sum(with_mesh.grain == -1) == np.sum(with_block.grain == -1)
    assert np.array_equal(with_mesh.position[with_mesh.grain >= 0], with_block.position[with_block.grain >= 0])
    # a part larger than the periodic box is clipped to it, not wrapped onto itself
    big = trimesh.creation.box(extents=(0.7e-3, 0.3e-3, 20e-6))
    big.apply_translation((0.25e-3, 0.08e-3, -10e-6))
    clipped = sample_bed(seed_bed, dx, 0.0, 8020.0, substrate_mesh=big)
    assert np.sum(clipped.grain == -1) == np.sum(with_block.grain == -1)


@pytest.mark.parametrize("kwargs, words", [
    ({"dx": 3e-6}, ["dx", "divide"]),
    ({"dx": -1e-6}, ["dx"]),
    ({"dx": 1e-4}, ["dx", "largest"]),
    ({"density": -1.0}, ["density"]),
    ({"substrate_thickness": -1e-6}, ["substrate_thickness"]),
    ({"lattice": "fcc"}, ["lattice", "fcc"]),
])
def test_bad_sampling_input(seed_bed, kwargs, words):
    args = {"dx": 2.5e-6, "substrate_thickness": 0.04e-3, "density": 8020.0, "lattice": "sc", **kwargs}
    with pytest.raises(ValueError) as info:
        sample_bed(seed_bed, **args)
    assert "\n" not in str(info.value)
    for word in words:
        assert word in str(info.value)
