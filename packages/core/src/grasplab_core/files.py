"""Atomic file writes: the one temp-then-rename helper of every package.

A file is written to a temporary sibling (same folder, so the rename is atomic on one file
system: ``.tmp-<pid>-<random>-<name>``) and renamed over the target only once it is complete; a
reader sees the old file or the new one, never a part, and a killed writer leaves no partial
target (its temporary file is removed on any error). Stores (folders) have their own writer
(:class:`grasplab_core.store.StoreWriter`).
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit it replaces ``path``, else it is removed.

    For writers that take a path (``fig.savefig(tmp)``, ``mesh.export(tmp)``, ``h5py.File(tmp, "w")``).
    The temporary name keeps ``path``'s suffix, so writers that pick a format by suffix still do.
    """
    path = Path(path)
    tmp = path.with_name(f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}-{path.name}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (flushed to disk before the rename); returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))
