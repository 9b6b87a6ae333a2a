"""Train and test Collision-GraspNet on COL shards; the same samples for the analytic baselines.

Samples are (view, visible view grasp) pairs of a views store rendered from an ACRONYM-FORK01-COL
dataset, labelled by ``col_label`` (1 colliding, 0 valid). The last ``test_fraction`` of the scenes
(at least one) is held out, as the thesis holds out the last 1000 scenes. Training batches are
balanced 1:1 (§4.3.2); step ``s`` draws its batch from ``SeedSequence([seed, s])``, so a resumed
run continues exactly where it stopped.

Run folder::

    OUT/config.json        the preset + training options
    OUT/checkpoint.pt      model, optimiser, step, config, schema version (written atomically)
    OUT/log.jsonl          one line per logged step (loss, accuracy, lr)
    OUT/curves.png         loss and accuracy curves
    OUT/test.npz           held-out samples: label, score, scene, view, grasp
    OUT/metrics.json       accuracy, precision / recall of both classes at 0.5, timing
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_write_text
from grasplab_core.gripper import MAX_OPENING
from grasplab_core.reader import ViewReader
from grasplab_core.version import SCHEMA_VERSION

from grasplab_models import distributed as dist
from grasplab_models import runs
from grasplab_models.checkpoints import build_model_from, read_checkpoint
from grasplab_models.collision.net import (
    PRESETS,
    CollisionNetConfig,
    build_model,
    classify,
    faithful_inputs,
    query_inputs,
)


@dataclass
class Samples:
    """(view, grasp) samples: ``view`` (M,), ``grasp`` row in view_grasps (M,), ``label`` (M,), ``scene`` (M,)."""

    view: np.ndarray
    grasp: np.ndarray
    label: np.ndarray
    scene: np.ndarray

    def take(self, m: np.ndarray) -> Samples:
        return Samples(self.view[m], self.grasp[m], self.label[m], self.scene[m])


def col_samples(reader: ViewReader, test_fraction: float = 0.1) -> tuple[Samples, Samples]:
    """Train and test samples of a COL views store (split by scene: the last scenes are the test)."""
    label = np.asarray(reader.store["view_grasps"]["col_label"][:]).astype(np.int64)
    if len(label) == 0 or (label < 0).all():
        raise InputError(f"{reader.path}: no COL labels; render an ACRONYM-FORK01-COL dataset (datagen scenes --variant col)")
    n_g = np.diff(np.concatenate([[0], reader.grasp_ends]))
    view = np.repeat(np.arange(len(reader)), n_g)
    scene = reader.scene_index[view]
    grasp = np.arange(len(label))
    keep = label >= 0
    s = Samples(view[keep], grasp[keep], label[keep], scene[keep])
    is_test = runs.held_out(s.scene, test_fraction)
    return s.take(~is_test), s.take(is_test)


class SampleLoader:
    """Builds model inputs for samples (reads each view's points once per batch)."""

    def __init__(self, reader: ViewReader, cfg: CollisionNetConfig, cache_views: int = 1024) -> None:
        self.r, self.cfg = reader, cfg
        self.poses = reader.store["view_grasps"]["cam_from_grasp"]
        self._cache: dict[int, np.ndarray] = {}
        self._cache_max = cache_views

    def points(self, v: int) -> np.ndarray:
        """A view's points, from an LRU-bounded cache (a view is ~240 kB)."""
        if v not in self._cache:
            if len(self._cache) >= self._cache_max:
                self._cache.pop(next(iter(self._cache)))
            self._cache[v] = np.asarray(self.r.store["views"]["points"][v])
        return self._cache[v]

    def batch(self, s: Samples, rng: np.random.Generator) -> tuple[Any, torch.Tensor]:
        cfg = self.cfg
        pts = []
        for v in s.view:
            p = self.points(int(v))
            if cfg.model != "fast":
                p = p[rng.choice(len(p), cfg.scene_points, replace=len(p) < cfg.scene_points)]
            pts.append(p)
        scene = torch.from_numpy(np.stack(pts).astype(np.float32))
        poses = torch.from_numpy(read_rows(self.poses, s.grasp).astype(np.float32))
        y = torch.from_numpy(s.label.astype(np.float32))
        if cfg.model == "fast":  # each sample against its own view's points, one batched top-k
            from grasplab_models.collision.net import ANCHOR_SETS, camera_in_hand

            local = query_inputs(scene, poses, cfg.k_neighbours, anchors=ANCHOR_SETS[cfg.anchors])
            return ((local, camera_in_hand(poses)) if cfg.camera_feature else (local,)), y
        return faithful_inputs(scene, poses, cfg.gripper_points), y


def read_rows(arr: Any, idx: np.ndarray) -> np.ndarray:
    """Rows ``idx`` (any order, repeats allowed) of a zarr array."""
    u, inv = np.unique(idx, return_inverse=True)
    return np.asarray(arr.get_orthogonal_selection((u,)))[inv.reshape(-1)]


def balanced_batch(train: Samples, size: int, rng: np.random.Generator) -> Samples:
    """Half colliding, half valid samples (with replacement when a class is small)."""
    pos, neg = np.flatnonzero(train.label == 1), np.flatnonzero(train.label == 0)
    if not len(pos) or not len(neg):
        raise InputError("training needs both colliding and valid samples")
    h = size // 2
    idx = np.concatenate([rng.choice(pos, h, replace=len(pos) < h), rng.choice(neg, size - h, replace=len(neg) < size - h)])
    return train.take(rng.permutation(idx))


def lr_at(cfg: CollisionNetConfig, samples_seen: int, total_samples: int) -> float:
    """Exponential decay ``decay ** (samples / decay_samples)`` (thesis) or cosine to ``cosine_min``."""
    if cfg.cosine:
        f = min(1.0, samples_seen / max(total_samples, 1))
        return cfg.lr * (cfg.cosine_min + (1 - cfg.cosine_min) * 0.5 * (1 + math.cos(math.pi * f)))
    return cfg.lr * cfg.decay ** (samples_seen / cfg.decay_samples)


def train(data: str | Path, out: str | Path, preset: str | CollisionNetConfig = "cpu-small", steps: int = 300,
          seed: int = 0, test_fraction: float = 0.1, log_every: int = 10, max_test: int = 4000, progress: bool = True,
          threads: int | None = None, snapshot_every: int = 0, stop_after: int | None = None) -> dict[str, Any]:
    """Train (or resume) a preset on COL shards; test it on the held-out scenes; returns the metrics.

    Every logged row carries ``cpu_seconds``, the training process' CPU time so far (resumes
    included). ``snapshot_every`` keeps a checkpoint copy every so many steps (``snapshots/``);
    ``stop_after`` ends the run after that many steps of a ``steps``-step schedule (checkpointed
    there; a later call resumes it): the first steps of a long run, bit for bit.
    """
    from tqdm import tqdm

    cfg, preset = runs.resolve_preset(preset, PRESETS, CollisionNetConfig, "Collision-GraspNet")
    if threads:
        torch.set_num_threads(threads)
    ctx = dist.setup()
    ctx.check_batch(cfg.batch)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs.refuse_past(out, steps)
    reader = ViewReader(data)
    train_s, test_s = col_samples(reader, test_fraction)
    run_cfg = {"preset": preset, "model": "collision-graspnet", "config": cfg.to_dict(),
               "data": str(Path(data).resolve()), "steps": steps,
               "seed": seed, "test_fraction": test_fraction, "schema_version": SCHEMA_VERSION}
    cfg_path = out / "config.json"
    if cfg_path.exists():
        old = json.loads(cfg_path.read_text())
        if old["preset"] != preset or old["data"] != run_cfg["data"] or old["seed"] != seed:
            raise InputError(f"{out} holds a run of another preset, data or seed ({cfg_path}); use another --out")
    run_cfg["processes"] = ctx.world
    if ctx.is_main:
        atomic_write_text(cfg_path, json.dumps(run_cfg, indent=2, default=str))
    torch.manual_seed(seed)
    model = build_model(cfg)
    net, model, opt, step = runs.start(model, out, ctx, cfg.lr)
    loader = SampleLoader(reader, cfg)
    t0 = time.perf_counter()
    clock = runs.CpuClock(out)
    bar = tqdm(total=steps, initial=step, desc=f"train {preset}", disable=not (progress and ctx.is_main),
               dynamic_ncols=True)
    end = steps if stop_after is None else min(steps, stop_after)
    while step < end:
        rng = runs.step_rng(seed, step, ctx)
        batch = balanced_batch(train_s, cfg.batch, rng)  # the global batch; this rank trains on its slice
        if ctx.distributed:
            batch = batch.take(np.arange(cfg.batch)[ctx.rank_slice(cfg.batch)])
            rng = np.random.default_rng(np.random.SeedSequence([seed, step, ctx.rank]))
        inputs, y = dist.to_device(loader.batch(batch, rng), ctx.device)
        lr = lr_at(cfg, step * cfg.batch, steps * cfg.batch)
        for g in opt.param_groups:
            g["lr"] = lr
        net.train()
        logit = net(*inputs)
        loss = torch.nn.functional.binary_cross_entropy_with_logits(logit, y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        bar.update()
        if runs.should_log(step, steps, log_every, snapshot_every) or step == end:
            acc = dist.mean_scalar(float(((logit > 0).float() == y).float().mean()), ctx)
            loss_v = dist.mean_scalar(float(loss.detach()), ctx)
            bar.set_postfix(loss=f"{loss_v:.3f}", acc=f"{acc:.2f}")
            runs.log_step(ctx, out, {"step": step, "loss": loss_v, "accuracy": acc, "lr": lr, "cpu_seconds": clock()},
                          model, opt, cfg, preset, None, snapshot_every)
    bar.close()
    return runs.finish(ctx, model, out, t0, {"preset": preset, "steps": steps, "train_samples": int(len(train_s.label)),
                                             "test_samples_total": int(len(test_s.label)), "cpu_seconds": clock()},
                       lambda m: test(m, reader, test_s, out, max_test=max_test, seed=seed), preset)


def load_checkpoint(path: str | Path) -> torch.nn.Module:
    """A trained model from a run folder or checkpoint file (schema-version checked)."""
    state = read_checkpoint(path, "collision-graspnet", "a collision check (classify, refine, --collision)")
    model = build_model_from(state, path, lambda c: build_model(CollisionNetConfig.from_dict(c)))
    model.eval()
    return model


def test_subset(test_s: Samples, max_test: int, seed: int) -> Samples:
    """At most ``max_test`` held-out samples, balanced when possible (a fixed, seeded choice)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 999_983]))
    if len(test_s.label) <= max_test:
        return test_s
    pos, neg = np.flatnonzero(test_s.label == 1), np.flatnonzero(test_s.label == 0)
    h = max_test // 2
    idx = np.concatenate([rng.choice(pos, min(h, len(pos)), replace=False), rng.choice(neg, min(h, len(neg)), replace=False)])
    return test_s.take(np.sort(idx))


def test(model: torch.nn.Module, reader: ViewReader, test_s: Samples, out: Path, max_test: int = 4000,
         seed: int = 0) -> dict[str, Any]:
    """Score the held-out samples view by view; writes OUT/test.npz; returns accuracy and P/R at 0.5."""
    sub = test_subset(test_s, max_test, seed)
    score = np.zeros(len(sub.label))
    poses = reader.store["view_grasps"]["cam_from_grasp"]
    t = time.perf_counter()
    for v in np.unique(sub.view):
        m = np.flatnonzero(sub.view == v)
        pts = np.asarray(reader.store["views"]["points"][int(v)])
        score[m] = classify(model, pts, np.asarray(read_rows(poses, sub.grasp[m])))
    secs = time.perf_counter() - t
    from grasplab_core.artefacts import write_artefact

    write_artefact(out / "test.npz", "collision_scores", {"label": sub.label, "score": score, "scene": sub.scene,
                                                           "view": sub.view, "grasp": sub.grasp},
                   method="collision-graspnet", checkpoint=str((out / "checkpoint.pt").resolve()))
    return {**simple_metrics(sub.label, score), "test_samples": int(len(sub.label)),
            "proposals_per_second": len(sub.label) / secs if secs else None}


def simple_metrics(label: np.ndarray, score: np.ndarray, thr: float = 0.5) -> dict[str, float]:
    """Accuracy and precision / recall of both classes at ``thr`` (colliding = score >= thr)."""
    pred = score >= thr
    y = label.astype(bool)
    tp, fp, fn, tn = (pred & y).sum(), (pred & ~y).sum(), (~pred & y).sum(), (~pred & ~y).sum()
    return {"accuracy": float((tp + tn) / max(len(y), 1)),
            "precision_colliding": float(tp / max(tp + fp, 1)), "recall_colliding": float(tp / max(tp + fn, 1)),
            "precision_valid": float(tn / max(tn + fn, 1)), "recall_valid": float(tn / max(tn + fp, 1))}


def baseline_scores(method: str, data: str | Path, out: str | Path, test_fraction: float = 0.1,
                    max_test: int = 4000, seed: int = 0, **params: float) -> dict[str, Any]:
    """MFCM or the occlusion-aware check on exactly the held-out samples a training run tests on."""
    from grasplab_core.grasps import pose_to_graspnet

    from grasplab_models.collision.filters import MFCMConfig, mfcm_scores, occlusion_scores

    reader = ViewReader(data, images=method == "occlusion-aware")
    _, test_s = col_samples(reader, test_fraction)
    sub = test_subset(test_s, max_test, seed)
    poses = reader.store["view_grasps"]["cam_from_grasp"]
    cfg = MFCMConfig(**{k: v for k, v in params.items() if k in MFCMConfig.__dataclass_fields__})
    score = np.zeros(len(sub.label))
    t = time.perf_counter()
    for v in np.unique(sub.view):
        m = np.flatnonzero(sub.view == v)
        item = reader[int(v)]
        rows = pose_to_graspnet(np.asarray(read_rows(poses, sub.grasp[m])), MAX_OPENING)
        if method == "mfcm":
            score[m] = mfcm_scores(item["points"].astype(np.float64), rows, cfg)
        elif method == "occlusion-aware":
            score[m] = occlusion_scores(item["points"].astype(np.float64), rows, item["depth"], item["intrinsics"], cfg)
        else:
            raise InputError(f"--method {method}: expected mfcm or occlusion-aware")
    secs = time.perf_counter() - t
    thr = cfg.collision_thresh
    from grasplab_core.artefacts import write_artefact

    write_artefact(out, "collision_scores", {"label": sub.label, "score": (score > thr).astype(float) * 0.5
                                             + np.clip(score, 0, 1) * 0.5, "raw": score, "scene": sub.scene,
                                             "view": sub.view, "grasp": sub.grasp}, method=method)
    return {**simple_metrics(sub.label, (score > thr).astype(float)), "proposals_per_second": len(sub.label) / secs}
