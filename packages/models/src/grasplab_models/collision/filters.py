"""Analytic collision filters on the observed scene: the baselines Collision-GraspNet must beat.

Grasps are GraspNet-1Billion rows (n, 17) in the camera frame (R columns: approach x, width y,
height z; translation at the grasp point; the fingers reach ``depth`` beyond it).

* :func:`mfcm_scores`: graspnet-baseline's ``ModelFreeCollisionDetector`` (anchors note
  graspnet_eval §2.3), vectorised and chunked: the observed cloud voxelised at ``voxel``; points in
  the two fingers (``finger_length`` x ``finger_width``), the palm slab and the approach corridor
  (``approach_dist``) behind it, counted and divided by that volume in voxels; colliding when the
  ratio exceeds ``collision_thresh``. graspnet-baseline's test settings: voxel 0.01, approach
  0.05, threshold 0.01.
* :func:`occlusion_scores`: the same gripper volume sampled on a grid; a sample *behind* the
  observed depth at its pixel (in the camera's shadow) counts as occupied, so grasps that reach
  into unseen space score high. Score = max(MFCM ratio, occluded fraction of the volume).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasplab_core.config import Config
from grasplab_core.sampling import voxel_downsample


@dataclass(frozen=True)
class MFCMConfig(Config):
    """graspnet-baseline test-time settings (cfgs + test.py)."""

    voxel: float = 0.01
    approach_dist: float = 0.05
    collision_thresh: float = 0.01
    finger_width: float = 0.01
    finger_length: float = 0.06


def _gripper_frame(rows: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(g, m, 3) ``R^T (p - t)`` of every point for every grasp."""
    r = rows[:, 4:13].reshape(-1, 3, 3)
    t = rows[:, 13:16]
    return np.einsum("mj,gjk->gmk", points, r) - np.einsum("gj,gjk->gk", t, r)[:, None]


def _volume_masks(p: np.ndarray, rows: np.ndarray, cfg: MFCMConfig) -> tuple[np.ndarray, np.ndarray]:
    """(g, m) union of finger / palm / corridor masks, and the inner (between the fingers) mask."""
    h, w, d = rows[:, 2:3], rows[:, 1:2], rows[:, 3:4]
    fl, fw = cfg.finger_length, cfg.finger_width
    ap = max(cfg.approach_dist, fw)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    m1 = (z > -h / 2) & (z < h / 2)
    m2 = (x > d - fl) & (x < d)
    m3, m4 = y > -(w / 2 + fw), y < -w / 2
    m5, m6 = y < w / 2 + fw, y > w / 2
    m7 = (x <= d - fl) & (x > d - fl - fw)
    m8 = (x <= d - fl - fw) & (x > d - fl - fw - ap)
    left, right = m1 & m2 & m3 & m4, m1 & m2 & m5 & m6
    bottom, shifting = m1 & m3 & m5 & m7, m1 & m3 & m5 & m8
    inner = m1 & m2 & ~m4 & ~m6
    return left | right | bottom | shifting, inner


def _volume_voxels(rows: np.ndarray, cfg: MFCMConfig) -> np.ndarray:
    h, w = rows[:, 2], rows[:, 1]
    fl, fw, ap = cfg.finger_length, cfg.finger_width, max(cfg.approach_dist, cfg.finger_width)
    total = 2 * h * fl * fw + h * (w + 2 * fw) * fw + h * (w + 2 * fw) * ap
    return total / cfg.voxel ** 3


def mfcm_scores(points: np.ndarray, rows: np.ndarray, cfg: MFCMConfig = MFCMConfig(),
                chunk: int = 256) -> np.ndarray:
    """(n,) ``global_iou`` of graspnet-baseline's detector; colliding iff > ``cfg.collision_thresh``.

    Args:
        points: (m, 3) observed scene points, camera frame (voxelised here).
        rows: (n, 17) grasps.
    """
    from grasplab_models.collision import _filter_kernels
    from grasplab_models.ops._pointnet2_kernels import grid_build

    scene = voxel_downsample(np.asarray(points, np.float64), cfg.voxel)
    out = np.zeros(len(rows))
    if not len(rows) or not len(scene):
        return out
    rows = np.ascontiguousarray(rows, np.float64)
    reach = np.sqrt((rows[:, 1] / 2 + cfg.finger_width) ** 2 + rows[:, 2] ** 2 / 4 +
                    np.maximum(np.abs(rows[:, 3]), np.abs(rows[:, 3] - cfg.finger_length - cfg.finger_width -
                                                          max(cfg.approach_dist, cfg.finger_width))) ** 2)
    # only points within the gripper's reach of its grasp point can be inside (an exact crop): a
    # grid of the voxelised scene, each grasp tested against the points of the cells its ball covers
    cell = max(4 * cfg.voxel, float(np.median(reach)) / 4)
    hits = np.zeros(len(rows), np.int64)
    _filter_kernels.mfcm_counts(*grid_build(scene, cell), cell, rows, reach, cfg.finger_length, cfg.finger_width,
                                max(cfg.approach_dist, cfg.finger_width), hits)
    return hits / (_volume_voxels(rows, cfg) + 1e-6)


