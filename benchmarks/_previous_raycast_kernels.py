"""The support kernel of commit 6d92a8a, kept for ``benchmarks/_previous.py``: every pixel of the image
visited, the three inverse direction components computed again for the grown box of a miss. Below,
that kernel as it was (``grasplab_datagen.render._raycast_kernels.box_depth``)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, inline="always")
def _slab(d, lo_plane, hi_plane, o, half, tmin, tmax):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """One axis of the slab method: the ray's entry and exit so far narrowed to the slab
    ``-half <= o + t d <= half`` (planes relative to the camera: ``lo_plane = -half - o``)."""
    if d == 0.0:
        return tmin, (tmax if abs(o) <= half else -np.inf)
    inv = 1.0 / d
    lo, hi = lo_plane * inv, hi_plane * inv
    if lo > hi:
        lo, hi = hi, lo
    return max(tmin, lo), min(tmax, hi)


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
    lo_b, hi_b = -half - o, half - o  # the slabs' planes relative to the camera, per axis
    lo_g, hi_g = -half - margin - o, half + margin - o  # the same of the box grown by margin
    # per entry face (normal to axis a): 1 / the length of its diagonal's normal (hu, hv) in its plane
    inv_n = np.empty(3)
    inv_n[0] = 1.0 / np.sqrt(half[1] * half[1] + half[2] * half[2])
    inv_n[1] = 1.0 / np.sqrt(half[0] * half[0] + half[2] * half[2])
    inv_n[2] = 1.0 / np.sqrt(half[0] * half[0] + half[1] * half[1])
    for i in range(h):
        y = (i - cy) / fy
        for j in range(w):
            if cast[i, j]:
                continue
            x = (j - cx) / fx
            d0 = m[0, 0] * x + m[0, 1] * y + m[0, 2]
            d1 = m[1, 0] * x + m[1, 1] * y + m[1, 2]
            d2 = m[2, 0] * x + m[2, 1] * y + m[2, 2]
            tmin, tmax = _slab(d0, lo_b[0], hi_b[0], o[0], half[0], -np.inf, np.inf)
            tmin, tmax = _slab(d1, lo_b[1], hi_b[1], o[1], half[1], tmin, tmax)
            tmin, tmax = _slab(d2, lo_b[2], hi_b[2], o[2], half[2], tmin, tmax)
            if tmax >= tmin and tmin > 0.0:
                p0, p1, p2 = o[0] + tmin * d0, o[1] + tmin * d1, o[2] + tmin * d2
                e0, e1, e2 = abs(p0) - half[0], abs(p1) - half[1], abs(p2) - half[2]
                near = (e0 > -margin) + (e1 > -margin) + (e2 > -margin)  # within margin of two faces' planes
                if e0 >= e1 and e0 >= e2:  # the entry face and its diagonal
                    a, k, pu, pv, hu, hv = 0, diag[0, 1 if p0 > 0 else 0], p1, p2, half[1], half[2]
                elif e1 >= e2:
                    a, k, pu, pv, hu, hv = 1, diag[1, 1 if p1 > 0 else 0], p0, p2, half[0], half[2]
                else:
                    a, k, pu, pv, hu, hv = 2, diag[2, 1 if p2 > 0 else 0], p0, p1, half[0], half[1]
                off = abs(pu * hv - k * pv * hu) * inv_n[a]  # distance from the face's diagonal
                if near >= 2 or off < margin:
                    cast[i, j] = True
                else:
                    depth[i, j] = tmin
                    hit[i, j] = True
                continue
            # a miss: is it a near miss (a hit of the box grown by margin)?
            gmin, gmax = _slab(d0, lo_g[0], hi_g[0], o[0], half[0] + margin, -np.inf, np.inf)
            gmin, gmax = _slab(d1, lo_g[1], hi_g[1], o[1], half[1] + margin, gmin, gmax)
            gmin, gmax = _slab(d2, lo_g[2], hi_g[2], o[2], half[2] + margin, gmin, gmax)
            if gmax >= gmin and gmin > 0.0:
                cast[i, j] = True

