"""Train the GraspNet baseline on views shards and write predictions the evaluation package reads.

Labels come from the shards' grasps (see :func:`grasplab_models.graspnet.net.graspnet_labels`); scenes are
split as for the other models (the last 10 % held out). In training, stage 2 crops each labelled
seed along its ground-truth view (as the release does) and every other seed along its predicted
top view. Run folder: ``config.json``, ``checkpoint.pt`` (atomic; config and schema version),
``log.jsonl``, ``curves.png``, ``metrics.json``. Several processes: ``torchrun`` (see
:mod:`grasplab_models.distributed`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_write_text
from grasplab_core.version import SCHEMA_VERSION

from grasplab_models import distributed as dist
from grasplab_models import runs
from grasplab_models.checkpoints import build_model_from, read_checkpoint
from grasplab_models.data import ViewDataset, collate_views
from grasplab_models.graspnet.net import PRESETS, GraspNet, GraspNetConfig, decode, graspnet_labels, graspnet_losses


def _step(model: torch.nn.Module, b: dict[str, Any], cfg: GraspNetConfig, root: Any = None) -> tuple[dict, dict, dict]:
    net = dist.unwrap(model)
    s1 = net.stage1(b["points"])
    inst = torch.gather(b["point_instance"], 1, s1["seed_idx"])
    if root is not None:  # a GraspNet-1Billion root: the dataset's own labels
        from grasplab_models.graspnet.root import root_labels

        lab = root_labels(cfg, root, b["items"], s1["seeds"].detach().cpu(), inst.cpu())
    else:
        lab = graspnet_labels(cfg, s1["seeds"].detach().cpu(), inst.cpu(),
                              {k: v.cpu() for k, v in b["grasps"].items()}, b["grasp_mask"].cpu())
    lab = dist.to_device(lab, s1["seeds"].device)
    top, top_rot = net.top_view_rot(s1["view_score"].detach())
    rot = torch.where(lab["labelled"][..., None, None], lab["rot"], top_rot)
    s1["top_view"] = top
    pred = {**s1, **net.stage2(b["points"], s1["seeds"], rot)}
    return pred, lab, graspnet_losses(pred, lab, cfg)


class _RootData:
    """A GraspNet-1Billion root behind the interface the loop uses (``reader``-free)."""

    def __init__(self, root: str | Path, camera: str, points: int, seed: int) -> None:
        from grasplab_models.graspnet.root import GraspNetRoot

        self.root = GraspNetRoot(root, camera, range(100), points)
        self.seed, self.epoch = seed, 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def split(self) -> tuple[np.ndarray, np.ndarray]:
        return runs.split_views(np.array([s for s, _ in self.root.frames]))

    def batch(self, idx: np.ndarray) -> dict[str, Any]:
        items = [self.root.item(int(i), np.random.default_rng(np.random.SeedSequence([self.seed, int(i), self.epoch])))
                 for i in idx]
        return {"points": torch.from_numpy(np.stack([it["points"] for it in items])),
                "point_instance": torch.from_numpy(np.stack([it["point_instance"] for it in items])), "items": items}


def train_graspnet(data: str | Path | None, out: str | Path, preset: str | GraspNetConfig = "cpu-small",
                   steps: int = 200, seed: int = 0, log_every: int = 10, progress: bool = True,
                   graspnet_root: str | Path | None = None, camera: str = "realsense",
                   snapshot_every: int = 0, stop_after: int | None = None) -> dict[str, Any]:
    """Train (or resume) the GraspNet baseline; returns held-out losses and objectness accuracy.

    Args:
        data: a views store (labels derived from its grasps), or None with ``graspnet_root``.
        graspnet_root: train on a GraspNet-1Billion root's frames of scenes 0-99 with the
            dataset's own grasp and collision labels (:mod:`grasplab_models.graspnet.root`).

    Logged rows carry ``cpu_seconds`` (the process' CPU time, resumes included); ``snapshot_every``
    keeps a checkpoint copy every so many steps (``snapshots/``); ``stop_after`` ends the run after
    that many steps of the ``steps``-step schedule (checkpointed there; a later call resumes it).

    The learning rate drops by ``lr_gamma`` at the config's milestones (fractions of ``steps``:
    the release's epochs 8, 12 and 16 of 18).
    """
    from tqdm import tqdm

    cfg, preset = runs.resolve_preset(preset, PRESETS, GraspNetConfig, "GraspNet")
    ctx = dist.setup()
    ctx.check_batch(cfg.batch)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if (data is None) == (graspnet_root is None):
        raise InputError("give either a views store (--data) or a GraspNet-1Billion root (--graspnet-root)")
    root = None
    if graspnet_root is not None:
        rd = _RootData(graspnet_root, camera, cfg.points, seed)
        root, ds = rd.root, rd
        train_idx, test_idx = rd.split()
    else:
        ds = ViewDataset(data, points=cfg.points, seed=seed, frame=cfg.frame, support_share=cfg.support_share,
                         drop_below=cfg.drop_below)
        train_idx, test_idx = runs.split_views(ds.reader.scene_index)
    if not len(train_idx):
        raise InputError(f"{data or graspnet_root}: no training views")
    runs.refuse_past(out, steps)
    if ctx.is_main:
        atomic_write_text(out / "config.json", json.dumps({
            "model": "graspnet", "preset": preset, "config": cfg.to_dict(),
            "data": str(Path(data or graspnet_root).resolve()), "graspnet_root": graspnet_root is not None,
            "steps": steps, "seed": seed, "schema_version": SCHEMA_VERSION, "processes": ctx.world}, indent=2))
    torch.manual_seed(seed)
    model = GraspNet(cfg)
    net, model, opt, step = runs.start(model, out, ctx, cfg.lr)
    t0 = time.perf_counter()
    clock = runs.CpuClock(out)
    bar = tqdm(total=steps, initial=step, desc=f"train graspnet {preset}", disable=not (progress and ctx.is_main),
               dynamic_ncols=True)
    end = steps if stop_after is None else min(steps, stop_after)
    while step < end:
        rng = runs.step_rng(seed, step, ctx)
        ds.set_epoch(step)
        views = rng.choice(train_idx, cfg.batch)
        mine = views[ctx.rank_slice(cfg.batch)]
        b = ds.batch(mine) if root is not None else collate_views([ds[int(i)] for i in mine])
        b = dist.to_device(b, ctx.device)
        lr = cfg.lr * cfg.lr_gamma ** sum(step >= m * steps for m in cfg.lr_milestones)
        for g in opt.param_groups:
            g["lr"] = lr
        model.set_bn_momentum(max(cfg.bn_momentum * 0.5 ** int(step / max(cfg.bn_decay_every * steps, 1)),
                                  cfg.bn_momentum_min))
        net.train()
        pred, lab, ls = _step(net, b, cfg, root)
        opt.zero_grad()
        ls["total"].backward()
        opt.step()
        step += 1
        bar.update()
        if runs.should_log(step, steps, log_every, snapshot_every) or step == end:
            row = {"step": step, "lr": lr, **{k: dist.mean_scalar(float(v.detach()), ctx) for k, v in ls.items()}}
            row["loss"] = row["total"]
            row["accuracy"] = dist.mean_scalar(float((pred["objectness"].argmax(-1) == lab["objectness"])
                                                     .float().mean()), ctx)
            bar.set_postfix(loss=f"{row['loss']:.3f}")
            row["cpu_seconds"] = clock()
            runs.log_step(ctx, out, row, model, opt, cfg, preset, "graspnet", snapshot_every)
    bar.close()
    held = test_idx if len(test_idx) else train_idx[:2]
    return runs.finish(ctx, model, out, t0, {"preset": preset, "steps": steps, "cpu_seconds": clock()},
                       lambda m: evaluate_graspnet(m, ds, held, root), f"graspnet {preset}")


@torch.no_grad()
def evaluate_graspnet(model: GraspNet, ds: Any, idx: np.ndarray, root: Any = None) -> dict[str, float]:
    """Held-out loss terms, objectness accuracy and the top-view error of labelled seeds (degrees)."""
    model.eval()
    tot: dict[str, float] = {}
    acc = []
    err = []
    for i in idx:
        b = ds.batch(np.array([i])) if root is not None else collate_views([ds[int(i)]])
        pred, lab, ls = _step(model, b, model.cfg, root)
        for k, v in ls.items():
            tot[k] = tot.get(k, 0.0) + float(v) / len(idx)
        acc.append(float((pred["objectness"].argmax(-1) == lab["objectness"]).float().mean()))
        if lab["labelled"].any():
            v_pred = model.views[pred["top_view"][lab["labelled"]]]
            v_true = model.views[lab["view"][lab["labelled"]]]
            err.append(torch.rad2deg(torch.arccos((v_pred * v_true).sum(-1).clamp(-1, 1))).mean().item())
    return {**{f"test_{k}": v for k, v in tot.items()}, "test_objectness_accuracy": float(np.mean(acc)),
            "test_top_view_error_deg": float(np.mean(err)) if err else None, "test_views": int(len(idx))}


def load_graspnet(path: str | Path) -> GraspNet:
    st = read_checkpoint(path, "graspnet", "GraspNet-baseline prediction")
    model = build_model_from(st, path, lambda c: GraspNet(GraspNetConfig.from_dict(c)))
    model.eval()
    return model


@torch.no_grad()
def predict_graspnet_view(model: GraspNet, points: np.ndarray, seed: int = 0) -> dict[str, np.ndarray]:
    """Decoded grasps of one view's points (N, 3), camera frame, as Panda poses + GraspNet rows: ``cam_from_grasp``
    (G, 4, 4), ``opening`` (G,) m (the rows' width column), ``score`` (G,), ``rows`` (G, 17)."""
    from grasplab_core.grasps import graspnet_to_pose

    from grasplab_models.data import view_input

    cfg = model.cfg
    rng = np.random.default_rng(seed)
    pick, in_from_cam = view_input(points, cfg.points, rng, cfg.frame, cfg.support_share, cfg.drop_below, seed=seed)
    pts = (np.asarray(points, np.float64)[pick] @ in_from_cam[:3, :3].T + in_from_cam[:3, 3]).astype(np.float32)
    model.eval()
    pred = model(torch.from_numpy(pts)[None])
    rows = decode(model, pred)[0]
    if cfg.frame != "camera" and len(rows):  # rows back to the camera frame
        cam_from_in = np.linalg.inv(in_from_cam)
        rows = rows.copy()
        rows[:, 4:13] = (cam_from_in[:3, :3] @ rows[:, 4:13].reshape(-1, 3, 3)).reshape(-1, 9)
        rows[:, 13:16] = rows[:, 13:16] @ cam_from_in[:3, :3].T + cam_from_in[:3, 3]
    pose, opening, score = graspnet_to_pose(rows) if len(rows) else (np.zeros((0, 4, 4)), np.zeros(0), np.zeros(0))
    return {"cam_from_grasp": pose, "opening": opening, "score": score, "rows": rows}

