"""Compiled ray-box intersection for the support of a view (numba; imported lazily by
:mod:`grasplab_datagen.render.raycast`)."""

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


@numba.njit(cache=True, nogil=True, inline="always")
def _slab_inv(inv, lo_plane, hi_plane, tmin, tmax):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """:func:`_slab` for a ray not parallel to the slab, given ``inv = 1 / d`` (the same values)."""
    lo, hi = lo_plane * inv, hi_plane * inv
    if lo > hi:
        lo, hi = hi, lo
    return max(tmin, lo), min(tmax, hi)


@numba.njit(cache=True, nogil=True)
def box_depth(fx, fy, cx, cy, m, o, half, diag, margin, depth, seg, label, cast):  # noqa: ANN001, ANN201  # pragma: no cover
    """Depth of a solid box along the ray of every pixel not already marked ``cast`` (slab method, float64).

    Only the columns of each row that can see the box are visited (:func:`_box_row_spans`); the
    others miss it and keep their ``depth``, ``seg`` and ``cast`` as given. Each ray's three
    inverse direction components serve both the box and the box grown by ``margin``.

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
        seg: (H, W) i2 out, set to ``label`` where the ray hits the box (elsewhere left as given).
        cast: (H, W) bool in/out, the pixels left to the triangle cast.
    """
    h, w = depth.shape
    lo_b, hi_b = -half - o, half - o  # the slabs' planes relative to the camera, per axis
    lo_g, hi_g = -half - margin - o, half + margin - o  # the same of the box grown by margin
    # per entry face (normal to axis a): 1 / the length of its diagonal's normal (hu, hv) in its plane
    inv_n = np.empty(3)
    inv_n[0] = 1.0 / np.sqrt(half[1] * half[1] + half[2] * half[2])
    inv_n[1] = 1.0 / np.sqrt(half[0] * half[0] + half[2] * half[2])
    inv_n[2] = 1.0 / np.sqrt(half[0] * half[0] + half[1] * half[1])
    xs = np.empty(w)  # the columns' x, the same values as (j - cx) / fx per pixel
    for j in range(w):
        xs[j] = (j - cx) / fx
    span = np.empty((h, 2), np.int64)  # per row, the columns that can see the box (grown by margin)
    _box_row_spans(fx, fy, cx, cy, m, o, half, margin, span, w)
    for i in range(h):
        y = (i - cy) / fy
        for j in range(span[i, 0], span[i, 1]):
            if cast[i, j]:
                continue
            x = xs[j]
            d0 = m[0, 0] * x + m[0, 1] * y + m[0, 2]
            d1 = m[1, 0] * x + m[1, 1] * y + m[1, 2]
            d2 = m[2, 0] * x + m[2, 1] * y + m[2, 2]
            if d0 == 0.0 or d1 == 0.0 or d2 == 0.0:  # a ray parallel to a face: the general path
                tmin, tmax = _slab(d0, lo_b[0], hi_b[0], o[0], half[0], -np.inf, np.inf)
                tmin, tmax = _slab(d1, lo_b[1], hi_b[1], o[1], half[1], tmin, tmax)
                tmin, tmax = _slab(d2, lo_b[2], hi_b[2], o[2], half[2], tmin, tmax)
                gmin, gmax = _slab(d0, lo_g[0], hi_g[0], o[0], half[0] + margin, -np.inf, np.inf)
                gmin, gmax = _slab(d1, lo_g[1], hi_g[1], o[1], half[1] + margin, gmin, gmax)
                gmin, gmax = _slab(d2, lo_g[2], hi_g[2], o[2], half[2] + margin, gmin, gmax)
            else:
                i0, i1, i2 = 1.0 / d0, 1.0 / d1, 1.0 / d2
                tmin, tmax = _slab_inv(i0, lo_b[0], hi_b[0], -np.inf, np.inf)
                tmin, tmax = _slab_inv(i1, lo_b[1], hi_b[1], tmin, tmax)
                tmin, tmax = _slab_inv(i2, lo_b[2], hi_b[2], tmin, tmax)
                gmin, gmax = _slab_inv(i0, lo_g[0], hi_g[0], -np.inf, np.inf)
                gmin, gmax = _slab_inv(i1, lo_g[1], hi_g[1], gmin, gmax)
                gmin, gmax = _slab_inv(i2, lo_g[2], hi_g[2], gmin, gmax)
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
                    seg[i, j] = label
            elif gmax >= gmin and gmin > 0.0:  # a near miss (a hit of the box grown by margin)
                cast[i, j] = True


DOP_DIRECTIONS = 16  # a mesh's silhouette is bounded by its support lines in 16 directions (22.5 degrees apart)


@numba.njit(cache=True, nogil=True)
def _dop_normals():  # noqa: ANN202  # pragma: no cover - compiled
    """The :data:`DOP_DIRECTIONS` unit directions ``(nu, nv)`` (each (16,)) of the support lines,
    22.5 degrees apart from the +u axis, the vertical and horizontal ones exact."""
    nd = DOP_DIRECTIONS
    nu = np.cos(np.arange(nd) * (2.0 * np.pi / nd))
    nv = np.sin(np.arange(nd) * (2.0 * np.pi / nd))
    nu[np.abs(nu) < 1e-12] = 0.0
    nv[np.abs(nv) < 1e-12] = 0.0
    return nu, nv


