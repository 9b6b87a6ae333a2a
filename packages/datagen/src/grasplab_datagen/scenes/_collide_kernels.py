"""Compiled broad and middle phase of :class:`~grasplab_datagen.scenes.collide.SceneCollider` (numba).

Nothing here decides a collision that fcl would not: a pose is called *colliding* when a gripper
vertex lies more than a guard band inside the solid support box, or when a gripper triangle and
an object triangle pass fcl's own triangle test (no separating axis among the two normals and
nine edge cross products) with every overlap wider than the guard band; a (pose, object) pair is
called *free* when every gripper part's box is separated from every leaf box of the object's
triangle tree, or every candidate triangle pair is separated by more than the guard band along
one of those axes. Whatever is too close to call goes to fcl (and so does the support check
of a gripper that reaches the support without a vertex inside it). Imported lazily (numba stays out of start-up).
"""

from __future__ import annotations

import numba
import numpy as np


def triangle_tree(vertices: np.ndarray, faces: np.ndarray, leaf: int = 8, with_order: bool = False) -> tuple[np.ndarray, ...]:
    """A binary tree of axis-aligned boxes over a mesh's triangles, object frame.

    Triangles are split at the median centroid along the longest axis of their centroids' box
    until at most ``leaf`` remain; every node's box bounds all vertices of its triangles.

    Returns:
        ``lo`` (T, 3), ``hi`` (T, 3), ``left`` (T,), ``right`` (T,) (-1 at a leaf), ``first``
        (T,), ``count`` (T,) (a leaf's triangles: ``tris[first:first + count]``), ``tris``
        (F, 3, 3) the triangles' corners in leaf order; root 0. With ``with_order``, also the
        (F,) face index of each triangle in leaf order.
    """
    v = np.asarray(vertices, np.float64)
    tri = v[np.asarray(faces, np.int64)].reshape(-1, 3, 3)  # (F, 3, 3)
    tlo, thi, cen = tri.min(1), tri.max(1), tri.mean(1)
    lo, hi, left, right, first, count, order = [], [], [], [], [], [], []

    def build(ids: np.ndarray) -> int:
        node = len(lo)
        lo.append(tlo[ids].min(0))
        hi.append(thi[ids].max(0))
        left.append(-1)
        right.append(-1)
        first.append(-1)
        count.append(0)
        if len(ids) > leaf:
            c = cen[ids]
            axis = int(np.argmax(c.max(0) - c.min(0)))
            srt = ids[np.argsort(c[:, axis], kind="stable")]
            half = len(srt) // 2
            left[node] = build(srt[:half])
            right[node] = build(srt[half:])
        else:
            first[node] = len(order)
            count[node] = len(ids)
            order.extend(ids.tolist())
        return node

    if len(tri):
        build(np.arange(len(tri)))
    else:  # no triangles: one empty box that nothing overlaps
        lo.append(np.full(3, np.inf))
        hi.append(np.full(3, -np.inf))
        left.append(-1)
        right.append(-1)
        first.append(0)
        count.append(0)
    order_a = np.array(order, np.int64)
    out = (np.array(lo), np.array(hi), np.array(left, np.int64), np.array(right, np.int64),
           np.array(first, np.int64), np.array(count, np.int64), tri[order_a].reshape(-1, 3, 3))
    return (*out, order_a) if with_order else out


@numba.njit(cache=True, nogil=True)
def _tri_tri(p, q, eps):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """fcl's triangle-triangle test (no separating axis among the two normals and the nine edge
    cross products), decided with a guard band: 0 separated by more than ``eps`` along one of the
    axes, 1 overlapping by more than ``eps`` along all of them, 2 too close to call."""
    unsure = False
    for a in range(11):
        if a == 0 or a == 1:
            t = p if a == 0 else q
            ux, uy, uz = t[1, 0] - t[0, 0], t[1, 1] - t[0, 1], t[1, 2] - t[0, 2]
            vx, vy, vz = t[2, 0] - t[0, 0], t[2, 1] - t[0, 1], t[2, 2] - t[0, 2]
        else:
            i, j = (a - 2) // 3, (a - 2) % 3
            ux, uy, uz = p[(i + 1) % 3, 0] - p[i, 0], p[(i + 1) % 3, 1] - p[i, 1], p[(i + 1) % 3, 2] - p[i, 2]
            vx, vy, vz = q[(j + 1) % 3, 0] - q[j, 0], q[(j + 1) % 3, 1] - q[j, 1], q[(j + 1) % 3, 2] - q[j, 2]
        lx, ly, lz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        n = np.sqrt(lx * lx + ly * ly + lz * lz)
        if n < 1e-12:  # (nearly) parallel: fcl's projection on it is rounding
            unsure = True
            continue
        pmin, pmax, qmin, qmax = np.inf, -np.inf, np.inf, -np.inf
        for k in range(3):
            d = p[k, 0] * lx + p[k, 1] * ly + p[k, 2] * lz
            pmin, pmax = min(pmin, d), max(pmax, d)
            d = q[k, 0] * lx + q[k, 1] * ly + q[k, 2] * lz
            qmin, qmax = min(qmin, d), max(qmax, d)
        gap = max(qmin - pmax, pmin - qmax)
        if gap > eps * n:
            return 0
        if gap > -eps * n:
            unsure = True
    return 2 if unsure else 1


