"""Measurements on snapshots (host arrays of ``warp_sph.io.snapshot_arrays``): melt pools and tracks.

Every extent is measured to particle centres and widened by half a spacing on each side, the
midpoint between the last melted particle and the first unmelted one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["melt_pool", "melted"]


def melted(snapshot: dict, threshold: float) -> np.ndarray:
    """Particles whose peak temperature reached ``threshold`` [K], boolean shape [N]."""
    return np.asarray(snapshot["peak_temperature"]) >= threshold


def melt_pool(snapshot: dict, axis_xy, surface_z: float, threshold: float, dx: float) -> dict:
    """Radius at the surface and depth of a spot's melt pool [m].

    Args:
        snapshot: particle arrays (``position`` (N,3) [m], ``peak_temperature`` (N) [K]).
        axis_xy: the beam axis (x, y) [m].
        surface_z: height of the original surface [m] (top of the top particle layer).
        threshold: melting threshold on the peak temperature [K] (T_L, or T_S for the mushy zone).
        dx: particle spacing [m].

    Radius: the largest horizontal distance from the axis of a melted particle of the top layer
    (centre within one spacing of the surface) plus dx/2; depth: surface_z minus the lowest melted
    centre plus dx/2. Both 0 when nothing melted.
    """
    x = np.asarray(snapshot["position"], dtype=np.float64)
    hot = melted(snapshot, threshold)
    if not hot.any():
        return {"radius_m": 0.0, "depth_m": 0.0, "melted_particles": 0}
    top = hot & (x[:, 2] > surface_z - 1.5 * dx)
    radial = np.hypot(x[:, 0] - axis_xy[0], x[:, 1] - axis_xy[1])
    radius = float(radial[top].max() + 0.5 * dx) if top.any() else 0.0
    depth = float(surface_z - x[hot, 2].min() + 0.5 * dx)
    return {"radius_m": radius, "depth_m": max(depth, 0.0), "melted_particles": int(hot.sum())}
