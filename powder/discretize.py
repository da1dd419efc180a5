"""Sampling a powder bed (and a substrate) onto SPH particles on a lattice.

A particle sits on every lattice site inside a sphere (its grain id is the sphere's index) or inside the
substrate (grain -1): a block of thickness Lz under the bed (top at z = 0) or any watertight mesh. Each
particle carries the volume of its lattice cell and mass = density * volume.

Lattices (dx is the nearest-neighbour distance, sites at height z_k = (k + 1/2) a_z, k < 0 below z = 0):

- ``sc``: simple cubic, sites ((i + 1/2) dx, (j + 1/2) dx, (k + 1/2) dx), cell volume dx^3 (the seed's);
- ``hcp``: hexagonal close packed, triangular layers A B A B of spacing a_z = dx sqrt(2/3), rows of spacing
  a_y = dx sqrt(3)/2, layer B shifted by (dx/2, a_y/3); cell volume a_x a_y a_z = dx^3 / sqrt(2).

A periodic bed needs whole numbers of cells across the box: for ``sc`` Lx / dx and Ly / dx must be
integers; ``hcp`` stretches a_x and a_y slightly to fit (an even number of rows) and reports the actual
cell volume. The volume error of a sampled bed is (N_grain V_cell - sum 4/3 pi r^3) / sum 4/3 pi r^3.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Lattice", "ParticleSet", "grain_volume_errors", "make_lattice", "sample_bed", "sample_mesh"]

_CHUNK = 2_000_000


@dataclass(frozen=True)
class Lattice:
    """A lattice of sites; kind 'sc' or 'hcp'; ax, ay, az: site, row and layer spacings [m];
    dx: nearest-neighbour distance [m]; nx, ny: cells across a periodic box (0 when not periodic)."""

    kind: str
    dx: float
    ax: float
    ay: float
    az: float
    nx: int = 0
    ny: int = 0

    @property
    def cell_volume(self) -> float:
        """Volume of one lattice cell [m^3]."""
        return self.ax * self.ay * self.az

    def sublattices(self):
        """(k step, k offset, x shift per row parity, x shift, y shift) [cells] of each family of layers."""
        if self.kind == "sc":
            return [(1, 0, 0.0, 0.5, 0.5)]
        return [(2, 0, 0.5, 0.5, 0.5), (2, 1, 0.5, 1.0, 0.5 + 1.0 / 3.0)]

    def column_xy(self, i, j, row_shift: float, x_shift: float, y_shift: float):
        """Site coordinates x, y [m] of columns (i, j) of one sublattice."""
        x = (i + x_shift + row_shift * np.mod(j, 2)) * self.ax
        y = (j + y_shift) * self.ay
        return x, y


def make_lattice(kind: str, dx: float, box=None, periodic: bool = False) -> Lattice:
    """Lattice of nearest-neighbour distance dx [m]; fitted to a periodic box (Lx, Ly) [m] if given."""
    if kind not in ("sc", "hcp"):
        raise ValueError(f"lattice = {kind!r} must be 'sc' or 'hcp'")
    try:
        dx = float(dx)
    except (TypeError, ValueError):
        raise ValueError(f"dx = {dx!r} must be a length in metres") from None
    if not (math.isfinite(dx) and dx > 0.0):
        raise ValueError(f"dx = {dx!r} must be a positive length in metres")
    if kind == "sc":
        ax = ay = az = dx
    else:
        ax, ay, az = dx, dx * math.sqrt(3.0) / 2.0, dx * math.sqrt(2.0 / 3.0)
    if not (periodic and box is not None):
        return Lattice(kind, dx, ax, ay, az)
    lx, ly = box
    if kind == "sc":
        nx, ny = round(lx / dx), round(ly / dx)
        if nx < 1 or ny < 1 or abs(nx * dx - lx) > 1e-6 * dx or abs(ny * dx - ly) > 1e-6 * dx:
            raise ValueError(f"dx = {dx!r} m does not divide the periodic box ({lx!r}, {ly!r}) m: "
                             "Lx / dx and Ly / dx must be integers")
        return Lattice(kind, dx, lx / nx, ly / ny, az, nx, ny)
    nx = max(1, round(lx / ax))
    ny = max(2, 2 * round(ly / (2.0 * ay)))
    return Lattice(kind, dx, lx / nx, ly / ny, az, nx, ny)


@dataclass(frozen=True, eq=False)
class ParticleSet:
    """SPH particles of a bed and its substrate.

    position: (N, 3) [m]; volume: (N,) lattice cell volume [m^3]; mass: (N,) density * volume [kg];
    grain: (N,) int64 sphere index, -1 for the substrate; dx: lattice spacing [m]; volume_error: relative
    error of the grains' sampled volume against the exact sphere volume (nan without grains);
    density: [kg/m^3]; lattice: 'sc' or 'hcp'; substrate_thickness: actual thickness of the block [m].
    """

    position: np.ndarray
    volume: np.ndarray
    mass: np.ndarray
    grain: np.ndarray
    dx: float
    volume_error: float
    density: float = float("nan")
    lattice: str = "sc"
    substrate_thickness: float = 0.0

    def __len__(self) -> int:
        return len(self.grain)


def _ranges(lo, hi):
    """Integer ranges [lo, hi] (inclusive, arrays (n,)) expanded: (owner (T,), value (T,))."""
    count = np.maximum(hi - lo + 1, 0)
    owner = np.repeat(np.arange(len(lo)), count)
    start = np.cumsum(count) - count
    value = np.arange(int(count.sum()), dtype=np.int64) - np.repeat(start, count) + np.repeat(lo, count)
    return owner, value


def _boxes(lo_x, hi_x, lo_y, hi_y):
    """All integer (i, j) in per-item boxes [lo_x, hi_x] x [lo_y, hi_y]; returns (owner, i, j)."""
    owner, i = _ranges(lo_x, hi_x)
    owner2, j_local = _ranges(np.zeros(len(owner), dtype=np.int64), (hi_y - lo_y)[owner])
    return owner[owner2], i[owner2], j_local + lo_y[owner[owner2]]


def _sites_in_spheres(lattice: Lattice, centers, radii, periodic: bool, box):
    """Lattice sites strictly inside the spheres: (site keys (T, 3) int64 i, j, k; grain (T,); power (T,))."""
    keys, grains, powers = [], [], []
    for step, k_off, row_shift, x_shift, y_shift in lattice.sublattices():
        margin = 1 + row_shift
        i_lo = np.floor((centers[:, 0] - radii) / lattice.ax - x_shift - margin).astype(np.int64)
        i_hi = np.ceil((centers[:, 0] + radii) / lattice.ax - x_shift).astype(np.int64)
        j_lo = np.floor((centers[:, 1] - radii) / lattice.ay - y_shift).astype(np.int64)
        j_hi = np.ceil((centers[:, 1] + radii) / lattice.ay - y_shift).astype(np.int64)
        per = (i_hi - i_lo + 1) * (j_hi - j_lo + 1)
        bounds = np.concatenate([[0], np.cumsum(per)])
        # Chunks of spheres, so that the columns of one chunk stay under _CHUNK.
        cuts = np.searchsorted(bounds, np.arange(0, bounds[-1] + _CHUNK, _CHUNK))
        cuts = np.unique(np.clip(cuts, 0, len(radii)))
        for a, b in itertools.pairwise(cuts):
            owner, i, j = _boxes(i_lo[a:b], i_hi[a:b], j_lo[a:b], j_hi[a:b])
            owner += a
            x, y = lattice.column_xy(i, j, row_shift, x_shift, y_shift)
            rho2 = (x - centers[owner, 0]) ** 2 + (y - centers[owner, 1]) ** 2
            hit = rho2 < radii[owner] ** 2
            owner, i, j, rho2 = owner[hit], i[hit], j[hit], rho2[hit]
            half = np.sqrt(radii[owner] ** 2 - rho2)
            cz = centers[owner, 2]
            # layers k = step q + k_off with |z_k - cz| < half, z_k = (k + 1/2) az
            q_lo = np.floor(((cz - half) / lattice.az - 0.5 - k_off) / step).astype(np.int64) + 1
            q_hi = np.ceil(((cz + half) / lattice.az - 0.5 - k_off) / step).astype(np.int64) - 1
            col, q = _ranges(q_lo, q_hi)
            k = step * q + k_off
            z = (k + 0.5) * lattice.az
            g = owner[col]
            inside = (z - cz[col]) ** 2 + rho2[col] < radii[g] ** 2
            keep = inside & (k >= 0)
            g, k, col, z = g[keep], k[keep], col[keep], z[keep]
            ii, jj = i[col], j[col]
            if periodic:
                ii, jj = np.mod(ii, lattice.nx), np.mod(jj, lattice.ny)
            keys.append(np.stack([ii, jj, k], axis=1))
            grains.append(g)
            powers.append((z - cz[col]) ** 2 + rho2[col] - radii[g] ** 2)
    if not keys:
        return np.zeros((0, 3), dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0)
    return np.concatenate(keys), np.concatenate(grains), np.concatenate(powers)


def _site_positions(lattice: Lattice, keys) -> np.ndarray:
    """Positions (T, 3) [m] of sites (i, j, k) (T, 3)."""
    out = np.empty((len(keys), 3))
    families = lattice.sublattices()
    for step, k_off, row_shift, x_shift, y_shift in families:
        sel = np.mod(keys[:, 2], step) == k_off if step > 1 else np.ones(len(keys), dtype=bool)
        x, y = lattice.column_xy(keys[sel, 0], keys[sel, 1], row_shift, x_shift, y_shift)
        out[sel, 0], out[sel, 1] = x, y
    out[:, 2] = (keys[:, 2] + 0.5) * lattice.az
    if lattice.nx:  # periodic: the hcp row and layer shifts may push x or y past the box
        out[:, 0] = np.mod(out[:, 0], lattice.nx * lattice.ax)
        out[:, 1] = np.mod(out[:, 1], lattice.ny * lattice.ay)
    return out


def _block_sites(lattice: Lattice, box, layers: int, periodic: bool):
    """Site keys (T, 3) of the substrate block: every site of layers k = -layers..-1 inside the box."""
    if layers <= 0:
        return np.zeros((0, 3), dtype=np.int64)
    lx, ly = box
    keys = []
    for step, k_off, row_shift, x_shift, y_shift in lattice.sublattices():
        ks = np.array([k for k in range(-layers, 0) if (k - k_off) % step == 0], dtype=np.int64)
        if periodic:
            i = np.arange(lattice.nx)
            j = np.arange(lattice.ny)
        else:
            i = np.arange(-1, math.ceil(lx / lattice.ax) + 1)
            j = np.arange(-1, math.ceil(ly / lattice.ay) + 1)
        jj, ii = np.meshgrid(j, i, indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        if not periodic:
            x, y = lattice.column_xy(ii, jj, row_shift, x_shift, y_shift)
            inside = (x > 0.0) & (x < lx) & (y > 0.0) & (y < ly)
            ii, jj = ii[inside], jj[inside]
        kk = np.repeat(ks, len(ii))
        keys.append(np.stack([np.tile(ii, len(ks)), np.tile(jj, len(ks)), kk], axis=1))
    return np.concatenate(keys)


def _check_density(density) -> float:
    try:
        density = float(density)
    except (TypeError, ValueError):
        raise ValueError(f"density = {density!r} must be a number in kg/m^3") from None
    if not (math.isfinite(density) and density > 0.0):
        raise ValueError(f"density = {density!r} must be a positive density in kg/m^3")
    return density


def sample_bed(bed, dx: float, substrate_thickness: float, density: float, lattice: str = "sc",
               substrate_mesh=None) -> ParticleSet:
    """Particles of a bed (:class:`powder.Bed`) and its substrate on a lattice of spacing dx [m].

    substrate_thickness: Lz [m] of the block under z = 0 (rounded to whole layers; 0 for none);
    density: [kg/m^3] of grains and substrate; lattice: 'sc' or 'hcp'; substrate_mesh: a watertight
    trimesh.Trimesh [m] (top at z = 0) whose sites below z = 0 replace the block (clipped to the box
    of a periodic bed).
    """
    density = _check_density(density)
    try:
        substrate_thickness = float(substrate_thickness)
    except (TypeError, ValueError):
        raise ValueError(f"substrate_thickness = {substrate_thickness!r} must be a length in metres") from None
    if not (math.isfinite(substrate_thickness) and substrate_thickness >= 0.0):
        raise ValueError(f"substrate_thickness = {substrate_thickness!r} must be >= 0 m")
    dx = make_lattice(lattice, dx).dx  # checks lattice and dx
    if len(bed.radii) and dx > 2.0 * float(bed.radii.max()):
        raise ValueError(f"dx = {dx!r} m is larger than the largest sphere ({2.0 * float(bed.radii.max())!r} m)")
    lat = make_lattice(lattice, dx, bed.box, bed.periodic)
    centers = np.asarray(bed.centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(bed.radii, dtype=np.float64)
    keys, grains, powers = _sites_in_spheres(lat, centers, radii, bed.periodic, bed.box)
    if len(keys):
        # A site claimed by two (slightly overlapping) spheres goes to the one of least power distance.
        order = np.lexsort((powers, keys[:, 2], keys[:, 1], keys[:, 0]))
        keys, grains = keys[order], grains[order]
        first = np.ones(len(keys), dtype=bool)
        first[1:] = np.any(keys[1:] != keys[:-1], axis=1)
        keys, grains = keys[first], grains[first]
    layers = round(substrate_thickness / lat.az)
    if substrate_mesh is not None:
        sub_keys = _mesh_sites(substrate_mesh, lat)
        keep = sub_keys[:, 2] < 0
        if bed.periodic:  # the part is clipped to the periodic box
            keep &= (sub_keys[:, 0] >= 0) & (sub_keys[:, 0] < lat.nx) & (sub_keys[:, 1] >= 0) & (sub_keys[:, 1] < lat.ny)
        sub_pos = _site_positions(lat, sub_keys[keep])
        thickness = float(-sub_pos[:, 2].min() + 0.5 * lat.az) if len(sub_pos) else 0.0
    else:
        sub_pos = _site_positions(lat, _block_sites(lat, bed.box, layers, bed.periodic))
        thickness = layers * lat.az
    position = np.concatenate([sub_pos, _site_positions(lat, keys)])
    grain = np.concatenate([np.full(len(sub_pos), -1, dtype=np.int64), grains.astype(np.int64)])
    volume = np.full(len(grain), lat.cell_volume)
    exact = float(np.sum(4.0 / 3.0 * math.pi * radii**3))
    error = len(grains) * lat.cell_volume / exact - 1.0 if exact > 0.0 else float("nan")
    return ParticleSet(position=position, volume=volume, mass=density * volume, grain=grain, dx=float(dx),
                       volume_error=float(error), density=density, lattice=lattice,
                       substrate_thickness=thickness)


def grain_volume_errors(particles: ParticleSet, bed) -> np.ndarray:
    """Relative volume error of each sphere's sampled volume, (M,): N_i V_cell / (4/3 pi r_i^3) - 1."""
    grain = particles.grain[particles.grain >= 0]
    vol = np.bincount(grain, weights=particles.volume[particles.grain >= 0], minlength=len(bed.radii))
    return vol / (4.0 / 3.0 * math.pi * bed.radii**3) - 1.0


