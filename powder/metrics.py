"""Measures of a sphere packing on the substrate z = 0.

The one packing fraction of a powder layer used everywhere in this project (``phi_layer``):

    phi_layer = sum_i V_i(0 <= z <= H) / (Lx * Ly * H)

where V_i(0 <= z <= H) is the exact volume of sphere i inside the slab between the substrate and the
layer height H (difference of two spherical caps, V_cap(h) = pi h^2 (3 r - h) / 3), Lx * Ly the bed's
area [m^2]. Spheres cut by the periodic sides count once, whole, since the box is periodic in x and y.
After the recoater cut no sphere reaches above H, so phi_layer is then the spheres' volume over Lx Ly H.

Positions are (M, 3) arrays [m], radii (M,) [m], the box (Lx, Ly) [m]; the bed lies above z = 0.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import nnls
from scipy.spatial import cKDTree
from scipy.stats import ks_2samp

__all__ = [
    "contact_pairs",
    "coordination_numbers",
    "max_overlap",
    "packing_fraction",
    "packing_profile",
    "psd_report",
    "slab_volume",
    "support_check",
    "volume_quantile",
]


def _cap_below(h, r):
    """Volume [m^3] of the part of a sphere of radius r below a height h above its bottom point."""
    h = np.clip(h, 0.0, 2.0 * r)
    return math.pi * h * h * (3.0 * r - h) / 3.0


def slab_volume(z, radii, z0: float, z1: float) -> np.ndarray:
    """Volume [m^3] of each sphere (centre height z (M,) [m], radius (M,) [m]) inside z0 <= z <= z1, (M,)."""
    z = np.asarray(z, dtype=np.float64)
    radii = np.asarray(radii, dtype=np.float64)
    bottom = z - radii
    return _cap_below(z1 - bottom, radii) - _cap_below(z0 - bottom, radii)


def packing_fraction(centers, radii, box, layer_height: float) -> float:
    """phi_layer (module docstring): sphere volume in 0 <= z <= H over Lx Ly H, dimensionless."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    lx, ly = box
    if layer_height <= 0.0:
        raise ValueError(f"layer_height = {layer_height!r} must be positive")
    return float(np.sum(slab_volume(centers[:, 2], radii, 0.0, layer_height)) / (lx * ly * layer_height))


def packing_profile(centers, radii, box, z_edges) -> np.ndarray:
    """Packing fraction phi(z) in each slab between consecutive z_edges (K+1,) [m]; returns (K,)."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    z_edges = np.asarray(z_edges, dtype=np.float64)
    lx, ly = box
    vols = np.array([np.sum(slab_volume(centers[:, 2], radii, a, b)) for a, b in itertools.pairwise(z_edges)])
    return vols / (lx * ly * np.diff(z_edges))


def _min_image(delta, box, periodic: bool):
    if periodic:
        size = np.array([box[0], box[1]])
        delta[:, :2] -= size * np.round(delta[:, :2] / size)
    return delta


def contact_pairs(centers, radii, box, periodic: bool = True, tolerance: float = 1e-6):
    """Pairs of spheres closer than (r_i + r_j)(1 + tolerance).

    Returns (i, j, gap): index arrays (P,) with i < j and the surface gap |c_i - c_j| - r_i - r_j (P,) [m]
    (negative for an overlap), distances taken to the nearest periodic image in x and y.
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64)
    if len(radii) < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    cutoff = 2.0 * float(radii.max()) * (1.0 + tolerance)
    if periodic:
        lx, ly = box
        pts = centers.copy()
        for axis, size in ((0, lx), (1, ly)):
            pts[:, axis] = np.mod(pts[:, axis], size)
            pts[pts[:, axis] >= size, axis] = 0.0
        zspan = float(pts[:, 2].max() - min(pts[:, 2].min(), 0.0)) + 4.0 * cutoff
        pts[:, 2] -= min(pts[:, 2].min(), 0.0)
        tree = cKDTree(pts, boxsize=[lx, ly, zspan])
    else:
        tree = cKDTree(centers)
    pairs = tree.query_pairs(cutoff, output_type="ndarray")
    if len(pairs) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    i, j = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    delta = _min_image(centers[i] - centers[j], box, periodic)
    gap = np.linalg.norm(delta, axis=1) - radii[i] - radii[j]
    keep = gap <= (radii[i] + radii[j]) * tolerance
    return i[keep], j[keep], gap[keep]


def coordination_numbers(centers, radii, box, periodic: bool = True, tolerance: float = 1e-6) -> np.ndarray:
    """Number of sphere-sphere contacts of each sphere (M,) (gap <= tolerance * (r_i + r_j); the
    substrate and walls not counted)."""
    i, j, _ = contact_pairs(centers, radii, box, periodic, tolerance)
    return np.bincount(i, minlength=len(radii)) + np.bincount(j, minlength=len(radii))


