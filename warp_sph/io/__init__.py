"""Output: HDF5 snapshots with an XDMF index, restart checkpoints, all written atomically."""

from .atomic import atomic_path, write_text_atomic
from .checkpoint import read_checkpoint, write_checkpoint
from .snapshots import SNAPSHOT_FIELDS, append_snapshot, read_snapshots, snapshot_arrays
from .xdmf import write_xdmf

__all__ = [
    "SNAPSHOT_FIELDS",
    "append_snapshot",
    "atomic_path",
    "read_checkpoint",
    "read_snapshots",
    "snapshot_arrays",
    "write_checkpoint",
    "write_text_atomic",
    "write_xdmf",
]