def _mesh_crossings(triangles, lattice: Lattice, family, i0: int, ni: int, j0: int, nj: int):
    """Heights where the vertical lines of one sublattice's columns (i0..i0+ni-1, j0..j0+nj-1) cross
    the triangles (F, 3, 3) [m].

    Returns (column (X,) = (j - j0) ni + (i - i0), z (X,) [m]). Shared edges and vertices count once: a
    point on an edge belongs to the triangle for which that edge points into a fixed half-open half-plane
    of directions (a rasteriser's fill rule, triangles turned counter-clockwise in the xy plane);
    vertical triangles are skipped.
    """
    _, _, row_shift, x_shift, y_shift = family
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    keep = area != 0.0
    a, b, c, area = a[keep], b[keep], c[keep], area[keep]
    flip = area < 0.0
    b, c = np.where(flip[:, None], c, b), np.where(flip[:, None], b, c)
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    i_lo = np.clip(np.floor(lo[:, 0] / lattice.ax - x_shift - row_shift).astype(np.int64), i0, i0 + ni - 1)
    i_hi = np.clip(np.ceil(hi[:, 0] / lattice.ax - x_shift).astype(np.int64), i0, i0 + ni - 1)
    j_lo = np.clip(np.floor(lo[:, 1] / lattice.ay - y_shift).astype(np.int64), j0, j0 + nj - 1)
    j_hi = np.clip(np.ceil(hi[:, 1] / lattice.ay - y_shift).astype(np.int64), j0, j0 + nj - 1)
    cols, zs = [], []
    for start in range(0, len(a), 20000):
        sl = slice(start, start + 20000)
        tri, i, j = _boxes(i_lo[sl], i_hi[sl], j_lo[sl], j_hi[sl])
        tri += start
        px, py = lattice.column_xy(i, j, row_shift, x_shift, y_shift)
        inside = np.ones(len(tri), dtype=bool)
        weights = []
        for p, q in ((a, b), (b, c), (c, a)):
            p, q = p[tri], q[tri]
            # Evaluate from the lexicographically smaller end, so that the two triangles sharing an
            # edge get the same number with opposite signs (no point is lost or counted twice).
            swap = (p[:, 0] > q[:, 0]) | ((p[:, 0] == q[:, 0]) & (p[:, 1] > q[:, 1]))
            s0, s1 = np.where(swap[:, None], q, p), np.where(swap[:, None], p, q)
            ex, ey = s1[:, 0] - s0[:, 0], s1[:, 1] - s0[:, 1]
            e = np.where(swap, -1.0, 1.0) * (ex * (py - s0[:, 1]) - ey * (px - s0[:, 0]))
            ex, ey = q[:, 0] - p[:, 0], q[:, 1] - p[:, 1]
            owns_edge = (ey < 0.0) | ((ey == 0.0) & (ex > 0.0))
            inside &= (e > 0.0) | ((e == 0.0) & owns_edge)
            weights.append(e)
        tri, i, j = tri[inside], i[inside], j[inside]
        # barycentric weight of a vertex: edge function of the opposite edge over twice the area
        w_c, w_a, w_b = (w[inside] for w in weights)
        z = (w_a * a[tri, 2] + w_b * b[tri, 2] + w_c * c[tri, 2]) / (w_a + w_b + w_c)
        cols.append((j - j0) * ni + (i - i0))
        zs.append(z)
    if not cols:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    return np.concatenate(cols), np.concatenate(zs)


