"""What the GraspNet baseline's output can express of a views store's labels: predictions from perfect heads.

For every view, the `cpu` preset's input (its frame, points and seeds: the seeds of an untrained model, since
farthest point sampling does not depend on the weights) gets :func:`graspnet_labels`, and :func:`decode` turns
heads that say exactly what the labels say (objectness = labelled, the labelled view, angle and depth, the
label's width) into grasps, written as ``models predict`` writes them (the fixed opening of 0.08 m, a seeded
random score). Its AP is the ceiling of a GraspNet trained on these labels; the full oracle (``evaluation
oracle``, every labelled grasp at its own pose) is the ceiling of the labels themselves. The gap is what the
representation costs: a grasp at the seed instead of its own point (up to ``label_radius`` away), the views'
and angles' bins, and the depth bins.

Usage: python benchmarks/graspnet_label_oracle.py VIEWS.zarr OUT_DIR [--label-depth nearest|floor] [--seed S]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def label_oracle(views: str | Path, out: str | Path, label_depth: str = "floor", seed: int = 0) -> dict[str, float]:
    """Write the perfect-head predictions of every view of ``views`` into ``out``; returns grasps per view."""
    import torch
    from grasplab_core.artefacts import write_artefact
    from grasplab_core.grasps import graspnet_to_pose
    from grasplab_core.gripper import MAX_OPENING
    from grasplab_core.predictions import clear_predictions, write_manifest
    from grasplab_core.reader import ViewReader
    from grasplab_models.data import ViewDataset, collate_views
    from grasplab_models.graspnet.net import PRESETS, GraspNet, decode, graspnet_labels, heads_from_labels
    from tqdm import tqdm

    cfg = PRESETS["cpu"].replace(label_depth=label_depth)  # the profile's input and seeds; only the depth rule matters here
    torch.manual_seed(0)
    net = GraspNet(cfg).eval()
    ds = ViewDataset(views, points=cfg.points, seed=seed, frame=cfg.frame, support_share=cfg.support_share,
                     drop_below=cfg.drop_below)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clear_predictions(out)
    rng = np.random.default_rng(seed)
    counts = []
    for i in tqdm(range(len(ds)), desc=f"graspnet label oracle ({label_depth})"):
        b = collate_views([ds[i]])
        with torch.no_grad():
            s1 = net.stage1(b["points"])
        lab = graspnet_labels(cfg, s1["seeds"], torch.gather(b["point_instance"], 1, s1["seed_idx"]), b["grasps"],
                              b["grasp_mask"])
        pred = heads_from_labels(cfg, s1["seeds"], lab)
        rows = decode(net, pred)[0]  # the objectness-positive seeds: the labelled ones
        cam_from_in = np.linalg.inv(b["in_from_cam"][0].double().numpy())
        rows[:, 4:13] = (cam_from_in[:3, :3] @ rows[:, 4:13].reshape(-1, 3, 3)).reshape(-1, 9)
        rows[:, 13:16] = rows[:, 13:16] @ cam_from_in[:3, :3].T + cam_from_in[:3, 3]
        pose = graspnet_to_pose(rows)[0] if len(rows) else np.zeros((0, 4, 4))
        counts.append(len(pose))
        write_artefact(out / f"{i:06d}.npz", "grasps", {"cam_from_grasp": pose, "opening": np.full(len(pose), MAX_OPENING),
                                                        "score": rng.random(len(pose))})
    r = ViewReader(views)
    write_manifest(out, [f"{i:06d}" for i in range(len(ds))], views, r.store.header.get("content_digest"),
                   model="graspnet label oracle", label_depth=label_depth, seed=seed)
    return {"views": len(ds), "grasps_per_view": float(np.mean(counts)) if counts else 0.0}


def main(argv: list[str]) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("views")
    p.add_argument("out")
    p.add_argument("--label-depth", default="floor", choices=["nearest", "floor"])
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    print(label_oracle(a.views, a.out, a.label_depth, a.seed))


if __name__ == "__main__":
    main(sys.argv[1:])
