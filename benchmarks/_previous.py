"""The implementations issue 24 replaced, kept so that every benchmark times them in the same run.

Each is the previous code's semantics (and, where it matters for speed, its code): the
benchmarks report the current version against it and against the external reference, on the
same inputs, with the outputs compared. Not used by the packages.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any

import numpy as np

# --- PointNet++ ops (grasplab_models.ops.pointnet2 before the compiled kernels and the folded path) ----


def fps(xyz: Any, npoint: int) -> Any:
    """Farthest point sampling as a loop of tensor ops on (3, B, N) rows."""
    import torch

    b, n, _ = xyz.shape
    npoint = min(npoint, n)
    idx = torch.zeros(b, npoint, dtype=torch.long)
    dist = torch.full((b, n), float("inf"), dtype=xyz.dtype)
    far = torch.zeros(b, dtype=torch.long)
    ar = torch.arange(b)
    rows = xyz.permute(2, 0, 1).contiguous()
    for i in range(npoint):
        idx[:, i] = far
        c = xyz[ar, far]
        d = (rows[0] - c[:, 0:1]) ** 2
        d += (rows[1] - c[:, 1:2]) ** 2
        d += (rows[2] - c[:, 2:3]) ** 2
        torch.minimum(dist, d, out=dist)
        far = dist.argmax(-1)
    return idx


def ball_query(radius: float, nsample: int, xyz: Any, new_xyz: Any, chunk: int = 256) -> Any:
    """Ball query from ``cdist`` and a top-k of candidate indices, one radius at a time."""
    import torch

    b, n, _ = xyz.shape
    s = new_xyz.shape[1]
    out = torch.empty(b, s, nsample, dtype=torch.long)
    ar = torch.arange(n)
    k = min(nsample, n)
    for c0 in range(0, s, chunk):
        d2 = torch.cdist(new_xyz[:, c0:c0 + chunk], xyz) ** 2
        cand = torch.where(d2 < radius ** 2, ar, n)
        first = torch.topk(cand, k, dim=-1, largest=False, sorted=True).values
        if k < nsample:
            first = torch.cat([first, first.new_full((*first.shape[:-1], nsample - k), n)], -1)
        pad = torch.where(first[..., :1] < n, first[..., :1], torch.zeros_like(first[..., :1]))
        out[:, c0:c0 + chunk] = torch.where(first < n, first, pad)
    return out


@contextmanager
def previous_pointnet2():  # noqa: ANN201
    """Within the block, the PointNet++ modules run as before: tensor-op FPS and ball query, the
    conv-BN path at inference (no folding), for every model built on them."""
    from grasplab_models.contact import net as contact_net
    from grasplab_models.ops import pointnet2

    saved = (pointnet2.farthest_point_sample, pointnet2.ball_query_multi, pointnet2._fast_inference,
             contact_net.farthest_point_sample)
    pointnet2.farthest_point_sample = fps
    contact_net.farthest_point_sample = fps
    pointnet2.ball_query_multi = lambda radii, ns, xyz, c: [ball_query(r, k, xyz, c) for r, k in zip(radii, ns,
                                                                                                      strict=True)]
    pointnet2._fast_inference = lambda module: False
    try:
        yield
    finally:
        (pointnet2.farthest_point_sample, pointnet2.ball_query_multi, pointnet2._fast_inference,
         contact_net.farthest_point_sample) = saved


# --- the fast Collision-GraspNet check -----------------------------------------------------------


def classify_fast(model: Any, scene: np.ndarray, cam_from_grasp: np.ndarray, batch: int = 512) -> np.ndarray:
    """scipy cKDTree around the anchors, torch gather + batched matmul into the gripper frame, conv-BN MLP."""
    import torch
    from grasplab_models.collision.net import ANCHORS, anchor_points
    from scipy.spatial import cKDTree

    with torch.no_grad():
        s = torch.from_numpy(np.asarray(scene, np.float32))
        poses = torch.from_numpy(np.asarray(cam_from_grasp, np.float32))
        tree = cKDTree(np.asarray(scene, np.float32))
        per = min(max(1, model.cfg.k_neighbours // len(ANCHORS)), len(s))
        _, idx = tree.query(anchor_points(poses).numpy().reshape(-1, 3), k=per)
        idx = torch.from_numpy(np.asarray(idx, np.int64).reshape(len(poses), -1))
        out = []
        for i in range(0, len(poses), batch):
            p = poses[i:i + batch]
            local = (s[idx[i:i + batch]] - p[:, None, :3, 3]) @ p[:, :3, :3]
            f = model.point_mlp(local.transpose(1, 2) / 0.1).amax(-1)
            out.append(torch.sigmoid(model.head(f)[:, 0]))
        return torch.cat(out).numpy()


# --- MFCM ------------------------------------------------------------------------------------------


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """The mean point per voxel by np.unique over rows and np.add.at."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    origin = points.min(axis=0) - voxel / 2
    key = np.floor((points - origin) / voxel).astype(np.int64)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    out = np.zeros((len(counts), 3))
    np.add.at(out, inv.reshape(-1), points)
    return out / counts[:, None]


