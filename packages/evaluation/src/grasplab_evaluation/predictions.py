"""A prediction folder checked whole before any frame is scored.

``models predict`` (and ``evaluation oracle``) write ``predict.json`` last, listing the frames it
wrote and the views store they belong to (path and content digest; :mod:`grasplab_core.predictions`). :func:`check_predictions`
refuses, naming the file and what to do:

* a folder with no prediction file for any frame (an empty or wrong folder);
* frames without a file (a half-written folder of a failed run: the writers remove an earlier
  run's files first), unless ``allow_missing`` (missing frames then score 0; graspnetAPI would
  crash on them);
* a ``predict.json`` that is damaged, lists other frames, or names another views store;
* a file that is unreadable, truncated, of a non-numeric dtype (strings, bytes, objects), of
  the wrong shape, or with more than ``max_rows`` grasps (the cap keeps a runaway file from
  taking the machine's memory; the protocol's NMS reduces the rows, 1e5 take seconds).

Only the headers are read (``.npy`` headers, ``.npz`` member headers and CRCs:
:func:`grasplab_core.artefacts.check_artefact`), so checking a folder costs far less than scoring it. Rows with NaN or a non-orthonormal rotation are a matter
for :func:`grasplab_evaluation.sources.load_rows` (dropped with a warning naming the rows).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from grasplab_core.artefacts import check_artefact
from grasplab_core.errors import InputError
from grasplab_core.predictions import MANIFEST

MAX_ROWS = 250_000
"""Default cap on grasps per prediction file (``--max-rows``)."""


def check_file(path: Path, max_rows: int = MAX_ROWS) -> int:
    """Check one prediction file's structure (core's ``grasps`` / ``graspnet_rows`` kinds, every byte,
    without loading it); returns its number of grasps.

    Raises:
        InputError: naming the file, what is wrong and what is expected.
    """
    n = check_artefact(path, "graspnet_rows" if path.suffix == ".npy" else "grasps")
    if n > max_rows:
        raise InputError(f"{path}: {n} grasps, more than the cap of {max_rows} per frame; keep the best ones (e.g. "
                         "the top 10000 by score) or raise --max-rows")
    return int(n)


def check_predictions(source: Any, predictions: str | Path, allow_missing: bool = False,
                      max_rows: int = MAX_ROWS) -> list[str]:
    """Check a prediction folder against the frames of ``source`` before scoring it.

    Returns:
        warnings (frames scored 0 under ``allow_missing``).

    Raises:
        InputError: see the module docstring.
    """
    d = Path(predictions)
    if not d.is_dir():
        raise InputError(f"--predictions {d}: not a folder of per-frame prediction files")
    keys = list(source.keys())
    paths = {k: source.prediction_path(str(d), k) for k in keys}
    present = [k for k in keys if paths[k].is_file()]
    if not present:
        example = paths[keys[0]].relative_to(d) if keys else "?"
        raise InputError(f"--predictions {d}: no prediction file for any of the {len(keys)} frames (expected e.g. "
                         f"{example}); write them with `models predict --out {d}`")
    man = d / MANIFEST
    if man.exists():
        try:
            m = json.loads(man.read_text())
            assert isinstance(m, dict)
        except (ValueError, AssertionError, OSError):
            raise InputError(f"{man}: damaged (not a JSON object); rerun the predictor that wrote {d}") from None
        frames = m.get("frames")
        if frames is not None and sorted(map(str, frames)) != sorted(keys):
            raise InputError(f"{man}: lists {len(frames)} frames but the dataset has {len(keys)}; the predictions "
                             f"were made for another store (or split): predict on this one")
        want = (getattr(source, "identity", {}) or {}).get("views_digest")
        made_on = m.get("views_store") if isinstance(m.get("views_store"), dict) else {}
        got = made_on.get("content_digest")
        if want and got and want != got:
            raise InputError(f"{man}: the predictions were made on {made_on.get('path')} (content digest {got}), "
                             f"not on this views store ({want}); predict on it with `models predict`")
    missing = [k for k in keys if not paths[k].is_file()]
    warnings = []
    if missing:
        if not allow_missing:
            raise InputError(f"--predictions {d}: {len(missing)} of {len(keys)} frames have no prediction file "
                             f"(first: {paths[missing[0]]}); a failed or interrupted predictor? rerun it, or pass "
                             "--allow-missing to score those frames 0")
        warnings.append(f"{len(missing)} of {len(keys)} frames have no prediction file and score 0 (--allow-missing)")
    for k in present:
        check_file(paths[k], max_rows)
    return warnings
