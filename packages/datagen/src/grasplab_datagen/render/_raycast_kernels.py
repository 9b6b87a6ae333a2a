"""Compiled ray-box intersection for the support of a view (numba; imported lazily by
:mod:`grasplab_datagen.render.raycast`)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def box_depth(fx, fy, cx, cy, m, o, half, diag, margin, depth, hit, cast):  # noqa: ANN001, ANN201  # pragma: no cover
    """Depth of a solid box along the ray of every pixel not already marked ``cast`` (slab method, float64).

    Args:
        fx, fy, cx, cy: intrinsics; the ray of pixel (row i, column j) is ``(x, y, 1)`` in the
            camera frame, ``x = (j - cx) / fx``, ``y = (i - cy) / fy``, so the hit distance is the depth.
        m: (3, 3) box from camera rotation; o: (3,) the camera centre in the box frame (outside the box).
        half: (3,) half extents.  diag: (3, 2) the diagonal splitting the face normal to axis ``a``
            on side ``s`` (0: -, 1: +) into its two triangles runs along ``u / hu = diag v / hv`` in
            the face's other two coordinates (in axis order).
        margin: a ray that passes within it of an edge of a triangle (a hit whose entry point
            lies within it of two faces' planes or of its face's diagonal, a miss that hits the
            box grown by it) is marked ``cast`` instead.
        depth: (H, W) f4 out, the entry distance (0 where the ray misses).
        hit: (H, W) bool out.  cast: (H, W) bool in/out, the pixels left to the triangle cast.
    """
    h, w = depth.shape
    for i in range(h):
        y = (i - cy) / fy
        for j in range(w):
            if cast[i, j]:
                continue
            x = (j - cx) / fx
            d0 = m[0, 0] * x + m[0, 1] * y + m[0, 2]
            d1 = m[1, 0] * x + m[1, 1] * y + m[1, 2]
            d2 = m[2, 0] * x + m[2, 1] * y + m[2, 2]
            tmin, tmax, gmin, gmax = -np.inf, np.inf, -np.inf, np.inf  # the box, and the box grown by margin
            for a in range(3):
                d = d0 if a == 0 else (d1 if a == 1 else d2)
                if d == 0.0:
                    if abs(o[a]) > half[a]:
                        tmax = -np.inf
                    if abs(o[a]) > half[a] + margin:
                        gmax = -np.inf
                    continue
                inv = 1.0 / d
                lo, hi = (-half[a] - o[a]) * inv, (half[a] - o[a]) * inv
                glo, ghi = (-half[a] - margin - o[a]) * inv, (half[a] + margin - o[a]) * inv
                if lo > hi:
                    lo, hi, glo, ghi = hi, lo, ghi, glo
                tmin, tmax = max(tmin, lo), min(tmax, hi)
                gmin, gmax = max(gmin, glo), min(gmax, ghi)
            if tmax >= tmin and tmin > 0.0:
                p0, p1, p2 = o[0] + tmin * d0, o[1] + tmin * d1, o[2] + tmin * d2
                e0, e1, e2 = abs(p0) - half[0], abs(p1) - half[1], abs(p2) - half[2]
                near = (e0 > -margin) + (e1 > -margin) + (e2 > -margin)  # within margin of two faces' planes
                if e0 >= e1 and e0 >= e2:  # the entry face and its diagonal
                    k, pu, pv, hu, hv = diag[0, 1 if p0 > 0 else 0], p1, p2, half[1], half[2]
                elif e1 >= e2:
                    k, pu, pv, hu, hv = diag[1, 1 if p1 > 0 else 0], p0, p2, half[0], half[2]
                else:
                    k, pu, pv, hu, hv = diag[2, 1 if p2 > 0 else 0], p0, p1, half[0], half[1]
                off = abs(pu * hv - k * pv * hu) / np.sqrt(hu * hu + hv * hv)
                if near >= 2 or off < margin:
                    cast[i, j] = True
                else:
                    depth[i, j] = tmin
                    hit[i, j] = True
            elif gmax >= gmin and gmin > 0.0:  # a near miss
                cast[i, j] = True


@numba.njit(cache=True, nogil=True)
def mark_inside(cast, r0, r1, c0, c1, lines):  # noqa: ANN001, ANN201  # pragma: no cover - compiled
    """Mark ``cast`` at the pixels of rows ``r0:r1``, columns ``c0:c1`` whose centre ``(u, v) = (column,
    row)`` satisfies every ``a u + b v + c >= 0`` of ``lines`` (L, 3) (a convex polygon, its margin in ``c``)."""
    n = lines.shape[0]
    for i in range(r0, r1):
        for j in range(c0, c1):
            inside = True
            for k in range(n):
                if lines[k, 0] * j + lines[k, 1] * i + lines[k, 2] < 0.0:
                    inside = False
                    break
            if inside:
                cast[i, j] = True