def mfcm_scores(points: np.ndarray, rows: np.ndarray, chunk: int = 256) -> np.ndarray:
    """graspnet-baseline's detector vectorised over chunks of grasps (the union of their neighbourhoods)."""
    from grasplab_models.collision.filters import MFCMConfig, _gripper_frame, _volume_masks, _volume_voxels
    from scipy.spatial import cKDTree

    cfg = MFCMConfig()
    scene = voxel_downsample(np.asarray(points, np.float64), cfg.voxel)
    out = np.zeros(len(rows))
    tree = cKDTree(scene)
    reach = np.sqrt((rows[:, 1] / 2 + cfg.finger_width) ** 2 + rows[:, 2] ** 2 / 4 +
                    np.maximum(np.abs(rows[:, 3]), np.abs(rows[:, 3] - cfg.finger_length - cfg.finger_width -
                                                          max(cfg.approach_dist, cfg.finger_width))) ** 2)
    vol = _volume_voxels(rows, cfg)
    for s in range(0, len(rows), chunk):
        r = rows[s:s + chunk]
        near = tree.query_ball_point(r[:, 13:16], reach[s:s + chunk] + 1e-9)
        idx = np.unique(np.concatenate([np.asarray(n, np.int64) for n in near]))
        if not len(idx):
            continue
        hit, _ = _volume_masks(_gripper_frame(r, scene[idx]), r, cfg)
        out[s:s + chunk] = hit.sum(axis=1) / (vol[s:s + chunk] + 1e-6)
    return out


# --- scene collisions -------------------------------------------------------------------------------


