"""Atomic file replacement: write a temporary file beside the target, fsync, rename.

A reader (or a crash) sees either the old complete file or the new complete file, never a part.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

__all__ = ["TEMPORARY_MARK", "atomic_path", "remove_stale_temporaries", "write_text_atomic"]

#: what a temporary file's name holds between the target's name and the writer's process id
TEMPORARY_MARK = ".tmp"


@contextlib.contextmanager
def atomic_path(target: str | Path, copy_existing: bool = False):
    """Yield a temporary path to write; on success it replaces ``target`` atomically.

    With ``copy_existing`` the temporary file starts as a copy of ``target`` (to append to it).
    On an exception the temporary file is removed and ``target`` is untouched.
    """
    target = Path(target)
    tmp = target.with_name(f".{target.name}{TEMPORARY_MARK}{os.getpid()}")
    try:
        if copy_existing and target.exists():
            shutil.copyfile(target, tmp)
        yield tmp
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, target)
        dir_fd = os.open(target.parent, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(target: str | Path, text: str) -> None:
    with atomic_path(target) as tmp:
        Path(tmp).write_text(text)


def remove_stale_temporaries(folder: str | Path, names) -> list[Path]:
    """Remove the temporary files that a killed writer left for the targets ``names`` in ``folder``
    (``.NAME.tmpPID``); returns the paths removed."""
    folder = Path(folder)
    removed = []
    for name in names:
        for path in folder.glob(f".{name}{TEMPORARY_MARK}*"):
            if path.is_file() and path.name[len(name) + 1 + len(TEMPORARY_MARK):].isdigit():
                path.unlink()
                removed.append(path)
    return removed
