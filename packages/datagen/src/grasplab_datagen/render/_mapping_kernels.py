"""Compiled contact mapping that uses the image as its spatial index (numba; imported lazily by
:func:`grasplab_datagen.render.points.map_contacts`)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def map_by_pixels(points, pix, height, width, fx, fy, cx, cy, flat, pos, radius, point_grasp, seen):  # noqa: ANN001, ANN201, PLR0913  # pragma: no cover - compiled
    """Every (contact, point) pair within ``radius``, found through the pixels the points came from.

    A point back-projected from pixel ``(u, v)`` projects back onto it, and a point within ``r`` of
    a contact ``c`` (camera frame, ``c_z > r``) projects within ``fx r (1 + |c_x| / c_z) / (c_z - r)``
    px of ``c``'s projection in ``u`` (likewise in ``v``): only the sampled points of the pixels
    in that window (grown by 1 px against rounding) are measured. A contact with ``c_z <= r``
    is measured against every point.

    Args:
        points: (N, 3) f8 camera-frame points, back-projected from the flat pixel indices ``pix``
            (N,) (sorted; repeats allowed) of an (``height``, ``width``) image with intrinsics
            ``fx, fy, cx, cy``.
        flat: (C, 3) f8 contacts, camera frame; contact ``q`` belongs to grasp ``q // 2``.
        pos: (C,) bool, the contacts that may label points.
        radius: m; a pair counts when its squared distance is at most ``radius ** 2``.
        point_grasp: (N,) i4 out (-1 in): the grasp of the nearest labelling contact by squared
            distance (the lowest contact index among equally near ones).
        seen: (C,) bool out: a point lies within ``radius`` of the contact.
    """
    n = len(pix)
    first = np.full(height * width, -1, np.int32)
    for k in range(n - 1, -1, -1):
        first[pix[k]] = k
    best = np.full(n, np.inf)
    r2 = radius * radius
    for q in range(flat.shape[0]):
        qx, qy, qz = flat[q, 0], flat[q, 1], flat[q, 2]
        # the pair test below is written out twice on purpose: as a shared numba helper (inlined or
        # not) the kernel ran 1.5-2x slower in an A/B on the bench views
        if qz - radius <= 1e-9:  # at or behind the camera's plane: every point
            for k in range(n):
                dx, dy, dz = points[k, 0] - qx, points[k, 1] - qy, points[k, 2] - qz
                d2 = dx * dx + dy * dy + dz * dz
                if d2 <= r2:
                    seen[q] = True
                    if pos[q] and d2 < best[k]:
                        best[k] = d2
                        point_grasp[k] = q // 2
            continue
        du = fx * radius * (1.0 + abs(qx) / qz) / (qz - radius) + 1.0
        dv = fy * radius * (1.0 + abs(qy) / qz) / (qz - radius) + 1.0
        uc, vc = fx * qx / qz + cx, fy * qy / qz + cy
        j0, j1 = max(0, int(np.floor(uc - du))), min(width - 1, int(np.ceil(uc + du)))
        i0, i1 = max(0, int(np.floor(vc - dv))), min(height - 1, int(np.ceil(vc + dv)))
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                p = i * width + j
                k = first[p]
                if k < 0:
                    continue
                while k < n and pix[k] == p:
                    dx, dy, dz = points[k, 0] - qx, points[k, 1] - qy, points[k, 2] - qz
                    d2 = dx * dx + dy * dy + dz * dz
                    if d2 <= r2:
                        seen[q] = True
                        if pos[q] and d2 < best[k]:
                            best[k] = d2
                            point_grasp[k] = q // 2
                    k += 1