def max_overlap(centers, radii, box, periodic: bool = True) -> float:
    """Largest overlap as a fraction of a diameter: max over sphere pairs of (r_i + r_j - distance) /
    min(d_i, d_j), and over the substrate (and walls) of (r - distance) / d; 0 when nothing overlaps."""
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64)
    worst = 0.0
    i, j, gap = contact_pairs(centers, radii, box, periodic, tolerance=1e-3)
    if len(gap):
        worst = max(worst, float(np.max(-gap / (2.0 * np.minimum(radii[i], radii[j])))))
    walls = [radii - centers[:, 2]]
    if not periodic:
        lx, ly = box
        walls += [radii - centers[:, 0], centers[:, 0] + radii - lx, radii - centers[:, 1], centers[:, 1] + radii - ly]
    for excess in walls:
        if len(excess):
            worst = max(worst, float(np.max(excess / (2.0 * radii))))
    return worst


def support_check(centers, radii, box, periodic: bool = True, tolerance: float = 1e-9) -> np.ndarray:
    """Whether each sphere (M,) is held against gravity (-z) by its contacts.

    A contact is a sphere, the substrate or a wall within tolerance * diameter. Sphere i is supported when
    it touches the substrate, or when e_z is a non-negative combination of the unit contact normals
    (pointing from the contact to the centre of i): frictionless force balance, solved by NNLS with a
    residual below 1e-6.
    """
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
    radii = np.asarray(radii, dtype=np.float64)
    m = len(radii)
    supported = centers[:, 2] - radii <= tolerance * 2.0 * radii
    i, j, gap = contact_pairs(centers, radii, box, periodic, tolerance=1e-6)
    close = gap <= tolerance * 2.0 * np.minimum(radii[i], radii[j])
    i, j = i[close], j[close]
    delta = _min_image(centers[i] - centers[j], box, periodic)
    normals = delta / np.linalg.norm(delta, axis=1)[:, None]
    owner = np.concatenate([i, j])
    normal = np.concatenate([normals, -normals])
    if not periodic:
        lx, ly = box
        for gap_w, n in ((centers[:, 0] - radii, (1, 0, 0)), (lx - centers[:, 0] - radii, (-1, 0, 0)),
                         (centers[:, 1] - radii, (0, 1, 0)), (ly - centers[:, 1] - radii, (0, -1, 0))):
            hit = np.nonzero(gap_w <= tolerance * 2.0 * radii)[0]
            owner = np.concatenate([owner, hit])
            normal = np.concatenate([normal, np.tile(np.array(n, dtype=np.float64), (len(hit), 1))])
    order = np.argsort(owner, kind="stable")
    owner, normal = owner[order], normal[order]
    starts = np.searchsorted(owner, np.arange(m + 1))
    e_z = np.array([0.0, 0.0, 1.0])
    for k in np.nonzero(~supported)[0]:
        rows = normal[starts[k]:starts[k + 1]]
        if len(rows) == 0 or rows[:, 2].max() <= 0.0:
            continue
        _, residual = nnls(rows.T, e_z)
        supported[k] = residual < 1e-6
    return supported


def volume_quantile(diameters, q) -> np.ndarray:
    """Diameter [m] below which a fraction q of the volume of a sample of diameters (K,) [m] lies."""
    d = np.sort(np.asarray(diameters, dtype=np.float64))
    cum = np.cumsum(d**3)
    cum /= cum[-1]
    return np.interp(q, cum, d)


def psd_report(distribution, rained, kept, seed: int = 2024) -> dict:
    """Realised size distribution against the requested one, before and after the recoater cut.

    ``rained`` (K,) are the diameters [m] of every sphere dropped, ``kept`` (M,) of those the cut left.
    Each is compared by a two-sample Kolmogorov-Smirnov test with an independent sample of
    max(K, 2000) diameters drawn from ``distribution`` (rng seeded by ``seed``). The cut's bias is the
    relative change of the number-mean and of the volume-median (D50 by volume) diameter.
    """
    rained = np.asarray(rained, dtype=np.float64)
    kept = np.asarray(kept, dtype=np.float64)
    reference = distribution.sample(max(len(rained), 2000), np.random.default_rng(seed))
    before = ks_2samp(rained, reference)
    report = {
        "requested_mean_m": float(distribution.mean),
        "rained_count": len(rained),
        "kept_count": len(kept),
        "rained_mean_m": float(rained.mean()) if len(rained) else float("nan"),
        "kept_mean_m": float(kept.mean()) if len(kept) else float("nan"),
        "ks_before_statistic": float(before.statistic),
        "ks_before_pvalue": float(before.pvalue),
    }
    if len(kept):
        after = ks_2samp(kept, reference)
        report["ks_after_statistic"] = float(after.statistic)
        report["ks_after_pvalue"] = float(after.pvalue)
        report["cut_bias_mean"] = report["kept_mean_m"] / report["rained_mean_m"] - 1.0
        report["rained_d50_volume_m"] = float(volume_quantile(rained, 0.5))
        report["kept_d50_volume_m"] = float(volume_quantile(kept, 0.5))
        report["cut_bias_d50_volume"] = report["kept_d50_volume_m"] / report["rained_d50_volume_m"] - 1.0
    return report
