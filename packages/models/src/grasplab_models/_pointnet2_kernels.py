"""Compiled CPU kernels of the PointNet++ index ops (numba; imported lazily by :mod:`grasplab_models.pointnet2`).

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
