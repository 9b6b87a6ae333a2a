"""Compiled CPU kernels of the PointNet++ index ops (numba; imported lazily by :mod:`grasplab_models.ops.pointnet2`).

Each kernel performs exactly the float operations of the pure-PyTorch op it replaces, in the same
order (no fast-math, no FMA contraction), so the indices it returns are the same. Compiled on
first use and cached next to this file (numba ``cache=True``).
"""

from __future__ import annotations

import numba
import numpy as np

_BLOCK = 256


@numba.njit(cache=True, nogil=True)
def fps(rows: np.ndarray, npoint: int, idx: np.ndarray) -> None:  # pragma: no cover - compiled
    """Farthest point sampling from point 0 of ``rows`` (B, 3, N) into ``idx`` (B, npoint).

    Per iteration: ``d = (x - cx)^2; d += (y - cy)^2; d += (z - cz)^2``, ``dist = min(dist, d)``,
    the next centre the *first* index of the largest ``dist`` (torch.argmax's rule).
    """
    b_n, _, n = rows.shape
    dist = np.empty(n, rows.dtype)
    for b in range(b_n):
        x, y, z = rows[b, 0], rows[b, 1], rows[b, 2]
        dist[:] = np.inf
        far = 0
        for i in range(npoint):
            idx[b, i] = far
            cx, cy, cz = x[far], y[far], z[far]
            for j in range(n):  # vectorisable: no cross-iteration dependence
                dx = x[j] - cx
                d = dx * dx
                dy = y[j] - cy
                d += dy * dy
                dz = z[j] - cz
                d += dz * dz
                if d < dist[j]:
                    dist[j] = d
            best = dist[0]
            far = 0
            for j in range(1, n):
                if dist[j] > best:
                    best = dist[j]
                    far = j


