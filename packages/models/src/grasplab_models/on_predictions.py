"""Collision classification and refinement of *predicted* grasps (thesis §5.3.2-5.3.3, Table 5.8-5.9).

The thesis' stages 2 and 3: a grasp generator's predictions (``models predict``), labelled against
the full meshes (``evaluation label-predictions``: ``frame``, ``row``, ``label`` 1 = colliding),
are classified by Collision-GraspNet, MFCM or the occlusion-aware check on the observation they
were predicted on, and the ones classified colliding are refined. The frames are those of our
views store (:class:`ViewFrames`: the view's stored points, depth and intrinsics) or of a
GraspNet-1Billion split (:class:`RootFrames`: points sampled from the depth image, seeded per
frame). Every method of a comparison sees the same samples: a ``max_samples`` subset is drawn from
the labels file and the seed alone.

Outputs (``.npz``):

* classification: ``label``, ``score`` (higher = colliding; ``>= 0.5`` is the method's colliding
  decision), ``scene``, ``frame``, ``row`` (and ``raw`` for the analytic checks), plus 0-d
  ``method``, ``checkpoint``, ``preset``, ``steps`` (what ``evaluation collision`` reads);
* refinement: per proposal ``frame``, ``row``, ``label``, ``scene``, ``original`` and ``pose``
  (camera frame), ``classifier_score``, ``attempted`` (classified colliding at ``threshold``),
  ``accepted``, ``tries``, plus the settings (``search``, ``accept``, ``max_tries``,
  ``threshold``, ``pivot``, ``min_points``, ``checkpoint``, ``preset``, ``steps``), which
  ``evaluation recheck`` and ``evaluation refine`` carry into Table 5.9.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError


class ViewFrames:
    """The views of one of our views stores as frames ``"%06d"``."""

    def __init__(self, data: str | Path) -> None:
        from grasplab_core.reader import ViewReader

        self.data = str(data)
        self.reader = ViewReader(data, images=True)

    def keys(self) -> list[str]:
        return [f"{i:06d}" for i in range(len(self.reader))]

    def observation(self, key: str) -> dict[str, np.ndarray]:
        """``points`` (N, 3) the view's stored cloud, ``depth`` (H, W), ``K`` (3, 3)."""
        v = self.reader[int(key)]
        return {"points": np.asarray(v["points"], np.float64), "depth": v["depth"], "K": v["intrinsics"]}

    def prediction_path(self, predictions: str | Path, key: str) -> Path:
        d = Path(predictions)
        npz = d / f"{key}.npz"
        return npz if npz.exists() or not (d / f"{key}.npy").exists() else d / f"{key}.npy"


class RootFrames:
    """The frames of a GraspNet-1Billion split, ``"%04d/%04d"``; ``points`` are sampled from the depth
    image with the frame's seed (as ``models predict --graspnet-root`` samples them)."""

    def __init__(self, root: str | Path, camera: str, split: str, points: int = 20000, seed: int = 0) -> None:
        from grasplab_models.graspnet.root import GraspNetFrames

        self.frames = GraspNetFrames(root, camera, split)
        self.points, self.seed = points, seed

    def keys(self) -> list[str]:
        return self.frames.keys()

    def observation(self, key: str) -> dict[str, np.ndarray]:
        from grasplab_models.predict_root import frame_seed

        obs = self.frames.observation(key)
        pts, _ = obs.points(self.points, seed=frame_seed(self.seed, key))
        return {"points": pts.astype(np.float64), "depth": obs.depth, "K": obs.K}

    def prediction_path(self, predictions: str | Path, key: str) -> Path:
        return self.frames.dump_path(predictions, key)


def read_labels(path: str | Path) -> dict[str, np.ndarray]:
    """``frame``, ``row``, ``label``, ``scene`` of an ``evaluation label-predictions`` file.

    Raises:
        InputError: not such a file.
    """
    from grasplab_core.artefacts import read_artefact

    out = read_artefact(path, "prediction_labels", ("frame", "row", "label", "scene")).arrays
    out["frame"] = out["frame"].astype(str)
    return out