class SceneCollider:
    """Float32 gripper-vertex boxes in the support frame, python-fcl on every (pose, object) pair left."""

    def __init__(self, support_extents: np.ndarray, world_from_support: np.ndarray, meshes: list,
                 support_clearance: float = 0.0) -> None:
        import fcl
        from grasplab_core import gripper as G
        from grasplab_core.collision import bvh_model
        from grasplab_core.grasps import invert_transform, transform_points

        self.fcl = fcl
        grip = G.collision_mesh()
        self.gv32t = np.ascontiguousarray(np.asarray(grip.vertices).T, dtype=np.float32)
        self.grip = fcl.CollisionObject(bvh_model(grip.vertices, grip.faces), fcl.Transform())
        self.half = np.asarray(support_extents, np.float64) / 2
        t = np.array(world_from_support, np.float64)
        t[2, 3] -= support_clearance
        self.s_from_w = invert_transform(t)
        self.support = fcl.CollisionObject(fcl.Box(*np.asarray(support_extents, np.float64)),
                                           fcl.Transform(t[:3, :3], t[:3, 3]))
        self.objects, boxes = [], []
        for v, bvh, pose, *_ in meshes:
            self.objects.append(fcl.CollisionObject(bvh, fcl.Transform(pose[:3, :3], pose[:3, 3])))
            w = transform_points(self.s_from_w @ pose, v)
            boxes.append(np.stack([w.min(0) - 1e-6, w.max(0) + 1e-6]))
        self.boxes = np.array(boxes).reshape(-1, 2, 3)
        from grasplab_datagen.scenes.collide import CollisionStats

        self.stats = CollisionStats()

    def _collide(self, other: Any, pose: np.ndarray) -> bool:
        fcl = self.fcl
        self.stats.object_fcl += 1
        self.grip.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
        return fcl.collide(self.grip, other, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    def collides(self, poses: np.ndarray, skip_object: np.ndarray | None = None, chunk: int = 2048) -> np.ndarray:
        import time

        t0 = time.perf_counter()
        poses = np.asarray(poses, np.float64)
        skip_all = np.full(len(poses), -1) if skip_object is None else np.asarray(skip_object)
        out = np.zeros(len(poses), bool)
        for s0 in range(0, len(poses), chunk):
            p, skip = poses[s0:s0 + chunk], skip_all[s0:s0 + chunk]
            q = (self.s_from_w @ p).astype(np.float32)
            local = q[:, :3, :3] @ self.gv32t + q[:, :3, 3:4]
            lo, hi = local.min(axis=2), local.max(axis=2)
            near = np.all((lo <= self.half + 1e-6) & (hi >= -self.half - 1e-6), axis=1)
            hit = np.zeros(len(p), bool)
            ni = np.flatnonzero(near)
            if len(ni):
                a = np.abs(local[ni]) - self.half.astype(np.float32)[:, None]
                depth = np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2]).min(axis=1)
                hit[ni] = depth < -1e-6
                for i in ni[depth >= -1e-6]:
                    hit[i] = self._collide(self.support, p[i])
            if len(self.objects):
                pair = np.all((lo[:, None] <= self.boxes[None, :, 1]) & (hi[:, None] >= self.boxes[None, :, 0]), axis=2)
                valid = skip >= 0
                pair[np.flatnonzero(valid), skip[valid]] = False
                pair[hit] = False
                for i in np.flatnonzero(pair.any(axis=1)):
                    for k in np.flatnonzero(pair[i]):
                        if self._collide(self.objects[k], p[i]):
                            hit[i] = True
                            break
            out[s0:s0 + chunk] = hit
        self.stats.poses += len(poses)
        self.stats.seconds += time.perf_counter() - t0
        return out


@contextmanager
def previous_scene_collider():  # noqa: ANN201
    """Within the block, scene labelling uses the previous collider."""
    from grasplab_datagen.scenes import label

    saved = label.SceneCollider
    label.SceneCollider = lambda ext, wfs, meshes, support_clearance=0.0: SceneCollider(ext, wfs, meshes,
                                                                                     support_clearance)
    try:
        yield
    finally:
        label.SceneCollider = saved


class FirstCompiledCollider:
    """The first compiled collider (commit 48555fe): the gripper's arrays, BVH and part trees built for
    every collider (once per scene), :mod:`_previous_collide_kernels`' pass (the whole gripper moved into
    the object frame at a pair's first leaf, every vertex of a gripper near the support tested)."""

    def __init__(self, support_extents: np.ndarray, world_from_support: np.ndarray, meshes: list,
                 support_clearance: float = 0.0) -> None:
        import fcl
        from grasplab_datagen.scenes import collide

        self._cur = collide.SceneCollider(support_extents, world_from_support, meshes,
                                          support_clearance=support_clearance)
        grip = collide._gripper.__wrapped__(float(collide.G.MAX_OPENING))  # built per collider, as it was
        self._cur._grip = fcl.CollisionObject(grip.bvh, fcl.Transform())
        self.grip = grip
        self.stats = self._cur.stats

    def collides(self, world_from_grasp: np.ndarray, skip_object: np.ndarray | None = None) -> np.ndarray:
        import time

        import _previous_collide_kernels as K
        from grasplab_datagen.scenes.collide import _EPS

        c, g = self._cur, self.grip
        t0 = time.perf_counter()
        poses = np.ascontiguousarray(world_from_grasp, np.float64).reshape(-1, 4, 4)
        n = len(poses)
        skip = np.full(n, -1, np.int64) if skip_object is None else np.asarray(skip_object, np.int64)
        hit = np.zeros(n, dtype=bool)
        need_support = np.zeros(n, dtype=bool)
        cap = n * len(c._objects)
        pair_i, pair_k = np.empty(cap, np.int64), np.empty(cap, np.int64)
        m = K.scene_pass(poses, c.support_from_world, c.support_half, g.vertices, g.faces, g.part_c, g.part_h,
                         g.part_g, g.group_f, c._o_from_w, c.object_boxes, *c._tree, c._roots, skip, _EPS, hit,
                         need_support, pair_i, pair_k)
        for i in np.flatnonzero(need_support & ~hit).tolist():
            c.stats.support_fcl += 1
            hit[i] = c._collide(c._support, poses[i])
        for i, k in zip(pair_i[:m].tolist(), pair_k[:m].tolist(), strict=True):
            if not hit[i]:
                c.stats.object_fcl += 1
                hit[i] = c._collide(c._objects[k], poses[i])
        c.stats.poses += n
        c.stats.seconds += time.perf_counter() - t0
        return hit


