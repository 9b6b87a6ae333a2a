"""The manifest of a prediction folder, shared by its writers (``models predict``, ``evaluation
oracle``) and its reader (``evaluation ap``).

A prediction folder holds one file per frame (``%06d.npz`` for the views of a store) and, written
last, ``predict.json``: ``{"complete": true, "frames": [...], "views_store": {"path",
"content_digest"}, ...}`` (and the writer's settings). A writer first removes what an earlier run
left (:func:`clear_predictions`), so a folder a failed run left behind is visibly incomplete.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

MANIFEST = "predict.json"


def write_manifest(folder: str | Path, frames: Sequence[str], views_store: str | Path | None = None,
                   views_digest: str | None = None, **extra: Any) -> Path:
    """Write ``predict.json`` (atomically) once every frame's file is written.

    Args:
        folder: the prediction folder.
        frames: the frame keys written (``"000000"``...).
        views_store, views_digest: the views store predicted on and its content digest.
        extra: the writer's settings (model, checkpoint, thresholds...), kept as they are.
    """
    folder = Path(folder)
    body = {**extra, "complete": True, "frames": list(frames)}
    if views_store is not None:
        loc = str(views_store) if "://" in str(views_store) else str(Path(views_store).resolve())
        body["views_store"] = {"path": loc, "content_digest": views_digest}
    from grasplab_core.files import atomic_write_text

    return atomic_write_text(folder / MANIFEST, json.dumps(body, indent=2, default=str))


FRAME_FILE = re.compile(r"^\d{6}\.(npz|npy)$")


def clear_predictions(folder: str | Path) -> None:
    """Remove a previous run's ``predict.json`` and frame files (``%06d.npz`` / ``.npy``) before
    writing: a rerun that fails half-way leaves a folder the evaluation refuses as incomplete, never
    a mix of two runs that looks complete."""
    folder = Path(folder)
    (folder / MANIFEST).unlink(missing_ok=True)
    for p in folder.iterdir() if folder.is_dir() else ():
        if FRAME_FILE.match(p.name):
            p.unlink()