@numba.njit(cache=True, nogil=True)
def _sat_axes(rot, e, eps, ax, ra):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """The 15 separating axes of an oriented box (axes ``rot`` columns, half extents ``e``) against
    axis-aligned boxes: ``ax`` (15, 3) the axes, ``ra`` (15,) the box's radius on each plus the
    guard band scaled to the axis length (inf for a degenerate axis, which never separates)."""
    for i in range(3):  # the axis-aligned boxes' axes
        ax[i, 0], ax[i, 1], ax[i, 2] = 0.0, 0.0, 0.0
        ax[i, i] = 1.0
        ra[i] = e[0] * abs(rot[i, 0]) + e[1] * abs(rot[i, 1]) + e[2] * abs(rot[i, 2]) + eps
    for j in range(3):  # the oriented box's axes
        ax[3 + j, 0], ax[3 + j, 1], ax[3 + j, 2] = rot[0, j], rot[1, j], rot[2, j]
        ra[3 + j] = e[j] + eps
    for j in range(3):  # cross products e_i x u_j
        ux, uy, uz = rot[0, j], rot[1, j], rot[2, j]
        for i in range(3):
            if i == 0:
                lx, ly, lz = 0.0, -uz, uy
            elif i == 1:
                lx, ly, lz = uz, 0.0, -ux
            else:
                lx, ly, lz = -uy, ux, 0.0
            k = 6 + 3 * j + i
            ax[k, 0], ax[k, 1], ax[k, 2] = lx, ly, lz
            n = np.sqrt(lx * lx + ly * ly + lz * lz)
            if n < 1e-9:
                ra[k] = np.inf
                continue
            ra[k] = (e[0] * abs(lx * rot[0, 0] + ly * rot[1, 0] + lz * rot[2, 0])
                     + e[1] * abs(lx * rot[0, 1] + ly * rot[1, 1] + lz * rot[2, 1])
                     + e[2] * abs(lx * rot[0, 2] + ly * rot[1, 2] + lz * rot[2, 2])) + eps * n


@numba.njit(cache=True, nogil=True)
def _sat_separated(c, blo, bhi, ax, ra):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """Whether the oriented box centred ``c`` (axes prepared by :func:`_sat_axes`) is separated
    from the axis-aligned box [blo, bhi] by more than the guard band along one of the axes."""
    b0, b1, b2 = 0.5 * (bhi[0] - blo[0]), 0.5 * (bhi[1] - blo[1]), 0.5 * (bhi[2] - blo[2])
    t0, t1, t2 = c[0] - 0.5 * (bhi[0] + blo[0]), c[1] - 0.5 * (bhi[1] + blo[1]), c[2] - 0.5 * (bhi[2] + blo[2])
    for k in range(15):
        lx, ly, lz = ax[k, 0], ax[k, 1], ax[k, 2]
        if abs(t0 * lx + t1 * ly + t2 * lz) > ra[k] + b0 * abs(lx) + b1 * abs(ly) + b2 * abs(lz):
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _hand_frame(gv, gf, group_f, eps, htris, hfbox, hgbox, hplane):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """The gripper's triangles ``htris`` (F, 3, 3), their boxes grown by ``eps`` ``hfbox`` (F, 2, 3), the
    boxes of their groups ``hgbox`` (G, 2, 3) and their planes ``hplane`` (F, 6): :func:`_tri_tri`'s first
    axis (the normal, unnormalised), its length, and the triangle's range on it; hand frame."""
    for f in range(gf.shape[0]):
        for k in range(3):
            for i in range(3):
                htris[f, k, i] = gv[gf[f, k], i]
        for i in range(3):
            hfbox[f, 0, i] = min(htris[f, 0, i], min(htris[f, 1, i], htris[f, 2, i])) - eps
            hfbox[f, 1, i] = max(htris[f, 0, i], max(htris[f, 1, i], htris[f, 2, i])) + eps
        p = htris[f]
        ux, uy, uz = p[1, 0] - p[0, 0], p[1, 1] - p[0, 1], p[1, 2] - p[0, 2]
        vx, vy, vz = p[2, 0] - p[0, 0], p[2, 1] - p[0, 1], p[2, 2] - p[0, 2]
        lx, ly, lz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        pmin, pmax = np.inf, -np.inf
        for k in range(3):
            d = p[k, 0] * lx + p[k, 1] * ly + p[k, 2] * lz
            pmin, pmax = min(pmin, d), max(pmax, d)
        hplane[f, 0], hplane[f, 1], hplane[f, 2] = lx, ly, lz
        hplane[f, 3] = np.sqrt(lx * lx + ly * ly + lz * lz)
        hplane[f, 4], hplane[f, 5] = pmin, pmax
    for g in range(group_f.shape[0] - 1):
        for i in range(3):
            hgbox[g, 0, i], hgbox[g, 1, i] = np.inf, -np.inf
            for f in range(group_f[g], group_f[g + 1]):
                hgbox[g, 0, i] = min(hgbox[g, 0, i], hfbox[f, 0, i])
                hgbox[g, 1, i] = max(hgbox[g, 1, i], hfbox[f, 1, i])


