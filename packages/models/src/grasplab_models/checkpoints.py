"""Checkpoint files shared by every model: atomic save, schema-checked read."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch
from grasplab_core.errors import InputError


def save_checkpoint(obj: dict[str, Any], path: Path) -> None:
    """``torch.save`` under a temporary name, then rename (a checkpoint on disk is always whole)."""
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    torch.save(obj, tmp)
    tmp.replace(path)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The state of a run folder's (or a file's) checkpoint, after checking its schema version."""
    from grasplab_core.version import check_compatible

    p = Path(path)
    p = p / "checkpoint.pt" if p.is_dir() else p
    if not p.exists():
        raise InputError(f"{p}: no checkpoint; train one with `models train --out {p.parent}`")
    state = torch.load(p, weights_only=False)
    check_compatible(str(state.get("schema_version", "0.0")), str(p))
    return state
