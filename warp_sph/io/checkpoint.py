"""Restart files: every state field, the clock and the run's own bookkeeping, in one HDF5 file."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from ..state import FIELDS, State
from .atomic import atomic_path

__all__ = ["write_checkpoint", "read_checkpoint"]


def write_checkpoint(path: str | Path, state: State, extra: dict) -> None:
    """Save ``state`` exactly (bit for bit) and ``extra`` (JSON-serialisable run data), atomically."""
    host = state.to_numpy()
    with atomic_path(path) as tmp:
        with h5py.File(tmp, "w") as f:
            for name in FIELDS:
                f.create_dataset(f"state/{name}", data=host[name])
            for name in ("time", "dt", "step"):
                f.attrs[name] = host[name]
            f.attrs["extra"] = json.dumps(extra)


def read_checkpoint(path: str | Path, device: str) -> tuple[State, dict]:
    """The state and the extra data of a checkpoint; raises ``ValueError`` naming a broken file."""
    try:
        with h5py.File(path, "r") as f:
            fields = {name: f[f"state/{name}"][()] for name in FIELDS}
            clock = {name: f.attrs[name] for name in ("time", "dt", "step")}
            extra = json.loads(f.attrs["extra"])
    except (OSError, KeyError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable checkpoint ({e})") from None
    state = State.from_numpy(device, **fields, **{k: np.asarray(v).item() for k, v in clock.items()})
    return state, extra