@numba.njit(cache=True, nogil=True)
def _pair_status(ofg, hfo, part_c, part_h, part_g, group_f, lo, hi, left, right, first, count, tris, root, eps,
                 stack, htris, hfbox, hgbox, hplane, lt, ltb, c, ax, ra):  # noqa: ANN001, ANN202  # pragma: no cover - compiled
    """0: the gripper in pose ``ofg`` (object from hand; ``hfo`` its inverse) is free of the object, 1: a
    gripper triangle intersects an object triangle (fcl's test, decided with the guard band), 2: fcl must decide.

    Each gripper part's box (oriented, in the object frame) descends the object's tree, after a test
    on the object frame's axes against the root box alone (the first three of its 15 axes). At a
    leaf box it overlaps, the leaf's triangles are moved into the hand frame, where the gripper's
    triangles, their boxes (grown by the guard band), their groups' boxes and their planes are
    fixed (:func:`_hand_frame`): the part's groups and triangles whose boxes overlap the leaf's are
    tested against the leaf's triangles, first on the gripper triangle's plane (the first axis of
    :func:`_tri_tri`), then with :func:`_tri_tri`.
    """
    rot = ofg[:3, :3]
    status = 0
    for p in range(part_c.shape[0]):
        for i in range(3):
            c[i] = (ofg[i, 0] * part_c[p, 0] + ofg[i, 1] * part_c[p, 1] + ofg[i, 2] * part_c[p, 2]) + ofg[i, 3]
        e = part_h[p]
        r0 = e[0] * abs(rot[0, 0]) + e[1] * abs(rot[0, 1]) + e[2] * abs(rot[0, 2]) + eps
        r1 = e[0] * abs(rot[1, 0]) + e[1] * abs(rot[1, 1]) + e[2] * abs(rot[1, 2]) + eps
        r2 = e[0] * abs(rot[2, 0]) + e[1] * abs(rot[2, 1]) + e[2] * abs(rot[2, 2]) + eps
        if (abs(c[0] - 0.5 * (hi[root, 0] + lo[root, 0])) > r0 + 0.5 * (hi[root, 0] - lo[root, 0])
                or abs(c[1] - 0.5 * (hi[root, 1] + lo[root, 1])) > r1 + 0.5 * (hi[root, 1] - lo[root, 1])
                or abs(c[2] - 0.5 * (hi[root, 2] + lo[root, 2])) > r2 + 0.5 * (hi[root, 2] - lo[root, 2])):
            continue
        _sat_axes(rot, e, eps, ax, ra)
        stack[0] = root
        top = 1
        while top > 0:
            top -= 1
            node = stack[top]
            if _sat_separated(c, lo[node], hi[node], ax, ra):
                continue
            if left[node] >= 0:
                stack[top] = left[node]
                stack[top + 1] = right[node]
                top += 2
                continue
            if count[node] < 0:  # a leaf without its triangles (no tree given): fcl decides
                status = 2
                continue
            # the leaf's triangles in the hand frame, their boxes and the leaf's box
            nt = count[node]
            b0x, b0y, b0z, b1x, b1y, b1z = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf
            for t in range(nt):
                tt = tris[first[node] + t]
                for k in range(3):
                    for i in range(3):
                        lt[t, k, i] = (hfo[i, 0] * tt[k, 0] + hfo[i, 1] * tt[k, 1] + hfo[i, 2] * tt[k, 2]) + hfo[i, 3]
                for i in range(3):
                    ltb[t, 0, i] = min(lt[t, 0, i], min(lt[t, 1, i], lt[t, 2, i]))
                    ltb[t, 1, i] = max(lt[t, 0, i], max(lt[t, 1, i], lt[t, 2, i]))
                b0x, b0y, b0z = min(b0x, ltb[t, 0, 0]), min(b0y, ltb[t, 0, 1]), min(b0z, ltb[t, 0, 2])
                b1x, b1y, b1z = max(b1x, ltb[t, 1, 0]), max(b1y, ltb[t, 1, 1]), max(b1z, ltb[t, 1, 2])
            for g in range(part_g[p], part_g[p + 1]):
                if (hgbox[g, 0, 0] > b1x or hgbox[g, 1, 0] < b0x or hgbox[g, 0, 1] > b1y or hgbox[g, 1, 1] < b0y
                        or hgbox[g, 0, 2] > b1z or hgbox[g, 1, 2] < b0z):
                    continue
                for f in range(group_f[g], group_f[g + 1]):
                    if (hfbox[f, 0, 0] > b1x or hfbox[f, 1, 0] < b0x or hfbox[f, 0, 1] > b1y or hfbox[f, 1, 1] < b0y
                            or hfbox[f, 0, 2] > b1z or hfbox[f, 1, 2] < b0z):
                        continue
                    lx, ly, lz, nl, pmin, pmax = (hplane[f, 0], hplane[f, 1], hplane[f, 2], hplane[f, 3], hplane[f, 4],
                                                  hplane[f, 5])
                    for t in range(nt):
                        if (ltb[t, 0, 0] > hfbox[f, 1, 0] or ltb[t, 1, 0] < hfbox[f, 0, 0]
                                or ltb[t, 0, 1] > hfbox[f, 1, 1] or ltb[t, 1, 1] < hfbox[f, 0, 1]
                                or ltb[t, 0, 2] > hfbox[f, 1, 2] or ltb[t, 1, 2] < hfbox[f, 0, 2]):
                            continue
                        q = lt[t]
                        if nl >= 1e-12:
                            qmin, qmax = np.inf, -np.inf
                            for k in range(3):
                                d = q[k, 0] * lx + q[k, 1] * ly + q[k, 2] * lz
                                qmin, qmax = min(qmin, d), max(qmax, d)
                            if max(qmin - pmax, pmin - qmax) > eps * nl:
                                continue
                        r = _tri_tri(htris[f], q, eps)
                        if r == 1:
                            return 1
                        if r == 2:
                            status = 2
    return status


