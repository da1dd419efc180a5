"""Measurements on snapshots (host arrays of ``warp_sph.io.snapshot_arrays``): melt pools and tracks.

Every extent is measured to particle centres and widened by half a spacing on each side, the
midpoint between the last melted particle and the first unmelted one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["melt_pool", "melted", "statistics", "track_profile"]


def melted(snapshot: dict, threshold: float) -> np.ndarray:
    """Particles whose peak temperature reached ``threshold`` [K] and that are still in the domain
    (not ``removed`` by the outflow), boolean shape [N]."""
    hot = np.asarray(snapshot["peak_temperature"]) >= threshold
    if "removed" in snapshot:
        hot &= np.asarray(snapshot["removed"]) == 0
    return hot


def melt_pool(snapshot: dict, axis_xy, surface_z: float, threshold: float, dx: float, reference=None) -> dict:
    """Radius at the surface and depth of a spot's melt pool [m].

    Args:
        snapshot: particle arrays (``position`` (N,3) [m], ``peak_temperature`` (N) [K]).
        axis_xy: the beam axis (x, y) [m].
        surface_z: height of the original surface [m] (top of the top particle layer).
        threshold: melting threshold on the peak temperature [K] (T_L, or T_S for the mushy zone).
        dx: particle spacing [m].
        reference: where each particle is measured, (N,3) [m] in the snapshot's order; None: its
            position. Given the particles' initial positions, the pool is the fusion zone, the
            material that melted, wherever the flow took it: the boundary a section of the weld
            shows (solid particles do not move, so its edge is where it was).

    Radius: the largest horizontal distance from the axis of a melted particle in the top layer
    (centre within one spacing below the surface) plus dx/2, in the plane of the original surface.
    Melt above that plane (a rim, melt the flow carried onto the cold surface, spatter that landed
    there) is not part of it: a particle resting on the lattice sits about 0.2 dx above the plane.
    Depth: surface_z minus the lowest melted centre plus dx/2. Both 0 when nothing melted.
    """
    x = np.asarray(snapshot["position"] if reference is None else reference, dtype=np.float64)
    hot = melted(snapshot, threshold)
    if not hot.any():
        return {"radius_m": 0.0, "depth_m": 0.0, "melted_particles": 0}
    top = hot & (x[:, 2] > surface_z - 1.5 * dx) & (x[:, 2] <= surface_z)
    radial = np.hypot(x[:, 0] - axis_xy[0], x[:, 1] - axis_xy[1])
    radius = float(radial[top].max() + 0.5 * dx) if top.any() else 0.0
    depth = float(surface_z - x[hot, 2].min() + 0.5 * dx)
    return {"radius_m": radius, "depth_m": max(depth, 0.0), "melted_particles": int(hot.sum())}


def track_profile(snapshot: dict, threshold: float, dx: float, x_range, y_range=None) -> dict[str, np.ndarray]:
    """Width and depth of a melt track in sections normal to x (the scan direction).

    Sections are ``dx`` wide and cover ``x_range`` [m]. In each, the width is the widest y extent of
    the melted particles plus dx [m] (0 where none melted), and the depth the distance from the
    substrate top z = 0 down to the lowest melted particle plus dx/2 [m] (0 if none melted below 0).
    Given ``y_range`` [m] (the bed's footprint), melted particles outside it (spatter thrown off the
    bed) are not part of the track. Returns arrays ``x`` (section centres), ``width`` and ``depth``,
    shape [sections].
    """
    x = np.asarray(snapshot["position"], dtype=np.float64)
    hot = melted(snapshot, threshold)
    if y_range is not None:
        hot &= (x[:, 1] >= y_range[0]) & (x[:, 1] <= y_range[1])
    edges = np.arange(x_range[0], x_range[1] + 0.5 * dx, dx)
    centres = 0.5 * (edges[1:] + edges[:-1])
    width = np.zeros(len(centres))
    depth = np.zeros(len(centres))
    section = np.searchsorted(edges, x[:, 0], side="right") - 1
    keep = hot & (section >= 0) & (section < len(centres))
    for k in np.unique(section[keep]):
        sel = keep & (section == k)
        y, z = x[sel, 1], x[sel, 2]
        width[k] = y.max() - y.min() + dx
        depth[k] = max(0.0, -z.min() + 0.5 * dx) if z.min() < 0.0 else 0.0
    return {"x": centres, "width": width, "depth": depth}


def statistics(values: np.ndarray) -> dict[str, float]:
    """mean, std, min and max of a profile (zeros for an empty one)."""
    values = np.asarray(values, dtype=np.float64)
    if values.size == 0:
        return {"mean": 0.0, "std": 0.0, "min": 0.0, "max": 0.0}
    return {"mean": float(values.mean()), "std": float(values.std()), "min": float(values.min()),
            "max": float(values.max())}
