"""The real Panda collision mesh against a whole scene, fast: the hot path of scene generation.

Contact-GraspNet's generator asks trimesh ``min_distance_single`` per grasp, which rebuilds the
gripper's BVH on every call (~2.9 ms a grasp, anchors note cgn_acronym §5). Here:

1. **Compiled pass** (numba, :mod:`~grasplab_datagen.scenes._collide_kernels`), per pose: the
   hand's and fingers' boxes give the gripper's box in the support frame; where it reaches the
   support, a gripper vertex inside the (solid) support box is an exact "collides", otherwise
   fcl checks the support (box primitive). Each object whose box the gripper's box overlaps is
   then decided exactly where box tests and fcl's own triangle test can decide it: the three part
   boxes descend the object's triangle tree (built once per object); at leaf boxes they overlap,
   the part's triangles are tested against the leaf's with fcl's separating-axis test, every
   decision clear of a 1 um guard band.
2. **fcl** (python-fcl on BVHs built once per object and once for the gripper) decides only what
   is too close to call, stopping at the first hit of a grasp.

The decisions are fcl's: a test against the previous implementation (fcl on every pair the
box broad phase left) checks the same labels on whole scenes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.collision import bvh_model
from grasplab_core.grasps import invert_transform, transform_points


@dataclass
class CollisionStats:
    """Counters of one collider (for benchmarks and ``datagen inspect``)."""

    poses: int = 0
    support_fcl: int = 0
    object_fcl: int = 0
    seconds: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)


_EPS = 1e-6  # m: guard band of every decision taken without fcl
GRIPPER_GROUP = 16  # gripper triangles per group box


def box_corners(extents: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box centred at the origin."""
    h = np.asarray(extents, np.float64) / 2
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h


def _concat_trees(trees: list, vertices: list) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """All objects' triangle trees as one set of arrays (child and triangle indices shifted), and each root.

    An object without a tree gets one leaf: the box of its vertices, its triangles unknown (count
    -1), so a pair the part boxes cannot clear goes to fcl.
    """
    full = []
    for t, v in zip(trees, vertices, strict=True):
        if t is None:
            vv = np.asarray(v, np.float64)
            t = (vv.min(0)[None], vv.max(0)[None], np.array([-1]), np.array([-1]), np.array([0]), np.array([-1]),
                 np.zeros((0, 3, 3)))  # count -1: the leaf's triangles are unknown
        full.append(t)
    nodes = np.array([len(t[0]) for t in full], np.int64)
    tris = np.array([len(t[6]) for t in full], np.int64)
    roots = np.concatenate([[0], np.cumsum(nodes)[:-1]]).astype(np.int64)
    t0 = np.concatenate([[0], np.cumsum(tris)[:-1]]).astype(np.int64)
    if not full:
        z3, zi = np.zeros((0, 3)), np.zeros(0, np.int64)
        return (z3, z3, zi, zi, zi, zi, np.zeros((0, 3, 3))), roots
    cat = np.concatenate
    tree = (cat([t[0] for t in full]), cat([t[1] for t in full]),
            cat([np.where(t[2] >= 0, t[2] + r, -1) for t, r in zip(full, roots, strict=True)]).astype(np.int64),
            cat([np.where(t[3] >= 0, t[3] + r, -1) for t, r in zip(full, roots, strict=True)]).astype(np.int64),
            cat([t[4] + o for t, o in zip(full, t0, strict=True)]).astype(np.int64),
            cat([t[5] for t in full]).astype(np.int64), np.ascontiguousarray(cat([t[6] for t in full])))
    return tree, roots


@dataclass(frozen=True)
class _Gripper:
    """The Panda collision mesh at one opening, prepared for the compiled pass (read-only arrays, hand frame, m).

    Attributes:
        vertices: (V, 3) float64.  faces: (F, 3) int64, the parts' triangles in groups of at most
            :data:`GRIPPER_GROUP` (group ``g``: ``faces[group_f[g]:group_f[g + 1]]``), part by part
            (part ``p``: groups ``part_g[p]:part_g[p + 1]``).
        part_c, part_h: (P, 3) centres and half extents of the parts' boxes (hand, fingers).
        bvh: fcl's BVH of the whole mesh (geometry only, shared by every collider's own CollisionObject).
    """

    vertices: np.ndarray
    faces: np.ndarray
    group_f: np.ndarray
    part_g: np.ndarray
    part_c: np.ndarray
    part_h: np.ndarray
    bvh: object


@functools.lru_cache(maxsize=8)
def _gripper(opening: float) -> _Gripper:
    """The gripper's arrays of :class:`SceneCollider`, built once per process and opening."""
    from grasplab_datagen.scenes._collide_kernels import triangle_tree

    grip = G.collision_mesh(opening)
    parts = G.collision_parts(opening)  # hand, fingers: their boxes (hand frame) and triangles
    faces = np.asarray(grip.faces, np.int64)
    if len(faces) != sum(len(m.faces) for m in parts):
        raise AssertionError("the Panda collision mesh is not its parts concatenated")
    order, group_f, part_g, f0 = [], [0], [0], 0
    for m in parts:  # each part's triangles in small groups (the leaves of its own tree), each with a box
        own = faces[f0:f0 + len(m.faces)]
        _, _, left, _, first, count, _, leaf_order = triangle_tree(grip.vertices, own, leaf=GRIPPER_GROUP,
                                                                   with_order=True)
        base = len(order)
        order.extend((f0 + leaf_order).tolist())
        group_f.extend(base + int(first[j] + count[j]) for j in np.flatnonzero(left < 0))
        part_g.append(len(group_f) - 1)
        f0 += len(m.faces)
    out = _Gripper(vertices=np.asarray(grip.vertices, np.float64).copy(), faces=faces[np.array(order, np.int64)],
                   group_f=np.array(group_f, np.int64), part_g=np.array(part_g, np.int64),
                   part_c=np.array([np.mean(m.bounds, axis=0) for m in parts], np.float64),
                   part_h=np.array([np.ptp(m.bounds, axis=0) / 2 for m in parts], np.float64),
                   bvh=bvh_model(grip.vertices, grip.faces))
    for a in (out.vertices, out.faces, out.group_f, out.part_g, out.part_c, out.part_h):
        a.setflags(write=False)
    return out