@numba.njit(cache=True, nogil=True)
def scene_pass(poses, s_from_w, half, gv, gf, part_c, part_h, part_g, group_f, o_from_w, obox, lo, hi, left, right,
               first, count, tris, roots, skip, eps, hit, need_support, pair_i, pair_k):  # noqa: ANN001, ANN201  # pragma: no cover - compiled
    """Decide what can be decided without fcl; returns how many (pose, object) pairs fcl must check.

    Args:
        poses: (n, 4, 4) world from hand.  s_from_w: (4, 4) support from world.  half: (3,) support half extents.
        gv: (V, 3) gripper vertices, hand frame; gf: (F, 3) its triangles in groups, part by part
            (part ``p``: groups ``part_g[p]:part_g[p + 1]``; group ``g``: ``gf[group_f[g]:group_f[g + 1]]``).
            part_c, part_h: (P, 3) centres / half extents of the gripper parts' boxes, hand frame.
        o_from_w: (K, 4, 4) object from world.  obox: (K, 2, 3) object boxes, support frame.
        lo, hi, left, right, first, count, tris: all objects' trees (:func:`triangle_tree`),
            concatenated; ``roots`` (K,) each object's root.
        skip: (n,) object to leave out per pose (-1: none).
        hit: (n,) out, poses decided colliding (a vertex inside the support, or intersecting triangles).
        need_support: (n,) out, poses whose support check needs fcl.
        pair_i, pair_k: out, the pairs fcl must check, in pose order then object order.
    """
    n = poses.shape[0]
    n_obj = o_from_w.shape[0]
    stack = np.empty(256, np.int64)
    ax = np.empty((15, 3))
    ra = np.empty(15)
    cen = np.empty(3)
    q = np.empty((4, 4))
    ofg = np.empty((4, 4))
    hfo = np.empty((4, 4))
    blo = np.empty(3)
    bhi = np.empty(3)
    htris = np.empty((gf.shape[0], 3, 3))
    hfbox = np.empty((gf.shape[0], 2, 3))
    hgbox = np.empty((group_f.shape[0] - 1, 2, 3))
    hplane = np.empty((gf.shape[0], 6))
    _hand_frame(gv, gf, group_f, eps, htris, hfbox, hgbox, hplane)
    mc = 1  # the most triangles of a leaf
    for j in range(count.shape[0]):
        mc = max(mc, count[j])
    lt = np.empty((mc, 3, 3))
    ltb = np.empty((mc, 2, 3))
    m = 0
    for i in range(n):
        hit[i] = False
        need_support[i] = False
        for r in range(4):
            for c in range(4):
                q[r, c] = (s_from_w[r, 0] * poses[i, 0, c] + s_from_w[r, 1] * poses[i, 1, c]) + (
                    s_from_w[r, 2] * poses[i, 2, c] + s_from_w[r, 3] * poses[i, 3, c])
        # the gripper's box in the support frame, from its parts' boxes (conservative) ...
        for r in range(3):
            blo[r] = np.inf
            bhi[r] = -np.inf
            for p in range(part_c.shape[0]):
                c = q[r, 0] * part_c[p, 0] + q[r, 1] * part_c[p, 1] + q[r, 2] * part_c[p, 2] + q[r, 3]
                e = abs(q[r, 0]) * part_h[p, 0] + abs(q[r, 1]) * part_h[p, 1] + abs(q[r, 2]) * part_h[p, 2]
                blo[r] = min(blo[r], c - e)
                bhi[r] = max(bhi[r], c + e)
        near = True
        for r in range(3):
            if blo[r] > half[r] + eps or bhi[r] < -half[r] - eps:
                near = False
        if near:  # ... and from its vertices where that box reaches the support
            depth = np.inf
            for r in range(3):
                blo[r] = np.inf
                bhi[r] = -np.inf
            for v in range(gv.shape[0]):
                dmax = -np.inf
                for r in range(3):
                    x = q[r, 0] * gv[v, 0] + q[r, 1] * gv[v, 1] + q[r, 2] * gv[v, 2] + q[r, 3]
                    blo[r] = min(blo[r], x)
                    bhi[r] = max(bhi[r], x)
                    dmax = max(dmax, abs(x) - half[r])
                depth = min(depth, dmax)
                if depth < -eps:  # a vertex inside the support decides; the rest of the box is not needed
                    break
            if depth < -eps:
                hit[i] = True
                continue
            for r in range(3):
                if blo[r] > half[r] + eps or bhi[r] < -half[r] - eps:
                    near = False
            if near and depth < -eps:  # a gripper vertex inside the solid support
                hit[i] = True
                continue
            need_support[i] = near
        for k in range(n_obj):
            if k == skip[i]:
                continue
            overlap = True
            for r in range(3):
                if blo[r] > obox[k, 1, r] or bhi[r] < obox[k, 0, r]:
                    overlap = False
            if not overlap:
                continue
            for r in range(4):
                for c in range(4):
                    ofg[r, c] = (o_from_w[k, r, 0] * poses[i, 0, c] + o_from_w[k, r, 1] * poses[i, 1, c]) + (
                        o_from_w[k, r, 2] * poses[i, 2, c] + o_from_w[k, r, 3] * poses[i, 3, c])
            for r in range(3):  # hand from object
                for c in range(3):
                    hfo[r, c] = ofg[c, r]
                hfo[r, 3] = -(ofg[0, r] * ofg[0, 3] + ofg[1, r] * ofg[1, 3] + ofg[2, r] * ofg[2, 3])
            st = _pair_status(ofg, hfo, part_c, part_h, part_g, group_f, lo, hi, left, right, first, count, tris,
                              roots[k], eps, stack, htris, hfbox, hgbox, hplane, lt, ltb, cen, ax, ra)
            if st == 0:
                continue
            if st == 1:
                hit[i] = True
                break
            pair_i[m] = i
            pair_k[m] = k
            m += 1
    return m

