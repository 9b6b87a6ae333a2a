"""PyTorch access to views stores: a map-style ``Dataset`` that streams one view per item.

Built on :class:`grasplab_core.reader.ViewReader`: nothing is loaded up front beyond ~200 bytes
a view, each item reads its own chunks, and the dataset pickles as a path, so ``DataLoader``
worker processes open the store themselves. (Contact-GraspNet's TensorFlow loader kept all
labels of all scenes in memory: ~6 GB for 10,000 scenes.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from grasplab_core.reader import ViewReader
from torch.utils.data import Dataset

GRASP_KEYS = ("cam_from_grasp", "contacts", "width", "col_label")


class ViewDataset(Dataset):
    """Views of a store as tensors.

    Args:
        path: views store.
        points: resample each view to this many points (None keeps the store's N). Resampling is
            seeded by ``(seed, index, epoch)`` so items are reproducible.
        images: include depth and segmentation.
        seed: base seed of the resampling.

    Item: ``points`` (P, 3) f32 camera frame, ``point_instance`` (P,) i64, ``point_grasp`` (P,) i64
    (row in the item's grasps, -1 negative), ``grasps`` dict of (G, ...) tensors, ``intrinsics``,
    ``world_from_cam``, ``scene_index``, ``view_index`` (and ``point_features`` (P, C) when stored).
    """

    def __init__(self, path: str | Path, points: int | None = None, images: bool = False, seed: int = 0) -> None:
        self.reader = ViewReader(path, images=images)
        self.points = points
        self.seed = seed
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Change the resampling stream (call once per epoch)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.reader)

    def __getitem__(self, i: int) -> dict[str, Any]:
        v = self.reader[i]
        n = len(v["points"])
        if self.points is not None and self.points != n:
            rng = np.random.default_rng([self.seed, int(i), self.epoch])
            idx = rng.choice(n, self.points, replace=self.points > n)
        else:
            idx = slice(None)
        out: dict[str, Any] = {
            "points": torch.from_numpy(np.ascontiguousarray(v["points"][idx], np.float32)),
            "point_instance": torch.from_numpy(v["point_instance"][idx].astype(np.int64)),
            "point_grasp": torch.from_numpy(v["point_grasp"][idx].astype(np.int64)),
            "grasps": {k: torch.from_numpy(np.ascontiguousarray(v["grasps"][k])) for k in GRASP_KEYS},
            "intrinsics": torch.from_numpy(v["intrinsics"].astype(np.float32)),
            "world_from_cam": torch.from_numpy(v["world_from_cam"].astype(np.float32)),
            "scene_index": v["scene_index"], "view_index": v["view_index"],
        }
        if "point_features" in v:
            out["point_features"] = torch.from_numpy(np.ascontiguousarray(v["point_features"][idx], np.float32))
        for k in ("depth", "segmentation"):
            if k in v:
                out[k] = torch.from_numpy(np.ascontiguousarray(v[k]))
        return out


def collate_views(items: list[dict[str, Any]]) -> dict[str, Any]:
    """Stack fixed-size fields; pad grasps to the batch's largest count with a ``grasp_mask``.

    Returns:
        ``points`` (B, P, 3), ..., ``grasps`` dict of (B, Gmax, ...) tensors and ``grasp_mask``
        (B, Gmax) bool.
    """
    out: dict[str, Any] = {}
    for k in items[0]:
        if k == "grasps":
            continue
        vals = [it[k] for it in items]
        out[k] = torch.stack(vals) if isinstance(vals[0], torch.Tensor) else torch.tensor(vals)
    gmax = max(len(it["grasps"]["width"]) for it in items)
    mask = torch.zeros(len(items), gmax, dtype=torch.bool)
    grasps = {}
    for k in GRASP_KEYS:
        ref = items[0]["grasps"][k]
        buf = torch.zeros((len(items), gmax, *ref.shape[1:]), dtype=ref.dtype)
        for b, it in enumerate(items):
            g = it["grasps"][k]
            buf[b, : len(g)] = g
            mask[b, : len(g)] = True
        grasps[k] = buf
    out["grasps"] = grasps
    out["grasp_mask"] = mask
    return out