def perturb_until_colliding(poses, order, wanted, collider, rng, cfg):  # noqa: ANN001, ANN201
    """The COL perturbation loop before it was vectorised: one Python iteration per active source and round."""
    from grasplab_datagen.scenes.label import perturbations

    found_src: list[int] = []
    found_m: list[np.ndarray] = []
    tries = np.zeros(len(order), np.int64)
    active: list[int] = []
    ptr = 0
    checks = 0
    while len(found_src) < wanted:
        need = wanted - len(found_src)
        want_active = int(np.ceil(need * 1.25)) + 4
        while len(active) < want_active and ptr < len(order):
            active.append(ptr)
            ptr += 1
        if not active:
            break
        act = np.array(active)
        base = poses[order[act]]
        motion = perturbations(base, rng, cfg)
        hit = collider.collides(motion @ base)
        checks += len(act)
        tries[act] += 1
        keep = []
        for j, a in enumerate(act):
            if hit[j] and len(found_src) < wanted:
                found_src.append(int(order[a]))
                found_m.append(motion[j])
            elif not hit[j] and tries[a] < cfg.tries:
                keep.append(int(a))
        active = keep
    return np.array(found_src, np.int64), np.array(found_m).reshape(-1, 4, 4), checks


@contextmanager
def first_compiled_pass():  # noqa: ANN201
    """Within the block, scene labelling is as at commit 48555fe: :class:`FirstCompiledCollider` and the
    per-source perturbation loop."""
    from grasplab_datagen.scenes import label

    saved = label.SceneCollider, label._perturb_until_colliding
    label.SceneCollider = FirstCompiledCollider
    label._perturb_until_colliding = perturb_until_colliding
    try:
        yield
    finally:
        label.SceneCollider, label._perturb_until_colliding = saved


# --- rendering ---------------------------------------------------------------------------------------


@contextmanager
def previous_raycaster():  # noqa: ANN201
    """Within the block, every view is cast against every mesh (support included) in the image
    window of all meshes' boxes, as before the analytic support."""
    from grasplab_datagen.render import raycast

    init = raycast.SceneRaycaster.__init__

    def old_init(self, *a, **k) -> None:  # noqa: ANN001, ANN002, ANN003
        init(self, *a, **k)
        self._box = None

    raycast.SceneRaycaster.__init__ = old_init
    try:
        yield
    finally:
        raycast.SceneRaycaster.__init__ = init


# --- the renderer's object mask before the 16-sided silhouettes: projections of each object's two boxes ---

SILHOUETTE_MARGIN = 1.5


