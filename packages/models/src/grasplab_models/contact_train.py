"""Train Contact-GraspNet on views shards and write its predictions for the evaluation package.

Labels come from the shards' contact mapping (r = 0.005): a centre is positive when its point
inherits a collision-free grasp, whose approach, baseline and width are the targets. Scenes are
split as for Collision-GraspNet (the last 10 % held out). Run folder: ``config.json``,
``checkpoint.pt`` (model, optimiser, step, config, schema version; atomic), ``log.jsonl``,
``curves.png``, ``metrics.json``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from grasplab_core.errors import InputError
from grasplab_core.reader import ViewReader
from grasplab_core.version import SCHEMA_VERSION

from grasplab_models import distributed as dist
from grasplab_models.checkpoints import read_checkpoint, save_checkpoint
from grasplab_models.contact_net import PRESETS, ContactGraspNet, ContactNetConfig, centre_labels, losses, predict_view
from grasplab_models.data import ViewDataset, collate_views


def _split(reader: ViewReader, test_fraction: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    scenes = np.unique(reader.scene_index)
    n_test = max(1, int(round(test_fraction * len(scenes)))) if len(scenes) > 1 else 0
    test = np.isin(reader.scene_index, scenes[len(scenes) - n_test:])
    return np.flatnonzero(~test), np.flatnonzero(test)


def _batch(ds: ViewDataset, idx: np.ndarray) -> dict[str, Any]:
    b = collate_views([ds[int(i)] for i in idx])
    mean = b["points"].mean(1, keepdim=True)  # the cloud is centred at its mean (inference does the same)
    b["points"] = b["points"] - mean
    pose = b["grasps"]["cam_from_grasp"].clone()
    pose[..., :3, 3] -= mean[:, None, 0]
    b["grasps"]["cam_from_grasp"] = pose
    b["grasps"]["contacts"] = b["grasps"]["contacts"] - mean[:, None]
    return b


def train_contact(data: str | Path, out: str | Path, preset: str | ContactNetConfig = "cpu-small", steps: int = 200,
                  seed: int = 0, log_every: int = 10, progress: bool = True) -> dict[str, Any]:
    """Train (or resume) Contact-GraspNet; returns the held-out metrics (loss terms, positive recall)."""
    from tqdm import tqdm

    from grasplab_models.collision_train import plot_curves

    if isinstance(preset, ContactNetConfig):
        cfg, preset = preset, preset.name
    elif preset not in PRESETS:
        raise InputError(f"--preset {preset}: unknown; Contact-GraspNet presets are {', '.join(PRESETS)}")
    else:
        cfg = PRESETS[preset]
    ctx = dist.setup()
    ctx.check_batch(cfg.batch)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ds = ViewDataset(data, points=cfg.points, seed=seed)
    train_idx, test_idx = _split(ds.reader)
    if not len(train_idx):
        raise InputError(f"{data}: no training views")
    if ctx.is_main:
        (out / "config.json").write_text(json.dumps({
            "model": "contact-graspnet", "preset": preset, "config": cfg.to_dict(), "data": str(Path(data).resolve()),
            "steps": steps, "seed": seed, "schema_version": SCHEMA_VERSION, "processes": ctx.world}, indent=2))
    torch.manual_seed(seed)
    model = ContactGraspNet(cfg)
    ckpt, log_path = out / "checkpoint.pt", out / "log.jsonl"
    step = 0
    st = torch.load(ckpt, weights_only=False) if ckpt.exists() else None
    if st is not None:
        model.load_state_dict(st["model"])
        step = int(st["step"])
    net = dist.wrap(model, ctx)
    model = dist.unwrap(net)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    if st is not None:
        opt.load_state_dict(st["optimizer"])
    t0 = time.perf_counter()
    bar = tqdm(total=steps, initial=step, desc=f"train contact-graspnet {preset}",
               disable=not (progress and ctx.is_main), dynamic_ncols=True)
    while step < steps:
        rng = np.random.default_rng(np.random.SeedSequence([seed, step]))
        torch.manual_seed(seed * 1_000_003 + step + 7919 * ctx.rank)
        ds.set_epoch(step)
        views = rng.choice(train_idx, cfg.batch)  # the global batch; this rank trains on its slice
        b = dist.to_device(_batch(ds, views[ctx.rank_slice(cfg.batch)]), ctx.device)
        for g in opt.param_groups:
            g["lr"] = cfg.lr * cfg.decay ** (step * cfg.batch / cfg.decay_samples)
        net.train()
        pred = net(b["points"])
        lab = centre_labels(pred["centre_idx"], b["point_grasp"], b["grasps"], b["grasp_mask"], pred["centres"])
        ls = losses(pred, lab, cfg)
        opt.zero_grad()
        ls["total"].backward()
        opt.step()
        step += 1
        bar.update()
        if step % log_every == 0 or step == steps:
            row = {"step": step, **{k: dist.mean_scalar(float(v.detach()), ctx) for k, v in ls.items()},
                   "accuracy": dist.mean_scalar(float(((pred["logit"] > 0) == lab["positive"]).float().mean()), ctx)}
            row["loss"] = row["total"]
            if ctx.is_main:
                with open(log_path, "a") as f:
                    f.write(json.dumps(row) + "\n")
                bar.set_postfix(loss=f"{row['loss']:.3f}")
                save_checkpoint({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step,
                                 "config": cfg.to_dict(), "schema_version": SCHEMA_VERSION, "preset": preset,
                                 "model_type": "contact-graspnet"}, ckpt)
    bar.close()
    train_s = time.perf_counter() - t0
    dist.barrier(ctx)
    if not ctx.is_main:
        dist.teardown(ctx)
        return {"rank": ctx.rank, "train_seconds_this_run": train_s, "param_digest": dist.param_digest(model)}
    model = model.cpu()
    metrics = {"preset": preset, "steps": steps, "train_seconds_this_run": train_s, "processes": ctx.world,
               "param_digest": dist.param_digest(model),
               **evaluate_contact(model, ds, test_idx if len(test_idx) else train_idx[:2])}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    plot_curves(log_path, out / "curves.png", f"contact-graspnet {preset}")
    dist.teardown(ctx)
    return metrics


@torch.no_grad()
def evaluate_contact(model: ContactGraspNet, ds: ViewDataset, idx: np.ndarray) -> dict[str, float]:
    """Held-out loss terms and the recall / precision of positive centres at s > 0.5."""
    model.eval()
    tot: dict[str, float] = {}
    tp = fp = fn = 0
    for i in idx:
        b = _batch(ds, np.array([i]))
        pred = model(b["points"])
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
    st = read_checkpoint(path)
    model = ContactGraspNet(ContactNetConfig.from_dict(st["config"]))
    model.load_state_dict(st["model"])
    model.eval()
    return model


def predict_views(checkpoint: str | Path, data: str | Path, out: str | Path, n_grasps: int = 200,
                  progress: bool = True) -> dict[str, Any]:
    """Predictions for every view of a store as ``%06d.npz`` (the evaluation package's format)."""
    from tqdm import tqdm

    model = load_contact(checkpoint)
    r = ViewReader(data)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    n = 0
    for i in tqdm(range(len(r)), desc="predict", disable=not progress):
        g = predict_view(model, r[i]["points"], n_grasps, seed=i)
        path = out / f"{i:06d}.npz"
        tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
        with open(tmp, "wb") as f:
            np.savez(f, cam_from_grasp=g["cam_from_grasp"], width=g["width"], score=g["score"], contact=g["contact"])
        tmp.replace(path)
        n += len(g["score"])
    secs = time.perf_counter() - t0
    return {"views": len(r), "grasps": n, "seconds_per_view": secs / max(len(r), 1)}