def sample_mesh(mesh, dx: float, density: float, lattice: str = "sc", grain: int = -1) -> ParticleSet:
    """Particles on the lattice sites inside a watertight trimesh.Trimesh [m] (sites as in the bed's
    lattice, anchored at the origin). Every particle gets the given grain id; volume_error compares
    the sampled volume with the mesh's volume."""
    density = _check_density(density)
    lat = make_lattice(lattice, dx)
    keys = _mesh_sites(mesh, lat)
    position = _site_positions(lat, keys)
    volume = np.full(len(keys), lat.cell_volume)
    error = len(keys) * lat.cell_volume / float(mesh.volume) - 1.0
    return ParticleSet(position=position, volume=volume, mass=density * volume,
                       grain=np.full(len(keys), int(grain), dtype=np.int64), dx=float(dx),
                       volume_error=float(error), density=density, lattice=lattice)


def _mesh_sites(mesh, lat: Lattice) -> np.ndarray:
    """Keys (T, 3) of the lattice sites inside a watertight mesh: vertical rays through the columns,
    crossings paired in height order."""
    if not getattr(mesh, "is_watertight", False):
        raise ValueError("substrate mesh is not watertight (inside is undefined)")
    triangles = np.asarray(mesh.triangles, dtype=np.float64)
    lo, hi = np.asarray(mesh.bounds[0]), np.asarray(mesh.bounds[1])
    keys = []
    for family in lat.sublattices():
        step, k_off = family[0], family[1]
        i0 = math.floor(lo[0] / lat.ax) - 2
        j0 = math.floor(lo[1] / lat.ay) - 2
        ni = math.ceil(hi[0] / lat.ax) + 2 - i0
        nj = math.ceil(hi[1] / lat.ay) + 2 - j0
        col, z = _mesh_crossings(triangles, lat, family, i0, ni, j0, nj)
        order = np.lexsort((z, col))
        col, z = col[order], z[order]
        starts = np.searchsorted(col, np.arange(ni * nj + 1))
        counts = np.diff(starts)
        # pair the crossings (entry, exit) of each column; an odd last crossing is dropped
        rank = np.arange(len(col)) - starts[col]
        usable = rank < (counts[col] // 2) * 2
        col, z, rank = col[usable], z[usable], rank[usable]
        enter, leave = z[rank % 2 == 0], z[rank % 2 == 1]
        col = col[rank % 2 == 0]
        q_lo = np.floor((enter / lat.az - 0.5 - k_off) / step).astype(np.int64) + 1
        q_hi = np.ceil((leave / lat.az - 0.5 - k_off) / step).astype(np.int64) - 1
        seg, q = _ranges(q_lo, q_hi)
        c = col[seg]
        keys.append(np.stack([c % ni + i0, c // ni + j0, step * q + k_off], axis=1))
    return np.concatenate(keys) if keys else np.zeros((0, 3), dtype=np.int64)
