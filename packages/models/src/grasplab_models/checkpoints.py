"""Checkpoint files shared by every model: atomic save, a safe and type-checked read.

A checkpoint holds tensors and plain data only: ``model`` (the state dict), ``optimizer``,
``step``, ``config_json`` (the model configuration as JSON text), ``model_type``, ``preset``,
``schema_version`` and ``format``. It is read with ``torch.load(weights_only=True)``, so a file
holding any other Python object (a crafted pickle) is refused before anything in it runs, and its
``model_type`` is checked against what the command needs before the weights are used.
"""

from __future__ import annotations

import json
import pickle
from collections.abc import Collection
from pathlib import Path
from typing import Any

import torch
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path

FORMAT = "grasplab-checkpoint/2"
MODEL_TYPES = {"collision-graspnet": "Collision-GraspNet", "contact-graspnet": "Contact-GraspNet",
               "graspnet": "GraspNet-baseline"}
"""``model_type`` -> the model's name in messages."""
_CACHE: dict[tuple[str, int, int], dict[str, Any]] = {}


def save_checkpoint(obj: dict[str, Any], path: Path) -> None:
    """``torch.save`` under a temporary name, then rename (a checkpoint on disk is always whole).

    ``obj["config"]`` (a dict) is stored as JSON text (``config_json``).
    """
    state = {k: v for k, v in obj.items() if k != "config"}
    if "config" in obj:
        state["config_json"] = json.dumps(obj["config"])
    state["format"] = FORMAT
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def _first_line(e: Exception) -> str:
    return (str(e).strip().splitlines() or ["(no message)"])[0][:100]


def _names(types: Collection[str]) -> str:
    return " or ".join(f"{MODEL_TYPES.get(t, t)}" for t in types)


def _load(p: Path) -> dict[str, Any]:
    try:
        state = torch.load(p, weights_only=True, map_location="cpu")
    except pickle.UnpicklingError:
        raise InputError(f"{p}: refused to load, it holds Python objects other than tensors and plain data (a "
                         "checkpoint of `models train` holds only those, so it was made elsewhere or tampered "
                         "with; nothing in it was run); train a run with `models train --out RUN`") from None
    except Exception as e:  # noqa: BLE001 - empty, truncated or garbled files fail in many ways
        raise InputError(f"{p}: not a readable checkpoint ({type(e).__name__}: {_first_line(e)}); "
                         "it is empty, truncated or not a torch file: train it again with `models train`") from None
    if not isinstance(state, dict) or not isinstance(state.get("model"), dict) or not state["model"] or \
            not all(isinstance(v, torch.Tensor) for v in state["model"].values()):
        raise InputError(f"{p}: not a grasplab checkpoint (no 'model' state dict of tensors); train one with "
                         "`models train --out RUN`")
    cfg = state.get("config_json")
    if isinstance(cfg, str):
        try:
            state["config"] = json.loads(cfg)
        except ValueError:
            raise InputError(f"{p}: its config_json is not valid JSON; the checkpoint is damaged, train it again") \
                from None
    if not isinstance(state.get("config"), dict):
        raise InputError(f"{p}: the checkpoint carries no model configuration; train it again with `models train`")
    mt = state.get("model_type") or _infer_type(state["config"])
    if mt not in MODEL_TYPES:
        raise InputError(f"{p}: unknown model_type {mt!r} (known: {', '.join(MODEL_TYPES)}); not a checkpoint of "
                         "`models train`")
    state["model_type"] = mt
    return state


_SIGNATURE = {"collision-graspnet": "layers", "contact-graspnet": "width_bins", "graspnet": "num_view"}
"""A configuration key only each model's configuration has."""


def _infer_type(config: dict[str, Any]) -> str | None:
    """The model type of a checkpoint written without one (the Collision-GraspNet trainer before
    format 2, hand-made checkpoints), from its configuration's keys."""
    found = [t for t, key in _SIGNATURE.items() if key in config]
    return found[0] if len(found) == 1 else None


def read_checkpoint(path: str | Path, expect: str | Collection[str] | None = None,
                    purpose: str = "this command") -> dict[str, Any]:
    """The state of a run folder's (or a file's) checkpoint, checked: safe load, schema version,
    structure and (with ``expect``) the model type.

    Args:
        path: a run folder (its ``checkpoint.pt``) or a checkpoint file.
        expect: the ``model_type`` (or types) the caller can use.
        purpose: what needs it, named in the message (``"models predict --depth"``).

    Returns:
        the state dict with ``config`` (a dict) and ``model_type`` filled in.

    Raises:
        InputError: missing, unreadable, holding Python objects, not a checkpoint, or of another model.
    """
    from grasplab_core.version import check_compatible

    p = Path(path)
    p = p / "checkpoint.pt" if p.is_dir() else p
    if not p.exists():
        raise InputError(f"{p}: no checkpoint; train one with `models train --out {p.parent}`")
    st = p.stat()
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _CACHE:
        state = _load(p)
        check_compatible(str(state.get("schema_version", "0.0")), str(p))
        if len(_CACHE) >= 4:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = state
    state = _CACHE[key]
    if expect is not None:
        want = [expect] if isinstance(expect, str) else list(expect)
        if state["model_type"] not in want:
            raise InputError(f"{p}: a {MODEL_TYPES[state['model_type']]} checkpoint, but {purpose} needs a "
                             f"{_names(want)} checkpoint; give the run folder of such a model")
    return dict(state)


def build_model_from(state: dict[str, Any], path: str | Path, make: Any) -> torch.nn.Module:
    """``make(config)`` with the checkpoint's weights loaded, in eval mode.

    Raises:
        InputError: the configuration does not make a model, or the weights do not fit it (a
            damaged or hand-edited checkpoint).
    """
    try:
        model = make(state["config"])
        model.load_state_dict(state["model"])
    except (RuntimeError, KeyError, TypeError, ValueError) as e:
        raise InputError(f"{path}: its configuration and weights do not make a {MODEL_TYPES[state['model_type']]} "
                         f"model ({type(e).__name__}: {_first_line(e)}); the checkpoint is damaged, "
                         "train it again") from None
    model.eval()
    return model
