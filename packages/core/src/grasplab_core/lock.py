"""One writer per output: a lock file next to it, holding the owner's PID, host and command.

``<out>.lock`` is held with ``flock`` for as long as the writer runs, so the kernel releases it
when the owner dies however it dies (SIGKILL included): a lock left on disk by a dead process is
*stale* and the next writer takes it over. A second live writer is refused at once, with the
owner named, before it does any work. Locks are re-entrant within a process (a command holds its
output's lock and the store writer it uses takes it again); worker processes that fill a store
their parent holds do not lock.

Example:
    >>> with output_lock("data/col-views.zarr"):       # doctest: +SKIP
    ...     render(...)
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from grasplab_core.errors import StoreError

LOCK_SUFFIX = ".lock"
_HELD: dict[str, list[Any]] = {}  # resolved lock path -> [fd, count] of the locks this process holds


def lock_path(out: str | Path) -> Path:
    """The lock file of an output path: a sibling ``<name>.lock``."""
    p = Path(out)
    return p.with_name(p.name + LOCK_SUFFIX)


def _owner(path: Path) -> dict[str, Any]:
    try:
        d = json.loads(path.read_text() or "{}")
        return d if isinstance(d, dict) else {}
    except (OSError, ValueError):
        return {}


def _describe(o: dict[str, Any]) -> str:
    if not o:
        return "another process"
    since = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(o.get("since", 0)))
    return f"pid {o.get('pid')} on {o.get('host')} since {since} (`{o.get('command', '?')}`)"


def acquire(out: str | Path) -> Path:
    """Take the lock of ``out`` (re-entrant in this process); returns the lock file.

    Raises:
        StoreError: another live process holds it (named), or the folder cannot be written.
    """
    path = lock_path(out)
    key = str(path.resolve())
    if key in _HELD:
        _HELD[key][1] += 1
        return path
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise StoreError(f"cannot write {out}: {e.strerror or e}; choose a writable output path") from None
    for _ in range(10):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as e:
            raise StoreError(f"cannot write {out}: cannot create {path} ({e.strerror or e}); choose a writable "
                             "output path") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise StoreError(f"{out} is being written by {_describe(_owner(path))}; wait for it to finish or stop "
                             f"it (one writer per output; the lock is {path})") from None
        try:  # the file we locked may have been removed by its previous owner meanwhile: lock the current one
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if not same:
            os.close(fd)
            continue
        stale = _owner(path)
        info = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.time(),
                "command": " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])[:300]}
        if stale and stale.get("pid") != os.getpid():
            info["took_over_from"] = stale
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(info).encode())
        os.fsync(fd)
        _HELD[key] = [fd, 1]
        return path
    raise StoreError(f"{out}: could not take the lock {path} (it keeps being replaced); retry")


def release(out: str | Path) -> None:
    """Release one hold of the lock of ``out``; the last one removes the lock file."""
    path = lock_path(out)
    key = str(path.resolve())
    held = _HELD.get(key)
    if held is None:
        return
    held[1] -= 1
    if held[1] > 0:
        return
    del _HELD[key]
    with contextlib.suppress(FileNotFoundError):
        path.unlink()
    os.close(held[0])


def holds(out: str | Path) -> bool:
    """Whether this process holds the lock of ``out``."""
    return str(lock_path(out).resolve()) in _HELD


@contextlib.contextmanager
def output_lock(out: str | Path) -> Iterator[Path]:
    """``with output_lock(out):`` hold the lock of ``out`` for the block."""
    path = acquire(out)
    try:
        yield path
    finally:
        release(out)