class SceneCollider:
    """Boolean collision of Panda poses with a support box and placed meshes (python-fcl).

    Args:
        support_extents: (3,) support box extents, m.
        world_from_support: (4, 4) pose of the support box centre.
        meshes: per scene object ``(vertices (V, 3), fcl BVHModel, world_from_object (4, 4))``.
        opening: finger opening of the Panda model, m (the sampler's opening by default).
        support_clearance: lower the support by this much for the check (Contact-GraspNet lowers
            its table by 0.02 m "to permit slight grasp collisions"); 0 is strict.
    """

    def __init__(self, support_extents: np.ndarray, world_from_support: np.ndarray,
                 meshes: list[tuple[np.ndarray, object, np.ndarray]], opening: float = G.MAX_OPENING,
                 support_clearance: float = 0.0) -> None:
        import fcl

        self._fcl = fcl
        grip = _gripper(float(opening))
        self.grip_vertices = grip.vertices
        self._grip = fcl.CollisionObject(grip.bvh, fcl.Transform())
        self.world_from_support = np.array(world_from_support, np.float64)
        self.world_from_support[2, 3] -= support_clearance
        self.support_half = np.asarray(support_extents, np.float64) / 2
        self.support_from_world = invert_transform(self.world_from_support)
        t = self.world_from_support
        self._support = fcl.CollisionObject(fcl.Box(*np.asarray(support_extents, np.float64)),
                                            fcl.Transform(t[:3, :3], t[:3, 3]))
        self._objects, boxes, trees, o_from_w = [], [], [], []
        for mesh in meshes:
            v, bvh, pose = mesh[:3]
            self._objects.append(fcl.CollisionObject(bvh, fcl.Transform(pose[:3, :3], pose[:3, 3])))
            w = transform_points(self.support_from_world @ pose, v)  # boxes live in the support frame
            boxes.append(np.stack([w.min(0) - _EPS, w.max(0) + _EPS]))
            trees.append(mesh[3] if len(mesh) > 3 and mesh[3] is not None else None)
            o_from_w.append(invert_transform(np.asarray(pose, np.float64)))
        self.object_boxes = np.array(boxes).reshape(-1, 2, 3)
        self._o_from_w = np.array(o_from_w).reshape(-1, 4, 4)
        self._tree, self._roots = _concat_trees(trees, [m[0] for m in meshes])
        self._part_c, self._part_h = grip.part_c, grip.part_h
        self._grip_faces, self._group_f, self._part_g = grip.faces, grip.group_f, grip.part_g
        self._request = fcl.CollisionRequest()
        self.stats = CollisionStats()

    def _collide(self, other: object, pose: np.ndarray) -> bool:
        fcl = self._fcl
        self._grip.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
        return fcl.collide(self._grip, other, self._request, fcl.CollisionResult()) > 0

    def collides(self, world_from_grasp: np.ndarray, skip_object: np.ndarray | None = None) -> np.ndarray:
        """Whether each gripper pose collides with the scene.

        A compiled pass (:func:`~grasplab_datagen.scenes._collide_kernels.scene_pass`) decides what
        exact box tests can decide, with a 1 um guard band: a gripper vertex inside the support box
        collides; a pose whose vertices' box misses an object's box, or whose three part boxes are
        separated from every leaf box of the object's triangle tree, is free of it. fcl checks the
        rest (support first, then objects in order, stopping at a grasp's first hit).

        Args:
            world_from_grasp: (n, 4, 4) hand poses, world frame.
            skip_object: (n,) int, a scene object to leave out per pose (the grasped object, for
                grasps known to be free of it); -1 or None checks every object.

        Returns:
            (n,) bool.
        """
        import time

        from grasplab_datagen.scenes import _collide_kernels as K

        t0 = time.perf_counter()
        poses = np.ascontiguousarray(world_from_grasp, np.float64).reshape(-1, 4, 4)
        n = len(poses)
        skip = np.full(n, -1, np.int64) if skip_object is None else np.asarray(skip_object, np.int64)
        hit = np.zeros(n, dtype=bool)
        need_support = np.zeros(n, dtype=bool)
        cap = n * len(self._objects)
        pair_i, pair_k = np.empty(cap, np.int64), np.empty(cap, np.int64)
        m = K.scene_pass(poses, self.support_from_world, self.support_half, self.grip_vertices, self._grip_faces,
                         self._part_c, self._part_h, self._part_g, self._group_f, self._o_from_w,
                         self.object_boxes, *self._tree, self._roots, skip, _EPS, hit, need_support, pair_i, pair_k)
        for i in np.flatnonzero(need_support & ~hit).tolist():
            self.stats.support_fcl += 1
            hit[i] = self._collide(self._support, poses[i])
        for i, k in zip(pair_i[:m].tolist(), pair_k[:m].tolist(), strict=True):
            if not hit[i]:
                self.stats.object_fcl += 1
                hit[i] = self._collide(self._objects[k], poses[i])
        self.stats.poses += n
        self.stats.seconds += time.perf_counter() - t0
        return hit