@numba.njit(cache=True, nogil=True)
def ball_query(rows: np.ndarray, centres: np.ndarray, r2: np.ndarray, nsample: np.ndarray,
               offset: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fused ball query of several radii in one scan of the points in index order.

    Args:
        rows: (B, 3, N) point coordinates as contiguous rows.
        centres: (B, S, 3).
        r2: (R,) squared radii (the op tests ``d2 < r2``), any order.
        nsample: (R,) samples per radius; ``offset`` (R,) where each radius' samples start in ``out``.
        out: (B, S, sum(nsample)) filled with, per radius, the first ``nsample`` indices inside the
            ball in index order, padded with the first one found (0 when none is).
    """
    b_n, _, n = rows.shape
    s_n = centres.shape[1]
    n_r = r2.shape[0]
    r2max = r2.max()
    cnt = np.zeros(n_r, np.int64)
    d2 = np.empty(_BLOCK, rows.dtype)
    for b in range(b_n):
        x, y, z = rows[b, 0], rows[b, 1], rows[b, 2]
        for s in range(s_n):
            cx, cy, cz = centres[b, s, 0], centres[b, s, 1], centres[b, s, 2]
            cnt[:] = 0
            left = n_r
            for j0 in range(0, n, _BLOCK):
                m = min(_BLOCK, n - j0)
                for t in range(m):  # vectorisable distance block
                    dx = x[j0 + t] - cx
                    dy = y[j0 + t] - cy
                    dz = z[j0 + t] - cz
                    d2[t] = dx * dx + dy * dy + dz * dz
                for t in range(m):
                    d = d2[t]
                    if d < r2max:
                        for q in range(n_r):
                            if d < r2[q] and cnt[q] < nsample[q]:
                                out[b, s, offset[q] + cnt[q]] = j0 + t
                                cnt[q] += 1
                                if cnt[q] == nsample[q]:
                                    left -= 1
                if left == 0:
                    break
            for q in range(n_r):
                first = out[b, s, offset[q]] if cnt[q] > 0 else 0
                for k in range(cnt[q], nsample[q]):
                    out[b, s, offset[q] + k] = first


@numba.njit(cache=True, nogil=True)
def grid_build(pts: np.ndarray, h: float):  # noqa: ANN201  # pragma: no cover - compiled
    """A uniform grid of cell size ``h`` over ``pts`` (N, 3): (lo (3,), dims (3,), order (N,), start (cells + 1,),
    sorted (N, 3) float64 coordinates in cell order). Cells are sorted by id, points by index within a cell."""
    n = pts.shape[0]
    lo = np.empty(3)
    dims = np.empty(3, np.int64)
    for a in range(3):
        mn, mx = np.inf, -np.inf
        for j in range(n):
            v = np.float64(pts[j, a])
            mn = min(mn, v)
            mx = max(mx, v)
        lo[a] = mn
        dims[a] = max(1, int(np.floor((mx - mn) / h)) + 1)
    cell = np.empty(n, np.int64)
    for j in range(n):
        c = 0
        for a in range(3):
            q = int(np.floor((np.float64(pts[j, a]) - lo[a]) / h))
            q = min(max(q, 0), dims[a] - 1)
            c = c * dims[a] + q
        cell[j] = c
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, np.int64)
    for j in range(n):
        start[cell[j] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    srt = np.empty((n, 3))
    for j in range(n):
        p = fill[cell[j]]
        fill[cell[j]] += 1
        order[p] = j
        for a in range(3):
            srt[p, a] = pts[j, a]
    return lo, dims, order, start, srt


@numba.njit(cache=True, nogil=True)
def knn(grid_lo, dims, order, start, srt, h, queries, k, out):  # noqa: ANN001, ANN201  # pragma: no cover
    """The ``k`` nearest points (squared distances in float64, like scipy's cKDTree) of each query
    (Q, 3) into ``out`` (Q, k), nearest first. Exact: the search grows by shells of cells until no
    unvisited point can be nearer than the k-th found; a cell whose box is farther than the k-th
    found is skipped. ``k`` must not exceed the number of points."""
    bd = np.empty(k)
    bi = np.empty(k, np.int64)
    for i in range(queries.shape[0]):
        qx, qy, qz = np.float64(queries[i, 0]), np.float64(queries[i, 1]), np.float64(queries[i, 2])
        cx = min(max(int(np.floor((qx - grid_lo[0]) / h)), 0), dims[0] - 1)
        cy = min(max(int(np.floor((qy - grid_lo[1]) / h)), 0), dims[1] - 1)
        cz = min(max(int(np.floor((qz - grid_lo[2]) / h)), 0), dims[2] - 1)
        bd[:] = np.inf
        bi[:] = -1
        r = 0
        while True:
            for x in range(max(0, cx - r), min(dims[0] - 1, cx + r) + 1):
                lo = grid_lo[0] + x * h
                gx = (lo - qx) ** 2 if qx < lo else ((qx - lo - h) ** 2 if qx > lo + h else 0.0)
                for y in range(max(0, cy - r), min(dims[1] - 1, cy + r) + 1):
                    lo = grid_lo[1] + y * h
                    gy = gx + ((lo - qy) ** 2 if qy < lo else ((qy - lo - h) ** 2 if qy > lo + h else 0.0))
                    shell = abs(x - cx) == r or abs(y - cy) == r
                    step = 1 if shell else 2 * r
                    base = (x * dims[1] + y) * dims[2]
                    for z in range(cz - r, cz + r + 1, max(step, 1)):
                        if z < 0 or z >= dims[2]:
                            continue
                        cell = base + z
                        p0, p1 = start[cell], start[cell + 1]
                        if p0 == p1:
                            continue
                        lo = grid_lo[2] + z * h
                        g = gy + ((lo - qz) ** 2 if qz < lo else ((qz - lo - h) ** 2 if qz > lo + h else 0.0))
                        if g > bd[k - 1] * (1.0 + 1e-9):
                            continue
                        for p in range(p0, p1):
                            dx = srt[p, 0] - qx
                            dy = srt[p, 1] - qy
                            dz = srt[p, 2] - qz
                            d = dx * dx + dy * dy + dz * dz
                            if d < bd[k - 1]:
                                t = k - 1
                                while t > 0 and bd[t - 1] > d:
                                    bd[t] = bd[t - 1]
                                    bi[t] = bi[t - 1]
                                    t -= 1
                                bd[t] = d
                                bi[t] = order[p]
            # every unvisited point lies outside the cube of cells c +- r: at least `bound` away
            bound = np.inf
            if cx - r > 0:
                bound = min(bound, qx - (grid_lo[0] + (cx - r) * h))
            if cx + r < dims[0] - 1:
                bound = min(bound, grid_lo[0] + (cx + r + 1) * h - qx)
            if cy - r > 0:
                bound = min(bound, qy - (grid_lo[1] + (cy - r) * h))
            if cy + r < dims[1] - 1:
                bound = min(bound, grid_lo[1] + (cy + r + 1) * h - qy)
            if cz - r > 0:
                bound = min(bound, qz - (grid_lo[2] + (cz - r) * h))
            if cz + r < dims[2] - 1:
                bound = min(bound, grid_lo[2] + (cz + r + 1) * h - qz)
            if bound == np.inf:
                break
            bound -= 1e-9 * h  # cell assignment rounding: stay conservative
            if bound > 0 and bd[k - 1] <= bound * bound:
                break
            r += 1
        for t in range(k):
            out[i, t] = bi[t]


@numba.njit(cache=True, nogil=True)
def to_frames(pts, idx, poses, out):  # noqa: ANN001, ANN201  # pragma: no cover - compiled
    """``out[p, j] = R_p^T (pts[idx[p, j]] - t_p)`` for (P, 4, 4) poses ``[R t]``: points in each pose's frame."""
    for p in range(idx.shape[0]):
        for j in range(idx.shape[1]):
            i = idx[p, j]
            dx = pts[i, 0] - poses[p, 0, 3]
            dy = pts[i, 1] - poses[p, 1, 3]
            dz = pts[i, 2] - poses[p, 2, 3]
            for c in range(3):
                out[p, j, c] = dx * poses[p, 0, c] + dy * poses[p, 1, c] + dz * poses[p, 2, c]
