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

GRASP_KEYS = ("cam_from_grasp", "contacts", "contact_width", "col_label")
FRAMES = ("camera", "plane")
"""Input frames of the grasp generators: ``camera`` (the reference: camera frame, mean-centred) or
``plane`` (:func:`plane_frame`: z along the support plane's normal, origin on the plane)."""
SUPPORT_TOL = 0.005
"""Points within this height of the support plane count as support, m."""


def support_plane(points: np.ndarray, seed: int = 0, hypotheses: int = 128, tol: float = SUPPORT_TOL,
                  sample: int = 4096) -> tuple[np.ndarray, float]:
    """The dominant plane of a cloud (the support a tabletop scene stands on): RANSAC, then a
    least-squares refit on its inliers.

    Args:
        points: (N, 3) camera frame, m.
        seed: the seed of the hypotheses (the plane is a pure function of points and seed).
        hypotheses: random 3-point planes scored on ``sample`` points.
        tol: inlier distance, m.

    Returns:
        ``(n (3,), d)`` with ``n . p + d = 0`` on the plane, ``|n| = 1``, oriented so that the
        camera (the origin) lies on the positive side (``d >= 0``).
    """
    p = np.asarray(points, np.float64)
    if len(p) < 3:
        raise ValueError(f"a support plane needs at least 3 points, got {len(p)}")
    rng = np.random.default_rng(seed)
    s = p[rng.choice(len(p), min(sample, len(p)), replace=False)]
    tri = s[rng.integers(0, len(s), (hypotheses, 3))]  # (H, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-12
    if not ok.any():
        raise ValueError("no support plane: the points are collinear")
    n = n[ok] / norm[ok, None]
    d = -(n * tri[ok, 0]).sum(1)
    best = int(np.argmax((np.abs(s @ n.T + d) < tol).sum(0)))
    inl = p[np.abs(p @ n[best] + d[best]) < tol]
    c = inl.mean(0)
    normal = np.linalg.svd(inl - c, full_matrices=False)[2][2]
    off = -float(normal @ c)
    if off < 0:
        normal, off = -normal, -off
    return normal, off


