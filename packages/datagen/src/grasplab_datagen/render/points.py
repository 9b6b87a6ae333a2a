"""Depth -> points, depth augmentation, and contact mapping (thesis eq. 4.10-4.12).

All points and contacts here are in the OpenCV camera frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasplab_core.cameras import Intrinsics


@dataclass(frozen=True)
class DepthNoise:
    """Contact-GraspNet's depth augmentation, then a 3x3 Gaussian blur (thesis §5.1.2.1).

    Attributes:
        sigma: per-pixel Gaussian noise, m.
        clip: noise clipped to +-clip, m.
        smooth: blur with the 3x3 binomial kernel [1 2 1]^T [1 2 1] / 16 over valid pixels.
    """

    sigma: float = 0.001
    clip: float = 0.005
    smooth: bool = True


def augment_depth(depth: np.ndarray, rng: np.random.Generator, cfg: DepthNoise = DepthNoise()) -> np.ndarray:
    """Noisy copy of ``depth`` (H, W); pixels without a return (0) stay 0 and do not bleed in.

    Only the rectangle bounding the valid pixels (plus a one-pixel rim of holes) is drawn and
    blurred: outside it nothing changes, and a hole contributes nothing to the blur.
    """
    rows, cols = np.flatnonzero((depth > 0).any(axis=1)), np.flatnonzero((depth > 0).any(axis=0))
    out = np.zeros_like(depth, dtype=np.float32)
    if len(rows) == 0:
        return out
    win = (slice(max(rows[0] - 1, 0), rows[-1] + 2), slice(max(cols[0] - 1, 0), cols[-1] + 2))
    out[win] = _augment(depth[win], rng, cfg)
    return out


def _augment(depth: np.ndarray, rng: np.random.Generator, cfg: DepthNoise) -> np.ndarray:
    from scipy.ndimage import correlate1d

    valid = depth > 0
    out = depth.astype(np.float32)  # a copy; holes are 0 and get no noise (drawn for valid pixels only)
    out[valid] += np.clip(rng.standard_normal(int(valid.sum()), dtype=np.float32) * np.float32(cfg.sigma),
                          -cfg.clip, cfg.clip)
    if cfg.smooth:
        k = np.array([0.25, 0.5, 0.25], np.float32)  # separable 3x3 binomial blur

        def blur(a: np.ndarray) -> np.ndarray:
            return correlate1d(correlate1d(a, k, axis=0, mode="nearest"), k, axis=1, mode="nearest")

        num, den = blur(out), blur(valid.astype(np.float32))
        out = np.where(valid, num / np.maximum(den, np.float32(1e-12)), np.float32(0.0))
    return out.astype(np.float32)


def backproject(depth: np.ndarray, K: Intrinsics, pixels: np.ndarray | None = None) -> np.ndarray:
    """Camera-frame points of the given flat pixel indices (all valid pixels when None): (M, 3)."""
    from grasplab_core.observation import backproject as core_backproject

    return core_backproject(depth, K.matrix, pixels)


def project(points: np.ndarray, K: Intrinsics) -> np.ndarray:
    """Pixel coordinates (M, 2) ``(u, v)`` of camera-frame points (M, 3)."""
    return np.stack([K.fx * points[:, 0] / points[:, 2] + K.cx, K.fy * points[:, 1] / points[:, 2] + K.cy], 1)


def sample_pixels(depth: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` flat indices of valid pixels, without replacement when there are enough (sorted)."""
    valid = np.flatnonzero(depth.reshape(-1) > 0)
    if len(valid) == 0:
        raise ValueError("the view sees nothing (no valid depth)")
    if len(valid) < n:
        return np.sort(valid[rng.choice(len(valid), size=n, replace=True)])
    keep = np.zeros(len(valid), bool)  # distinct picks: a mask gives them sorted without a sort
    keep[rng.choice(len(valid), size=n, replace=False)] = True
    return valid[keep]