def subset(labels: dict[str, np.ndarray], max_samples: int | None, seed: int,
           scenes: list[int] | None = None) -> np.ndarray:
    """Sorted indices into the labels: the given scenes only, at most ``max_samples`` of them drawn by
    ``seed`` (the same for every method that is compared)."""
    idx = np.arange(len(labels["label"]))
    if scenes:
        idx = idx[np.isin(labels["scene"][idx], scenes)]
    if max_samples is not None and len(idx) > max_samples:
        rng = np.random.default_rng(np.random.SeedSequence([seed, 5_003]))
        idx = np.sort(rng.choice(idx, max_samples, replace=False))
    return idx


def read_poses(path: Path, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(len(rows), 4, 4) camera-frame Panda poses and (len(rows),) gripper openings (m) of rows of a prediction
    file (ours, or GraspNet rows: their width column).

    Raises:
        InputError: the file is unreadable or has fewer rows than the labels name.
    """
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.grasps import graspnet_to_pose

    if Path(path).suffix == ".npy":
        pose, opening, _ = graspnet_to_pose(read_artefact(path, "graspnet_rows")[""])
    else:
        z = read_artefact(path, "grasps", ("cam_from_grasp", "opening"))
        pose, opening = z["cam_from_grasp"].astype(np.float64), z["opening"].astype(np.float64)
    if len(rows) and int(rows.max()) >= len(pose):
        raise InputError(f"{path}: {len(pose)} grasps, the labels name row {int(rows.max())}; label the predictions "
                         "again (`evaluation label-predictions`) after predicting")
    return pose[rows], np.broadcast_to(opening, (len(pose),))[rows]


def _by_frame(frames: Any, predictions: str | Path, labels: dict[str, np.ndarray], idx: np.ndarray):  # noqa: ANN202
    known = set(frames.keys())
    for key in np.unique(labels["frame"][idx]):
        if key not in known:
            raise InputError(f"the labels name frame {key}, which these frames do not have; give the data the "
                             "predictions were made on")
        m = idx[labels["frame"][idx] == key]
        pose, opening = read_poses(frames.prediction_path(predictions, key), labels["row"][m])
        yield key, m, frames.observation(key), pose, opening


def _run_info(checkpoint: str | Path) -> dict[str, Any]:
    run = Path(checkpoint)
    run = run if run.is_dir() else run.parent
    try:
        cfg = json.loads((run / "config.json").read_text())
    except (OSError, ValueError):
        cfg = {}
    return {"checkpoint": str(Path(checkpoint).resolve()), "preset": str(cfg.get("preset")),
            "steps": int(cfg.get("steps") or -1)}


def classify_predictions(method: str, frames: Any, predictions: str | Path, labels_path: str | Path,
                         out: str | Path, max_samples: int | None = None, seed: int = 0, collision_thresh: float = 0.01,
                         progress: bool = True) -> dict[str, Any]:
    """Score labelled predictions with ``method``: 'mfcm', 'occlusion-aware' or a Collision-GraspNet run.

    Returns:
        ``samples``, ``colliding`` (labels), ``proposals_per_second``, ``accuracy`` at the method's decision.
    """
    from grasplab_core.grasps import pose_to_graspnet
    from tqdm import tqdm

    from grasplab_models.collision.filters import MFCMConfig, mfcm_scores, occlusion_scores

    labels = read_labels(labels_path)
    idx = subset(labels, max_samples, seed)
    if method in ("mfcm", "occlusion-aware"):
        model, info, cfg = None, {"checkpoint": "", "preset": method, "steps": -1}, MFCMConfig(collision_thresh=collision_thresh)
    else:
        from grasplab_models.collision.net import classify
        from grasplab_models.collision.train import load_checkpoint

        model, info, cfg = load_checkpoint(method), _run_info(method), None
    score = np.zeros(len(idx))
    raw = np.zeros(len(idx))
    pos = {int(j): k for k, j in enumerate(idx)}
    t = time.perf_counter()
    n_frames = len(np.unique(labels["frame"][idx]))
    for _key, m, obs, pose, opening in tqdm(_by_frame(frames, predictions, labels, idx), total=n_frames,
                                             desc=f"classify {info['preset']}", unit="frame", disable=not progress):
        k = np.array([pos[int(j)] for j in m])
        if model is not None:
            score[k] = classify(model, obs["points"], pose)
            continue
        rows = pose_to_graspnet(pose, opening)
        r = mfcm_scores(obs["points"], rows, cfg) if method == "mfcm" else \
            occlusion_scores(obs["points"], rows, obs["depth"], obs["K"], cfg)
        raw[k] = r
        score[k] = (r > cfg.collision_thresh) * 0.5 + np.clip(r, 0, 1) * 0.5  # >= 0.5 iff the method says colliding
    secs = time.perf_counter() - t
    lab = labels["label"][idx]
    from grasplab_core.artefacts import write_artefact

    res = {"label": lab, "score": score, "scene": labels["scene"][idx], "frame": labels["frame"][idx],
           "row": labels["row"][idx]}
    if model is None:
        res["raw"] = raw
    write_artefact(out, "collision_scores", res, method=method if model is None else "collision-graspnet", **info)
    return {"samples": int(len(idx)), "colliding": int(lab.sum()), "proposals_per_second": len(idx) / max(secs, 1e-9),
            "accuracy": float(((score >= 0.5) == (lab == 1)).mean()) if len(idx) else 0.0, "preset": info["preset"]}


def refine_predictions(checkpoint: str | Path, frames: Any, predictions: str | Path, labels_path: str | Path,
                       out: str | Path, threshold: float = 0.5, tries: int = 100, search: str = "random",
                       accept: float = 0.5, max_samples: int | None = None, scenes: list[int] | None = None,
                       seed: int = 0, pivot: str = "centre", min_points: int = 5, progress: bool = True) -> dict[str, Any]:
    """Classify labelled predictions with a Collision-GraspNet run and refine those it calls colliding.

    Args:
        threshold: classified colliding when the probability is at least this (the thesis: 0.5).
        tries, search, accept, pivot, min_points: the refinement (:mod:`grasplab_models.collision.refine`).
        max_samples, scenes: the subset refined (the thesis: 9 scenes' predictions).

    Returns:
        ``proposals``, ``attempted``, ``accepted``, seconds.
    """
    from tqdm import tqdm

    from grasplab_models.collision.net import classify
    from grasplab_models.collision.refine import refine, refine_greedy
    from grasplab_models.collision.train import load_checkpoint

    run = refine_greedy if search == "greedy" else refine
    model = load_checkpoint(checkpoint)
    labels = read_labels(labels_path)
    idx = subset(labels, max_samples, seed, scenes)
    if not len(idx):
        raise InputError(f"--labels {labels_path}: no labelled predictions in scenes {scenes}")
    keys = ("original", "pose", "classifier_score", "attempted", "accepted", "tries")
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("index", *keys)}
    t0 = time.perf_counter()
    n_frames = len(np.unique(labels["frame"][idx]))
    for key, m, obs, pose, _ in tqdm(_by_frame(frames, predictions, labels, idx), total=n_frames, desc="refine",
                                     unit="frame", disable=not progress):
        s = classify(model, obs["points"], pose)
        col = s >= threshold
        refined, acc, used = pose.copy(), np.zeros(len(m), bool), np.zeros(len(m), np.int64)
        if col.any():
            fs = int(np.random.SeedSequence([seed, *map(int, key.split("/"))]).generate_state(1)[0])
            res = run(model, obs["points"], pose[col], tries=tries, threshold=accept, seed=fs, pivot=pivot,
                      min_points=min_points)
            refined[col], acc[col], used[col] = res["pose"], res["accepted"], res["tries"]
        for k, v in (("index", m), ("original", pose), ("pose", refined), ("classifier_score", s), ("attempted", col),
                     ("accepted", acc), ("tries", used)):
            parts[k].append(v)
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    order = np.argsort(cat.pop("index"), kind="stable")
    cat = {k: v[order] for k, v in cat.items()}
    from grasplab_core.artefacts import write_artefact

    res = {"frame": labels["frame"][idx], "row": labels["row"][idx], "label": labels["label"][idx],
           "scene": labels["scene"][idx], **cat}
    write_artefact(out, "refinements", res, search=search, accept=accept, max_tries=tries, threshold=threshold,
                   pivot=pivot, min_points=min_points, **_run_info(checkpoint))
    return {"proposals": int(len(idx)), "attempted": int(cat["attempted"].sum()), "accepted": int(cat["accepted"].sum()),
            "seconds": time.perf_counter() - t0}