def _mfcm_scores_numpy(points: np.ndarray, rows: np.ndarray, cfg: MFCMConfig = MFCMConfig(),
                       chunk: int = 256) -> np.ndarray:
    """:func:`mfcm_scores` as vectorised numpy on chunks of grasps (the previous implementation;
    kept as the reference the compiled kernel is tested against)."""
    from scipy.spatial import cKDTree

    scene = voxel_downsample(np.asarray(points, np.float64), cfg.voxel)
    out = np.zeros(len(rows))
    if not len(rows) or not len(scene):
        return out
    tree = cKDTree(scene)
    reach = np.sqrt((rows[:, 1] / 2 + cfg.finger_width) ** 2 + rows[:, 2] ** 2 / 4 +
                    np.maximum(np.abs(rows[:, 3]), np.abs(rows[:, 3] - cfg.finger_length - cfg.finger_width -
                                                          max(cfg.approach_dist, cfg.finger_width))) ** 2)
    vol = _volume_voxels(rows, cfg)
    for s in range(0, len(rows), chunk):
        r = rows[s:s + chunk]
        near = tree.query_ball_point(r[:, 13:16], reach[s:s + chunk] + 1e-9)
        idx = np.unique(np.concatenate([np.asarray(n, np.int64) for n in near])) if len(near) else np.zeros(0, int)
        if not len(idx):
            continue
        hit, _ = _volume_masks(_gripper_frame(r, scene[idx]), r, cfg)
        out[s:s + chunk] = hit.sum(axis=1) / (vol[s:s + chunk] + 1e-6)
    return out


def mfcm_filter(points: np.ndarray, rows: np.ndarray, cfg: MFCMConfig = MFCMConfig()) -> np.ndarray:
    """(n,) bool, True where graspnet-baseline's detector calls the grasp colliding."""
    return mfcm_scores(points, rows, cfg) > cfg.collision_thresh


def gripper_volume_samples(rows: np.ndarray, cfg: MFCMConfig = MFCMConfig(), step: float = 0.005) -> tuple[np.ndarray, np.ndarray]:
    """Grid samples of each grasp's finger / palm / corridor volume: (n, k, 3) camera frame and (n, k) validity."""
    fl, fw, ap = cfg.finger_length, cfg.finger_width, max(cfg.approach_dist, cfg.finger_width)
    wmax = float(rows[:, 1].max()) if len(rows) else 0.1
    hmax = float(rows[:, 2].max()) if len(rows) else 0.02
    xs = np.arange(-fl - fw - ap, 0.0 + 1e-9, step)  # relative to the fingertip line x = d
    ys = np.arange(-(wmax / 2 + fw), wmax / 2 + fw + 1e-9, step)
    zs = np.arange(-hmax / 2 + step / 2, hmax / 2, step)
    g = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), -1).reshape(-1, 3)
    local = np.repeat(g[None], len(rows), 0)
    local[..., 0] += rows[:, 3:4]
    inside, _ = _volume_masks(local, rows, cfg)
    r = rows[:, 4:13].reshape(-1, 3, 3)
    cam = np.einsum("gij,gkj->gki", r, local) + rows[:, None, 13:16]
    return cam, inside


def occlusion_scores(points: np.ndarray, rows: np.ndarray, depth: np.ndarray, K: np.ndarray,
                     cfg: MFCMConfig = MFCMConfig(), margin: float = 0.01, step: float = 0.005) -> np.ndarray:
    """(n,) max(MFCM ratio, share of the gripper volume hidden behind the observed surface).

    Args:
        points: (m, 3) observed points, camera frame.  rows: (n, 17) grasps.
        depth: (H, W) observed depth, m (0 = no return: unknown, not counted as occupied).
        K: (3, 3) intrinsics.
        margin: a sample counts as hidden when it lies more than this behind the observed depth.
    """
    base = mfcm_scores(points, rows, cfg)
    if not len(rows):
        return base
    cam, inside = gripper_volume_samples(rows, cfg, step)
    z = cam[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.rint(K[0, 0] * cam[..., 0] / z + K[0, 2]).astype(np.int64)
        v = np.rint(K[1, 1] * cam[..., 1] / z + K[1, 2]).astype(np.int64)
    h, w = depth.shape
    ok = inside & (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    d = np.where(ok, depth[np.clip(v, 0, h - 1), np.clip(u, 0, w - 1)], 0.0)
    hidden = ok & (d > 0) & (z > d + margin)
    frac = hidden.sum(axis=1) / np.maximum(inside.sum(axis=1), 1)
    return np.maximum(base, frac)
