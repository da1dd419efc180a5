"""Atomic file replacement: write a temporary file beside the target, fsync, rename.

A reader (or a crash) sees either the old complete file or the new complete file, never a part.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path

__all__ = ["atomic_path", "write_text_atomic"]


@contextlib.contextmanager
def atomic_path(target: str | Path, copy_existing: bool = False):
    """Yield a temporary path to write; on success it replaces ``target`` atomically.

    With ``copy_existing`` the temporary file starts as a copy of ``target`` (to append to it).
    On an exception the temporary file is removed and ``target`` is untouched.
    """
    target = Path(target)
    tmp = target.with_name(f".{target.name}.tmp{os.getpid()}")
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