def _oriented_box(vertices: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box holding every vertex (V, 3), on the vertices' principal axes (float64,
    grown by 1 um against rounding)."""
    v = np.asarray(vertices, np.float64)
    c = v.mean(0)
    _, axes = np.linalg.eigh(np.cov((v - c).T) if len(v) > 1 else np.eye(3))
    p = (v - c) @ axes
    lo, hi = p.min(0) - 1e-6, p.max(0) + 1e-6
    s = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], np.float64)
    return c + (lo + s * (hi - lo)) @ axes.T


def _silhouette_lines(K: Any, world_from_cam: np.ndarray, boxes: tuple[np.ndarray, ...]) -> np.ndarray | None:
    """(L, 3) half-planes ``a u + b v + c >= 0`` in pixel coordinates whose intersection holds the
    projection of everything inside each of ``boxes`` ((8, 3) world-frame corners each; each box's
    projection is the convex hull of its projected corners), each grown by :data:`SILHOUETTE_MARGIN`;
    None when a corner is not in front of the camera."""
    R, t = world_from_cam[:3, :3], world_from_cam[:3, 3]
    out = []
    for corners in boxes:
        c = (np.asarray(corners, np.float64) - t) @ R  # camera frame
        if (c[:, 2] <= 1e-6).any():
            return None
        uv = np.stack([K.fx * c[:, 0] / c[:, 2] + K.cx, K.fy * c[:, 1] / c[:, 2] + K.cy], 1)
        hull = _convex_hull_2d(uv)
        if len(hull) < 3:
            return None
        a, b = hull, np.roll(hull, -1, 0)  # counter-clockwise edges a -> b: inside on the left
        e = b - a
        n = np.stack([-e[:, 1], e[:, 0]], 1)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        out.append(np.concatenate([n, (SILHOUETTE_MARGIN - (n * a).sum(1))[:, None]], 1))
    return np.concatenate(out)


def _convex_hull_2d(p: np.ndarray) -> np.ndarray:
    """(H, 2) the convex hull of 2-D points ``p`` (n, 2), counter-clockwise (monotone chain)."""
    pts = sorted(map(tuple, np.asarray(p, np.float64).tolist()))

    def half(seq: list) -> list:
        h: list = []
        for q in seq:
            while len(h) >= 2 and ((h[-1][0] - h[-2][0]) * (q[1] - h[-2][1])
                                   - (h[-1][1] - h[-2][1]) * (q[0] - h[-2][0])) <= 0:
                h.pop()
            h.append(q)
        return h

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1], np.float64).reshape(-1, 2)



_MARK_INSIDE: list = []


def _mark_inside_kernel():  # noqa: ANN202
    """The compiled half-plane fill of the previous mask (compiled once per process)."""
    if _MARK_INSIDE:
        return _MARK_INSIDE[0]
    import numba

    @numba.njit(cache=True, nogil=True)
    def mark_inside(cast, r0, r1, c0, c1, lines):  # noqa: ANN001, ANN202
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

    _MARK_INSIDE.append(mark_inside)
    return mark_inside


def box_object_pixels(self: Any, K: Any, world_from_cam: np.ndarray, out: np.ndarray, windows_only: bool = False) -> np.ndarray:
    """``SceneRaycaster.object_pixels`` of commit fa82e0e: per object, the pixels of its box window inside
    the projections of its world-axis box and its principal-axes box (grown by 1.5 px); with
    ``windows_only`` the whole box window (commit 1bdd361)."""
    mark_inside = _mark_inside_kernel()
    for c, v in zip(self._obj_corners.reshape(-1, 8, 3), [v for v in self._verts[1:] if len(v)], strict=True):
        rows, cols = self.image_window(K, world_from_cam, c)
        lines = None if windows_only else _silhouette_lines(K, world_from_cam, (c, _oriented_box(v)))
        if lines is None:
            out[rows, cols] = True
        else:
            mark_inside(out, rows.start, rows.stop, cols.start, cols.stop, lines)
    return out


@contextmanager
def previous_and_box_projections(tasks: int = 6):  # noqa: ANN201
    """:func:`previous_raycaster` (no analytic support) with the contact mapping and the store writes of
    commit fa82e0e (two KD-trees; :func:`store_writes_of_fa82e0e` of ``tasks`` render tasks)."""
    with previous_raycaster(), two_tree_mapping(), store_writes_of_fa82e0e(tasks):
        yield


def _append_of_fa82e0e(self: Any, group: str, **arrays: Any) -> None:
    """``RegionWriter.append`` of commit fa82e0e: zarr's default zstd (level 3), codec batch and fill-value scan."""
    from grasplab_core import store
    from grasplab_core.integrity import with_checksum
    from grasplab_core.spec import GROUPS, chunk_rows

    coerced, _ = store._prepare_rows(group, arrays, self.dims)
    gspec = GROUPS[group]
    zg = self.root[group]
    fresh = group not in self._appended
    self._appended.add(group)
    for name, arr in coerced.items():
        spec = gspec.by_name[name]
        if fresh and name in zg:
            del zg[name]
        if name not in zg:
            zg.create_array(name, shape=(0, *arr.shape[1:]), dtype=spec.np_dtype,
                            chunks=(chunk_rows(group, name), *arr.shape[1:]), compressors=with_checksum(),
                            attributes={"unit": spec.unit, "frame": spec.frame, "doc": spec.doc})
        zg[name].append(arr, axis=0)


