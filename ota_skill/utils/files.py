"""Atomic file writes: every file the suite writes goes through a temp file beside it.

The temp file (``.<name>.<random>.tmp`` in the target's folder) is written, fsynced and
renamed over the target with ``os.replace``; on any error it is removed and the old file is
left as it was. A reader never sees half a file, and a killed writer leaves at most a hidden
temp file, which :func:`remove_stale_temps` clears.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import BinaryIO


def _temp_prefix(path: Path) -> str:
    """Name prefix of `path`'s temp files (hidden, in the same folder)."""
    return f".{path.name}."


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temp path to write to (by any library); on exit it replaces `path` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=_temp_prefix(path), suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    dir_fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)


def atomic_write(path: str | Path, write: Callable[[BinaryIO], None]) -> None:
    """Write `path` by calling write(binary file) on its temp file, then replace atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` atomically."""
    atomic_write(path, lambda f: f.write(text.encode()))


def remove_stale_temps(path: str | Path) -> None:
    """Remove temp files a killed writer of `path` left behind (call while holding its lock)."""
    path = Path(path)
    for stale in path.parent.glob(_temp_prefix(path) + "*.tmp"):
        stale.unlink(missing_ok=True)