@numba.njit(cache=True, nogil=True)
def mark_silhouettes(cast, uv, ends, skip, margin):  # noqa: ANN001, ANN201  # pragma: no cover - compiled
    """Mark ``cast`` (H, W) at the pixels whose centre ``(u, v) = (column, row)`` lies inside a
    mesh's projected-vertex polygon grown by ``margin`` px.

    The polygon is the 16-sided discrete-orientation polytope of the projected vertices: in each
    of 16 directions ``n`` the half-plane ``n . p <= max_vertices n . p``. It holds their convex
    hull, hence the projection of every triangle (within 1.3 % of the hull's area for a round
    silhouette), and needs no sort.

    Args:
        cast: (H, W) bool in/out.
        uv: (V, 2) f8 projected vertices of every mesh, pixel coordinates, mesh after mesh.
        ends: (M,) end offsets of each mesh's vertices in ``uv``.
        skip: (M,) bool, meshes to leave out (the caller marks them otherwise).
        margin: px added to every support distance.
    """
    h, w = cast.shape
    nd = DOP_DIRECTIONS
    nu, nv = _dop_normals()
    support = np.empty(nd)
    start = 0
    for k in range(len(ends)):
        stop = ends[k]
        if stop == start or skip[k]:
            start = stop
            continue
        support[:] = -np.inf
        for q in range(start, stop):
            for d in range(nd):
                x = nu[d] * uv[q, 0] + nv[d] * uv[q, 1]
                if x > support[d]:
                    support[d] = x
        start = stop
        for d in range(nd):
            support[d] += margin
        # rows: n = (0, +-1) bound v; columns within a row: each direction bounds u
        r0 = max(0, int(np.ceil(-support[3 * nd // 4])))  # n = (0, -1): -v <= s
        r1 = min(h - 1, int(np.floor(support[nd // 4])))  # n = (0, 1): v <= s
        for i in range(r0, r1 + 1):
            lo, hi = -np.inf, np.inf
            for d in range(nd):
                rest = support[d] - nv[d] * i  # nu u <= rest
                if nu[d] > 0.0:
                    hi = min(hi, rest / nu[d])
                elif nu[d] < 0.0:
                    lo = max(lo, rest / nu[d])
                elif rest < 0.0:
                    hi = -np.inf
            c0, c1 = max(0, int(np.ceil(lo))), min(w - 1, int(np.floor(hi)))
            for j in range(c0, c1 + 1):
                cast[i, j] = True


BOX_SPAN_MARGIN = 1.5  # px: the columns of a row within this of the box's projected polygon are visited


@numba.njit(cache=True, nogil=True)
def _box_row_spans(fx, fy, cx, cy, m, o, half, margin, span, w):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """Per image row ``i``, the columns ``span[i, 0] <= j < span[i, 1]`` (of ``w``) whose pixel
    centres ``(u, v) = (j, i)`` lie within :data:`BOX_SPAN_MARGIN` px of the 16-sided polygon of
    support lines around the box's projected corners. The polygon holds the corners' convex hull,
    so the projection of the whole box when every corner is in front of the camera; a corner of the
    box grown by ``margin`` lies within ``sqrt(3) margin`` of one of the box's, which moves its
    projection by at most ``f s (1 + (|x| + |y|) / z) / (z - s)`` px (``s = sqrt(3) margin``,
    camera-frame corner ``(x, y, z)``). Where that bound is not under half the px margin for every
    corner (a corner behind or next to the camera), every column of every row is visited. So the
    ray of a pixel outside a span misses the box and the box grown by ``margin``.

    Args: as :func:`box_depth`; span: (H, 2) int64 out.
    """
    h = span.shape[0]
    nd = DOP_DIRECTIONS
    us = np.empty(8)
    vs = np.empty(8)
    s = np.sqrt(3.0) * margin
    f = max(fx, fy)
    q = 0
    for s0 in (-1.0, 1.0):
        for s1 in (-1.0, 1.0):
            for s2 in (-1.0, 1.0):
                b0, b1, b2 = s0 * half[0] - o[0], s1 * half[1] - o[1], s2 * half[2] - o[2]
                x = m[0, 0] * b0 + m[1, 0] * b1 + m[2, 0] * b2  # camera frame: m.T (corner - o)
                y = m[0, 1] * b0 + m[1, 1] * b1 + m[2, 1] * b2
                z = m[0, 2] * b0 + m[1, 2] * b1 + m[2, 2] * b2
                if z - s <= 0.0 or f * s * (1.0 + (abs(x) + abs(y)) / z) / (z - s) >= 0.5 * BOX_SPAN_MARGIN:
                    span[:, 0] = 0
                    span[:, 1] = w
                    return
                us[q] = fx * x / z + cx
                vs[q] = fy * y / z + cy
                q += 1
    nu, nv = _dop_normals()
    sup = np.full(nd, -np.inf)
    for c in range(8):
        for d in range(nd):
            sup[d] = max(sup[d], nu[d] * us[c] + nv[d] * vs[c])
    for i in range(h):
        lo, hi = -np.inf, np.inf  # the columns u of row i with nu u + nv i <= support + margin in every direction
        for d in range(nd):
            rhs = sup[d] + BOX_SPAN_MARGIN - nv[d] * i
            if nu[d] > 0.0:
                hi = min(hi, rhs / nu[d])
            elif nu[d] < 0.0:
                lo = max(lo, rhs / nu[d])
            elif rhs < 0.0:
                lo, hi = np.inf, -np.inf
        if lo > hi:
            span[i, 0], span[i, 1] = 0, 0
        else:
            span[i, 0] = int(min(max(np.floor(lo), 0.0), float(w)))
            span[i, 1] = int(min(max(np.floor(hi) + 1.0, 0.0), float(w)))
