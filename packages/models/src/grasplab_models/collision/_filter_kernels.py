"""Compiled CPU kernel of the model-free collision detector (numba; imported lazily by :mod:`grasplab_models.collision.filters`).

The float operations are those of the vectorised numpy implementation it replaces, in the same
order (no fast-math, no FMA contraction), so every point gets the same gripper-frame coordinates
and the same finger / palm / corridor decisions.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def mfcm_counts(grid_lo, dims, order, start, srt, h, rows, reach, fl, fw, ap, out):  # noqa: ANN001, ANN201  # pragma: no cover
    """``out[g]``: scene points inside grasp ``g``'s fingers, palm slab or approach corridor.

    Args:
        grid_lo, dims, order, start, srt, h: the scene's grid (``grasplab_models.ops._pointnet2_kernels.grid_build``).
        rows: (n, 17) GraspNet rows (width 1, height 2, depth 3, R 4:13 row-major, t 13:16).
        reach: (n,) radius around ``t`` outside which no point can be inside the gripper volume.
        fl, fw, ap: finger length, finger width, approach distance (m).
    """
    for g in range(rows.shape[0]):
        w, hh, d = rows[g, 1], rows[g, 2], rows[g, 3]
        tx, ty, tz = rows[g, 13], rows[g, 14], rows[g, 15]
        r00, r01, r02 = rows[g, 4], rows[g, 5], rows[g, 6]
        r10, r11, r12 = rows[g, 7], rows[g, 8], rows[g, 9]
        r20, r21, r22 = rows[g, 10], rows[g, 11], rows[g, 12]
        # t R (einsum 'gj,gjk->gk'), then p R - t R per point (einsum 'mj,gjk->gmk' minus it)
        t0 = tx * r00 + ty * r10 + tz * r20
        t1 = tx * r01 + ty * r11 + tz * r21
        t2 = tx * r02 + ty * r12 + tz * r22
        rad = reach[g] + 1e-9
        rad2 = rad * rad
        lo = np.empty(3, np.int64)
        hi = np.empty(3, np.int64)
        for a, c in ((0, tx), (1, ty), (2, tz)):
            lo[a] = min(max(int(np.floor((c - rad - grid_lo[a]) / h)), 0), dims[a] - 1)
            hi[a] = min(max(int(np.floor((c + rad - grid_lo[a]) / h)), 0), dims[a] - 1)
        cnt = 0
        for x in range(lo[0], hi[0] + 1):
            for y in range(lo[1], hi[1] + 1):
                base = (x * dims[1] + y) * dims[2]
                for p in range(start[base + lo[2]], start[base + hi[2] + 1]):
                    px, py, pz = srt[p, 0], srt[p, 1], srt[p, 2]
                    dx, dy, dz = px - tx, py - ty, pz - tz
                    if dx * dx + dy * dy + dz * dz > rad2:
                        continue
                    lx = (px * r00 + py * r10 + pz * r20) - t0
                    ly = (px * r01 + py * r11 + pz * r21) - t1
                    lz = (px * r02 + py * r12 + pz * r22) - t2
                    m1 = (lz > -hh / 2) and (lz < hh / 2)
                    if not m1:
                        continue
                    m2 = (lx > d - fl) and (lx < d)
                    m3, m4 = ly > -(w / 2 + fw), ly < -w / 2
                    m5, m6 = ly < w / 2 + fw, ly > w / 2
                    m7 = (lx <= d - fl) and (lx > d - fl - fw)
                    m8 = (lx <= d - fl - fw) and (lx > d - fl - fw - ap)
                    if (m2 and m3 and m4) or (m2 and m5 and m6) or (m3 and m5 and (m7 or m8)):
                        cnt += 1
        out[g] = cnt