def map_contacts(points: np.ndarray, contacts: np.ndarray, radius: float = 0.005,
                 positive: np.ndarray | None = None, pixels: np.ndarray | None = None,
                 K: Intrinsics | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Contact mapping (eq. 4.10-4.12): which points are positive, and which grasps are visible.

    A point is positive when the nearest contact of a *positive* grasp lies within ``radius``;
    it inherits that grasp (the lowest contact among equally near ones). A grasp is visible when
    one of its two contacts has a point within ``radius``.

    Args:
        points: (N, 3) sampled points.
        contacts: (G, 2, 3) grasp contacts, same frame.
        radius: contact mapping radius, m.
        positive: (G,) bool, grasps that may label points (all when None).
        pixels, K: when the points are the camera-frame back-projections of the sorted flat
            pixel indices ``pixels`` (N,) of an image with intrinsics ``K`` (a rendered view),
            the image is the spatial index (a compiled kernel, no trees). It finds the same pairs
            within ``radius``; it compares squared distances of its own arithmetic, so where two
            contacts are equally near to within float rounding (1e-16 relative) it may pick the
            other one than the KD-tree path, which sorts on scipy's distances.

    Raises:
        ValueError: ``pixels`` not one sorted flat index of the image per point.

    Returns:
        point_grasp (N,) i4: the grasp (row of ``contacts``) a point inherits, -1 for negatives;
        visible (G,) bool.
    """
    n, g = len(points), len(contacts)
    point_grasp = np.full(n, -1, np.int32)
    if g == 0 or n == 0:
        return point_grasp, np.zeros(g, bool)
    flat = contacts.reshape(-1, 3)
    owner = np.repeat(np.arange(g), 2)
    pos = np.ones(g, bool) if positive is None else np.asarray(positive, bool)
    if pixels is not None and K is not None:
        from grasplab_datagen.render._mapping_kernels import map_by_pixels

        pixels = np.asarray(pixels, np.int64)
        if pixels.shape != (n,) or (n and (pixels[0] < 0 or pixels[-1] >= K.height * K.width
                                            or (np.diff(pixels) < 0).any())):
            raise ValueError(f"pixels: expected {n} sorted flat indices of the {K.width}x{K.height} image, "
                             "one per point (the pixels the points were back-projected from)")
        seen = np.zeros(len(flat), bool)
        map_by_pixels(np.ascontiguousarray(points, np.float64), pixels, K.height, K.width,
                      float(K.fx), float(K.fy), float(K.cx), float(K.cy), np.ascontiguousarray(flat, np.float64),
                      pos[owner], float(radius), point_grasp, seen)
        return point_grasp, seen.reshape(g, 2).any(axis=1)
    from scipy.spatial import cKDTree

    # every (contact, point) pair within the radius, from two trees at once
    ctree = cKDTree(flat, balanced_tree=False, compact_nodes=False)
    ptree = cKDTree(points, balanced_tree=False, compact_nodes=False)
    pairs = ctree.sparse_distance_matrix(ptree, radius, output_type="ndarray")
    ci, pj, d = pairs["i"], pairs["j"], pairs["v"]
    seen = np.zeros(len(flat), bool)
    seen[ci] = True
    visible = seen.reshape(g, 2).any(axis=1)
    ok = pos[owner[ci]]
    ci, pj, d = ci[ok], pj[ok], d[ok]
    if len(ci):
        order = np.lexsort((ci, d, pj))  # by point, nearest contact first (the lowest among equally near)
        first = order[np.concatenate([[True], np.diff(pj[order]) != 0])]
        point_grasp[pj[first]] = owner[ci[first]]
    return point_grasp, visible


def map_contacts_brute_force(points: np.ndarray, contacts: np.ndarray, radius: float = 0.005,
                             positive: np.ndarray | None = None, chunk: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """The same as :func:`map_contacts` by full distance matrices (the baseline of the benchmark)."""
    g = len(contacts)
    flat = contacts.reshape(-1, 3)
    owner = np.repeat(np.arange(g), 2)
    pos = np.ones(g, bool) if positive is None else np.asarray(positive, bool)
    point_grasp = np.full(len(points), -1, np.int32)
    best_c = np.full(len(flat), np.inf)
    cand = flat[pos[owner]]
    cand_owner = owner[pos[owner]]
    for s in range(0, len(points), chunk):
        d2 = ((points[s:s + chunk, None, :] - flat[None]) ** 2).sum(-1)
        best_c = np.minimum(best_c, d2.min(axis=0))
        if len(cand):
            dc = ((points[s:s + chunk, None, :] - cand[None]) ** 2).sum(-1)
            j = dc.argmin(axis=1)
            ok = dc[np.arange(len(j)), j] <= radius ** 2
            point_grasp[s:s + chunk][ok] = cand_owner[j[ok]]
    return point_grasp, (best_c <= radius ** 2).reshape(g, 2).any(axis=1)
