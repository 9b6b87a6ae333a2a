"""Predictions of either grasp generator on every view of a views store, the one loop for both.

Writes ``OUT/%06d.npz`` per view (core's ``grasps`` kind, camera frame of that view: ``cam_from_grasp``
(G, 4, 4), ``opening`` (G,) m the gripper opening checked by the evaluation, ``score`` (G,), GraspNet
``rows`` (G, 17), and Contact-GraspNet's ``contact`` / ``contact_width``) and the folder's manifest
(:mod:`grasplab_core.predictions`), optionally after a collision post-filter (MFCM or
Collision-GraspNet) that drops grasps called colliding.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.errors import InputError

MODELS = ("contact-graspnet", "graspnet")
"""Checkpoint model types that predict grasps."""


def collision_post_filter(method: str) -> Any:
    """A function ``(points (N, 3), cam_from_grasp (P, 4, 4), opening (P,) m) -> (P,) bool colliding``.

    Args:
        method: 'mfcm' (graspnet-baseline's model-free detector, §4.1.1.3) or a Collision-GraspNet
            run folder / checkpoint (colliding when its probability is >= 0.5).
    """
    from grasplab_core.grasps import pose_to_graspnet

    if method == "mfcm":
        from grasplab_models.collision.filters import mfcm_filter

        return lambda pts, pose, w: mfcm_filter(pts, pose_to_graspnet(pose, w)) if len(pose) else np.zeros(0, bool)
    if not Path(method).exists():
        raise InputError(f"--collision {method}: neither 'mfcm' nor a Collision-GraspNet run folder / checkpoint")
    from grasplab_models.collision.net import classify
    from grasplab_models.collision.train import load_checkpoint

    net = load_checkpoint(method)
    return lambda pts, pose, w: classify(net, pts, pose) >= 0.5 if len(pose) else np.zeros(0, bool)


def save_grasps(path: str | Path, grasps: dict[str, np.ndarray]) -> Path:
    """Write a grasps ``.npz`` (core's ``grasps`` kind, :mod:`grasplab_core.artefacts`: validated, atomic)."""
    from grasplab_core.artefacts import write_artefact

    return write_artefact(path, "grasps", grasps)


def _contact_predictor(checkpoint: str | Path, data: str | Path, n_grasps: int, s_high: float, s_low: float,
                       opening: float | str | None) -> tuple[Any, dict[str, Any]]:
    from grasplab_core.grasps import pose_to_graspnet

    from grasplab_models.contact.net import apply_opening, predict_view
    from grasplab_models.contact.train import load_contact

    model = load_contact(checkpoint)

    def one(item: dict[str, Any], i: int) -> dict[str, np.ndarray]:
        feats = None
        if model.cfg.features:
            if "point_features" not in item:
                raise InputError(f"{data}: the model takes {model.cfg.features} feature channels but the store has none; "
                                 "render it with `datagen render --features curvature`")
            feats = item["point_features"]
        g = predict_view(model, item["points"], n_grasps, s_high=s_high, s_low=s_low, seed=i, features=feats)
        g = apply_opening(g, opening)
        return {**g, "rows": pose_to_graspnet(g["cam_from_grasp"], g["opening"], g["score"])}

    return one, {"n_grasps": n_grasps, "s_high": s_high, "s_low": s_low, "opening": opening}


def _graspnet_predictor(checkpoint: str | Path, opening: float | str | None) -> tuple[Any, dict[str, Any]]:
    from grasplab_models.contact.net import apply_opening
    from grasplab_models.graspnet.train import load_graspnet, predict_graspnet_view

    if opening != "predicted":
        apply_opening({"contact_width": np.zeros(0)}, opening)  # an unknown string fails here, before the model loads
    model = load_graspnet(checkpoint)

    def one(item: dict[str, Any], i: int) -> dict[str, np.ndarray]:
        g = predict_graspnet_view(model, item["points"], seed=i)
        # the width head (the labels' contact width), as decoded: clamped to [0, 0.1 / 1.2]
        g["contact_width"] = g["opening"] / 1.2
        if opening == "predicted":  # the release's decoded width, 1.2 x the width head, at most 0.1
            return g
        g = apply_opening(g, opening)
        g["rows"] = g["rows"].copy()
        g["rows"][:, 1] = g["opening"]
        return g

    return one, {"opening": opening}


def predict_views(checkpoint: str | Path, data: str | Path, out: str | Path, n_grasps: int = 2048,
                  progress: bool = True, s_high: float = 0.23, s_low: float = 0.19, collision: str | None = None,
                  opening: float | str | None = G.MAX_OPENING) -> dict[str, Any]:
    """Predictions of a Contact-GraspNet or GraspNet checkpoint for every view of a store as ``%06d.npz``.

    Args:
        n_grasps, s_high, s_low: Contact-GraspNet only (the GraspNet baseline keeps its decoded
            grasps). n_grasps: grasps per view (the thesis fills up to 2048, §4.1.2.3); s_high, s_low: the
            inference thresholds (thesis: 0.23 / 0.19; its best run 0.18 / 0.15).
        opening: the ``opening`` written, for both models (what the evaluation and the collision filter
            check; :func:`~grasplab_models.contact.net.apply_opening`): a fixed opening (the Panda
            approaches fully open, :data:`~grasplab_core.gripper.MAX_OPENING`, and closes on the object:
            the predicted contact distance would put the fingers on the surface and count as a
            collision), 'predicted' (Contact-GraspNet: the reference's ``min(w + 0.005, MAX_OPENING)``;
            GraspNet: the release's decoded width, 1.2 x its width head, at most 0.1) or 'contact' / None
            (the predicted contact distance; GraspNet's width head learns the labels' contact width).
            The predicted contact distance is kept as ``contact_width`` (GraspNet: its head as decoded,
            within [0, 0.1 / 1.2]).
        collision: drop predicted grasps a collision check calls colliding: 'mfcm' or a
            Collision-GraspNet run (Tables 5.1-5.2's "+ MFCM" rows); None keeps all.

    Returns:
        the summary written to the folder's manifest (model, views, grasps, seconds per view, settings).
    """
    from grasplab_core.predictions import clear_predictions, write_manifest
    from grasplab_core.reader import ViewReader
    from tqdm import tqdm

    from grasplab_models.checkpoints import read_checkpoint

    kind = read_checkpoint(checkpoint, MODELS, "`models predict --data`")["model_type"]
    if kind == "graspnet":
        one, settings = _graspnet_predictor(checkpoint, opening)
    else:
        one, settings = _contact_predictor(checkpoint, data, n_grasps, s_high, s_low, opening)
    check = collision_post_filter(collision) if collision else None
    r = ViewReader(data)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clear_predictions(out)
    t0 = time.perf_counter()
    n = dropped = 0
    filter_s = 0.0
    for i in tqdm(range(len(r)), desc=f"predict {kind}", disable=not progress):
        item = r[i]
        g = one(item, i)
        if check is not None:
            tf = time.perf_counter()
            keep = ~check(item["points"], g["cam_from_grasp"], g["opening"])
            filter_s += time.perf_counter() - tf
            dropped += int((~keep).sum())
            g = {k: v[keep] for k, v in g.items()}
        save_grasps(out / f"{i:06d}.npz", g)
        n += len(g["score"])
    secs = time.perf_counter() - t0
    summary = {"model": kind, "checkpoint": str(Path(checkpoint).resolve()), "views": len(r), "grasps": n,
               "seconds_per_view": secs / max(len(r), 1), **settings, "collision": collision,
               "dropped_as_colliding": dropped, "filter_seconds_per_view": filter_s / max(len(r), 1)}
    write_manifest(out, [f"{i:06d}" for i in range(len(r))], data, r.store.header.get("content_digest"), **summary)
    return summary