def plane_frame(points: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The ``plane`` input frame of a view: z = the support plane's normal (towards the camera),
    x = the camera's x axis projected onto the plane, origin = the foot on the plane of the mean
    of the points above it (the scene's centre at table height).

    Args:
        points: (N, 3) camera frame, m.

    Returns:
        ``in_from_cam`` (4, 4) rigid, and ``height`` (N,) of each point above the plane, m.
    """
    p = np.asarray(points, np.float64)
    n, d = support_plane(p, seed)
    h = p @ n + d
    above = h > SUPPORT_TOL
    c = (p[above] if above.any() else p).mean(0)
    origin = c - (c @ n + d) * n
    x = np.array([1.0, 0.0, 0.0]) - n[0] * n
    if np.linalg.norm(x) < 1e-6:
        x = np.array([0.0, 1.0, 0.0]) - n[1] * n
    x /= np.linalg.norm(x)
    r = np.stack([x, np.cross(n, x), n])  # rows: the input frame's axes in the camera frame
    t = np.eye(4)
    t[:3, :3] = r
    t[:3, 3] = -r @ origin
    return t, h


def select_points(height: np.ndarray | None, n: int, rng: np.random.Generator, support_share: float | None = None,
                  drop_below: bool = False) -> np.ndarray:
    """(n,) indices of the points a grasp generator sees.

    Args:
        height: (N,) height above the support plane (:func:`plane_frame`), m; None: uniform.
        n: points to pick (with replacement only when there are fewer candidates).
        support_share: at most this share of the picks on the support (|height| <= tol); the
            rest uniformly from the points above it (None: uniform over all candidates).
        drop_below: leave out the points below the support's top (its sides, the floor).
    """
    if height is None:
        raise ValueError("select_points needs heights; uniform sampling is rng.choice")
    cand = np.flatnonzero(height >= -SUPPORT_TOL) if drop_below else np.arange(len(height))
    if not len(cand):
        cand = np.arange(len(height))
    if support_share is None:
        return cand[rng.choice(len(cand), n, replace=len(cand) < n)]
    sup = cand[np.abs(height[cand]) <= SUPPORT_TOL]
    obj = cand[np.abs(height[cand]) > SUPPORT_TOL]
    k_obj = min(len(obj), n - int(round(support_share * n))) if len(sup) else min(len(obj), n)
    k_sup = n - k_obj
    if not len(sup):
        return obj[rng.choice(len(obj), n, replace=len(obj) < n)]
    a = obj[rng.choice(len(obj), k_obj, replace=False)] if k_obj else obj[:0]
    b = sup[rng.choice(len(sup), k_sup, replace=len(sup) < k_sup)]
    return np.sort(np.concatenate([a, b]))


def view_input(points: np.ndarray, n: int, rng: np.random.Generator, frame: str = "camera",
               support_share: float | None = None, drop_below: bool = False,
               seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """What a grasp generator sees of one view: ``(idx (n,), in_from_cam (4, 4))``.

    ``camera``: ``n`` uniform picks, identity transform (the trainers centre at the mean).
    ``plane``: the support plane's frame (:func:`plane_frame`, seeded by ``seed``) and
    :func:`select_points`.
    """
    if frame not in FRAMES:
        raise ValueError(f"input frame {frame!r}: one of {', '.join(FRAMES)}")
    if frame == "camera" and support_share is None and not drop_below:
        return rng.choice(len(points), n, replace=len(points) < n), np.eye(4)
    t, h = plane_frame(points, seed)
    idx = select_points(h, n, rng, support_share, drop_below)
    return idx, (t if frame == "plane" else np.eye(4))


class ViewDataset(Dataset):
    """Views of a store as tensors.

    Args:
        path: views store.
        points: resample each view to this many points (None keeps the store's N). Resampling is
            seeded by ``(seed, index, epoch)`` so items are reproducible.
        images: include depth and segmentation.
        seed: base seed of the resampling.

        frame, support_share, drop_below: the input the model sees (:func:`view_input`): the
            ``plane`` frame puts points, grasp poses and contacts in the support plane's frame.

    Item: ``points`` (P, 3) f32 in the input frame (``camera`` by default), ``in_from_cam`` (4, 4),
    ``point_instance`` (P,) i64, ``point_grasp`` (P,) i64
    (row in the item's grasps, -1 negative), ``grasps`` dict of (G, ...) tensors, ``intrinsics``,
    ``world_from_cam``, ``scene_index``, ``view_index`` (and ``point_features`` (P, C) when stored).
    """

    def __init__(self, path: str | Path, points: int | None = None, images: bool = False, seed: int = 0,
                 frame: str = "camera", support_share: float | None = None, drop_below: bool = False) -> None:
        if frame not in FRAMES:
            raise ValueError(f"input frame {frame!r}: one of {', '.join(FRAMES)}")
        self.reader = ViewReader(path, images=images)
        self.points = points
        self.seed = seed
        self.epoch = 0
        self.frame, self.support_share, self.drop_below = frame, support_share, drop_below

    def set_epoch(self, epoch: int) -> None:
        """Change the resampling stream (call once per epoch)."""
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.reader)

    def __getitem__(self, i: int) -> dict[str, Any]:
        v = self.reader[i]
        n = len(v["points"])
        in_from_cam = np.eye(4)
        rng = np.random.default_rng([self.seed, int(i), self.epoch])
        if self.frame != "camera" or self.support_share is not None or self.drop_below:
            idx, in_from_cam = view_input(v["points"], self.points or n, rng, self.frame, self.support_share,
                                          self.drop_below, seed=int(i))
        elif self.points is not None and self.points != n:
            idx = rng.choice(n, self.points, replace=self.points > n)
        else:
            idx = slice(None)
        grasps = {k: np.ascontiguousarray(v["grasps"][k]) for k in GRASP_KEYS}
        pts = v["points"][idx]
        if self.frame != "camera":
            r, t = in_from_cam[:3, :3], in_from_cam[:3, 3]
            pts = pts.astype(np.float64) @ r.T + t
            grasps["cam_from_grasp"] = (in_from_cam @ grasps["cam_from_grasp"]).astype(grasps["cam_from_grasp"].dtype)
            grasps["contacts"] = (grasps["contacts"] @ r.T + t).astype(grasps["contacts"].dtype)
        out: dict[str, Any] = {
            "points": torch.from_numpy(np.ascontiguousarray(pts, np.float32)),
            "point_instance": torch.from_numpy(v["point_instance"][idx].astype(np.int64)),
            "point_grasp": torch.from_numpy(v["point_grasp"][idx].astype(np.int64)),
            "grasps": {k: torch.from_numpy(g) for k, g in grasps.items()},
            "in_from_cam": torch.from_numpy(in_from_cam.astype(np.float32)),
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
    gmax = max(len(it["grasps"]["contact_width"]) for it in items)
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
