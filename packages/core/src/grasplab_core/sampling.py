"""Seeded random helpers and farthest point sampling (numpy, vectorised per iteration)."""

from __future__ import annotations

import numpy as np


def rng_from(seed: int | np.random.Generator | np.random.SeedSequence | None) -> np.random.Generator:
    """A ``numpy.random.Generator`` from an int, a SeedSequence, a Generator (returned as is) or None (seed 0)."""
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(0 if seed is None else seed)


def farthest_point_sampling(points: np.ndarray, k: int, seed: int | np.random.Generator | None = 0,
                            start: int | None = None) -> np.ndarray:
    """Indices of ``k`` points chosen by iterative farthest point sampling.

    Args:
        points: (n, d) coordinates.
        k: number of indices (``k >= n`` returns ``arange(n)``).
        seed: seed or generator picking the first point when ``start`` is None.
        start: index of the first point.

    Returns:
        (min(k, n),) int64 indices; each next point maximises the distance to those chosen.
    """
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    if k >= n:
        return np.arange(n)
    first = int(rng_from(seed).integers(n)) if start is None else int(start)
    out = np.zeros(k, dtype=np.int64)
    out[0] = first
    dist = np.sum((pts - pts[first]) ** 2, axis=1)
    for i in range(1, k):
        nxt = int(np.argmax(dist))
        out[i] = nxt
        np.minimum(dist, np.sum((pts - pts[nxt]) ** 2, axis=1), out=dist)
    return out


def random_rotations(n: int, max_angle: float, rng: np.random.Generator) -> np.ndarray:
    """Rotations about uniformly random axes by angles uniform in ``[0, max_angle]``.

    Returns:
        (n, 3, 3) rotation matrices (Rodrigues' formula).
    """
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = rng.uniform(0.0, max_angle, size=n)
    k = np.zeros((n, 3, 3))
    k[:, 0, 1], k[:, 0, 2] = -axis[:, 2], axis[:, 1]
    k[:, 1, 0], k[:, 1, 2] = axis[:, 2], -axis[:, 0]
    k[:, 2, 0], k[:, 2, 1] = -axis[:, 1], axis[:, 0]
    s, c = np.sin(ang)[:, None, None], np.cos(ang)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def sample_triangles(triangles: np.ndarray, m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Area-weighted uniform points on triangles.

    Args:
        triangles: (F, 3, 3) triangle corners.
        m: number of points.
        rng: generator.

    Returns:
        points (m, 3) and the index (m,) of the triangle each lies on.
    """
    area = 0.5 * np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    idx = rng.choice(len(triangles), size=m, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(m)), rng.random(m)
    t = triangles[idx]
    pts = (1 - r1)[:, None] * t[:, 0] + (r1 * (1 - r2))[:, None] * t[:, 1] + (r1 * r2)[:, None] * t[:, 2]
    return pts, idx


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """(M, 3) the mean point per occupied voxel of ``points`` (n, 3).

    Voxels are anchored as Open3D's ``voxel_down_sample`` anchors them (at the minimum corner
    minus half a voxel), so the result matches what graspnetAPI and graspnet-baseline compute.
    """
    points = np.asarray(points, np.float64).reshape(-1, 3)
    if len(points) == 0:
        return points
    origin = points.min(axis=0) - voxel / 2
    key = np.floor((points - origin) / voxel).astype(np.int64)
    span = key.max(axis=0) + 1
    if float(np.prod(span.astype(np.float64))) < 2.0 ** 62:
        # one int64 per voxel whose numeric order is the rows' lexicographic order (np.unique(axis=0)'s)
        flat = (key[:, 0] * span[1] + key[:, 1]) * span[2] + key[:, 2]
        _, inv, counts = np.unique(flat, return_inverse=True, return_counts=True)
    else:
        _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    # per-voxel sums accumulated in point order (as np.add.at does): the same floats
    out = np.stack([np.bincount(inv, weights=points[:, a], minlength=len(counts)) for a in range(3)], 1)
    return out / counts[:, None]