@contextmanager
def store_writes_of_fa82e0e(tasks: int):  # noqa: ANN201
    """Within the block, the views store is written as at commit fa82e0e: zarr's default codec batch of
    one chunk in ``RegionWriter.write``, and the view grasps appended with that commit's ``append``
    once per render task (emulated: the render's appends split into ``tasks`` equal ones; its tasks
    are of equal size but for the last)."""
    from grasplab_core import store

    saved_batch, saved_append = store.CODEC_BATCH_CHUNKS, store.RegionWriter.append

    def per_task(self, group, **arrays):  # noqa: ANN001, ANN003, ANN202
        n = len(next(iter(arrays.values())))
        for rows in np.array_split(np.arange(n), tasks):
            _append_of_fa82e0e(self, group, **{k: a[rows[0]:rows[-1] + 1] if len(rows) else a[:0]
                                               for k, a in arrays.items()})

    store.CODEC_BATCH_CHUNKS, store.RegionWriter.append = 1, per_task
    try:
        yield
    finally:
        store.CODEC_BATCH_CHUNKS, store.RegionWriter.append = saved_batch, saved_append


@contextmanager
def two_tree_mapping():  # noqa: ANN201
    """Within the block, rendering maps contacts with two KD-trees (commit fa82e0e), not through the image."""
    from grasplab_datagen.render import points

    saved = points.map_contacts

    def trees(pts, contacts, radius=0.005, positive=None, pixels=None, K=None):  # noqa: ANN001, ANN202, ARG001
        return saved(pts, contacts, radius, positive)

    points.map_contacts = trees
    try:
        yield
    finally:
        points.map_contacts = saved


@contextmanager
def box_projections(windows_only: bool = False, tasks: int = 6):  # noqa: ANN201
    """Within the block, the renderer of commit fa82e0e: it casts the pixels inside the projections of
    each object's boxes (with ``windows_only`` every pixel of each object's box window, commit 1bdd361)
    instead of those inside its 16-sided silhouette polygon, maps contacts with two KD-trees, and writes
    the store as it did (:func:`store_writes_of_fa82e0e`, ``tasks`` render tasks)."""
    from grasplab_datagen.render import raycast

    saved = raycast.SceneRaycaster.object_pixels
    raycast.SceneRaycaster.object_pixels = lambda self, K, wfc, out: box_object_pixels(self, K, wfc, out, windows_only)
    try:
        with two_tree_mapping(), store_writes_of_fa82e0e(tasks):
            yield
    finally:
        raycast.SceneRaycaster.object_pixels = saved


@contextmanager
def renderer_of_6d92a8a():  # noqa: ANN201
    """Within the block, rendering as at commit 6d92a8a: its support kernel
    (``_previous_raycast_kernels.box_depth``: every pixel visited, the hits marked in a mask the
    renderer turned into labels) and its pixel sampling (the picks sorted)."""
    import _previous_raycast_kernels
    from grasplab_datagen.render import _raycast_kernels, points

    def box_depth(fx, fy, cx, cy, m, o, half, diag, margin, depth, seg, label, cast):  # noqa: ANN001, ANN202
        hit = np.zeros(depth.shape, bool)
        _previous_raycast_kernels.box_depth(fx, fy, cx, cy, m, o, half, diag, margin, depth, hit, cast)
        seg[:] = np.where(hit, label, seg).astype(np.int16)

    def sample_pixels(depth: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        valid = np.flatnonzero(depth.reshape(-1) > 0)
        if len(valid) == 0:
            raise ValueError("the view sees nothing (no valid depth)")
        return np.sort(valid[rng.choice(len(valid), size=n, replace=len(valid) < n)])

    saved = _raycast_kernels.box_depth, points.sample_pixels
    _raycast_kernels.box_depth, points.sample_pixels = box_depth, sample_pixels
    try:
        yield
    finally:
        _raycast_kernels.box_depth, points.sample_pixels = saved
