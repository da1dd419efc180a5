"""Simple particle lattices for the scenarios' shapes."""

from __future__ import annotations

import numpy as np

__all__ = ["lattice"]


def lattice(dim: int, counts, dx: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Cell-centred positions (N, 3) [m] of a simple lattice with ``counts`` cells per axis."""
    axes = [origin[k] + (np.arange(counts[k]) + 0.5) * dx if k < dim else np.zeros(1) for k in range(3)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)
