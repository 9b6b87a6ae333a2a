"""Train Contact-GraspNet on views shards and write its predictions for the evaluation package.

Labels come from the shards' contact mapping (r = 0.005): a centre is positive when its point
inherits a collision-free grasp, whose approach, baseline and contact width are the targets. Scenes are
split as for Collision-GraspNet (the last 10 % held out). Run folder: ``config.json``,
``checkpoint.pt`` (model, optimiser, step, config, schema version; atomic), ``log.jsonl``,
``curves.png``, ``metrics.json``.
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
from grasplab_core.reader import ViewReader
from grasplab_core.version import SCHEMA_VERSION

from grasplab_models import distributed as dist
from grasplab_models import runs
from grasplab_models.checkpoints import build_model_from, read_checkpoint
from grasplab_models.contact.net import PRESETS, ContactGraspNet, ContactNetConfig, centre_labels, losses
from grasplab_models.data import ViewDataset, collate_views


def _batch(ds: ViewDataset, idx: np.ndarray) -> dict[str, Any]:
    b = collate_views([ds[int(i)] for i in idx])
    if ds.frame != "camera":  # the plane frame has its origin on the support already
        return b
    mean = b["points"].mean(1, keepdim=True)  # the cloud is centred at its mean (inference does the same)
    b["points"] = b["points"] - mean
    pose = b["grasps"]["cam_from_grasp"].clone()
    pose[..., :3, 3] -= mean[:, None, 0]
    b["grasps"]["cam_from_grasp"] = pose
    b["grasps"]["contacts"] = b["grasps"]["contacts"] - mean[:, None]
    return b


def train_contact(data: str | Path, out: str | Path, preset: str | ContactNetConfig = "cpu-small", steps: int = 200,
                  seed: int = 0, log_every: int = 10, progress: bool = True, features: bool = False,
                  snapshot_every: int = 0, stop_after: int | None = None) -> dict[str, Any]:
    """Train (or resume) Contact-GraspNet; returns the held-out metrics (loss terms, positive recall).

    Every logged row carries ``cpu_seconds``, the training process' CPU time so far (resumes
    included). ``snapshot_every`` keeps a checkpoint copy every so many steps (``snapshots/``).
    ``stop_after`` ends the run after that many steps of a ``steps``-step schedule (checkpointed
    there; a later call resumes it): the first steps of a long run, bit for bit.

    Args:
        features: feed the store's ``point_features`` channels (e.g. curvature RGB) as input
            features next to the xyz: the Contact-GraspNet-CRV model of §5.2.
    """
    from tqdm import tqdm

    cfg, preset = runs.resolve_preset(preset, PRESETS, ContactNetConfig, "Contact-GraspNet")
    if features:
        from dataclasses import replace

        fr = ViewReader(data)
        if not fr.has_features:
            raise InputError(f"{data}: no point_features channels; render with `datagen render --features curvature`")
        cfg = replace(cfg, features=int(fr.store["views"]["point_features"].shape[-1]), name=f"{cfg.name}-crv")
        preset = cfg.name
    ctx = dist.setup()
    ctx.check_batch(cfg.batch)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs.refuse_past(out, steps)
    ds = ViewDataset(data, points=cfg.points, seed=seed, frame=cfg.frame, support_share=cfg.support_share,
                     drop_below=cfg.drop_below)
    train_idx, test_idx = runs.split_views(ds.reader.scene_index)
    if not len(train_idx):
        raise InputError(f"{data}: no training views")
    if ctx.is_main:
        atomic_write_text(out / "config.json", json.dumps({
            "model": "contact-graspnet", "preset": preset, "config": cfg.to_dict(), "data": str(Path(data).resolve()),
            "steps": steps, "seed": seed, "schema_version": SCHEMA_VERSION, "processes": ctx.world}, indent=2))
    torch.manual_seed(seed)
    model = ContactGraspNet(cfg)
    net, model, opt, step = runs.start(model, out, ctx, cfg.lr)
    t0 = time.perf_counter()
    clock = runs.CpuClock(out)
    bar = tqdm(total=steps, initial=step, desc=f"train contact-graspnet {preset}",
               disable=not (progress and ctx.is_main), dynamic_ncols=True)
    end = steps if stop_after is None else min(steps, stop_after)
    while step < end:
        rng = runs.step_rng(seed, step, ctx)
        ds.set_epoch(step)
        views = rng.choice(train_idx, cfg.batch)  # the global batch; this rank trains on its slice
        b = dist.to_device(_batch(ds, views[ctx.rank_slice(cfg.batch)]), ctx.device)
        for g in opt.param_groups:
            g["lr"] = cfg.lr * cfg.decay ** (step * cfg.batch / cfg.decay_samples)
        net.train()
        pred = net(b["points"], b["point_features"] if cfg.features else None)
        lab = centre_labels(pred["centre_idx"], b["point_grasp"], b["grasps"], b["grasp_mask"], pred["centres"])
        ls = losses(pred, lab, cfg)
        opt.zero_grad()
        ls["total"].backward()
        opt.step()
        step += 1
        bar.update()
        if runs.should_log(step, steps, log_every, snapshot_every) or step == end:
            row = {"step": step, **{k: dist.mean_scalar(float(v.detach()), ctx) for k, v in ls.items()},
                   "accuracy": dist.mean_scalar(float(((pred["logit"] > 0) == lab["positive"]).float().mean()), ctx)}
            row["loss"] = row["total"]
            bar.set_postfix(loss=f"{row['loss']:.3f}")
            row["cpu_seconds"] = clock()
            runs.log_step(ctx, out, row, model, opt, cfg, preset, "contact-graspnet", snapshot_every)
    bar.close()
    held = test_idx if len(test_idx) else train_idx[:2]
    return runs.finish(ctx, model, out, t0, {"preset": preset, "steps": steps, "cpu_seconds": clock()},
                       lambda m: evaluate_contact(m, ds, held), f"contact-graspnet {preset}")


@torch.no_grad()
def evaluate_contact(model: ContactGraspNet, ds: ViewDataset, idx: np.ndarray) -> dict[str, float]:
    """Held-out loss terms and the recall / precision of positive centres at s > 0.5."""
    model.eval()
    tot: dict[str, float] = {}
    tp = fp = fn = 0
    for i in idx:
        b = _batch(ds, np.array([i]))
        pred = model(b["points"], b["point_features"] if model.cfg.features else None)
        lab = centre_labels(pred["centre_idx"], b["point_grasp"], b["grasps"], b["grasp_mask"], pred["centres"])
        for k, v in losses(pred, lab, model.cfg).items():
            tot[k] = tot.get(k, 0.0) + float(v) / len(idx)
        p, y = pred["logit"] > 0, lab["positive"]
        tp += int((p & y).sum())
        fp += int((p & ~y).sum())
        fn += int((~p & y).sum())
    return {**{f"test_{k}": v for k, v in tot.items()}, "test_positive_recall": tp / max(tp + fn, 1),
            "test_positive_precision": tp / max(tp + fp, 1), "test_views": int(len(idx))}


def load_contact(path: str | Path) -> ContactGraspNet:
    st = read_checkpoint(path, "contact-graspnet", "Contact-GraspNet prediction")
    model = build_model_from(st, path, lambda c: ContactGraspNet(ContactNetConfig.from_dict(c)))
    model.eval()
    return model

