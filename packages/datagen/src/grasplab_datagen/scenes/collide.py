"""The real Panda collision mesh against a whole scene, fast: the hot path of scene generation.

Contact-GraspNet's generator asks trimesh ``min_distance_single`` per grasp, which rebuilds the
gripper's BVH on every call (~2.9 ms a grasp, anchors note cgn_acronym §5). Here:

1. **Broad phase, vectorised**: the gripper's vertices are moved by all poses at once (numpy);
   their axis-aligned boxes are compared with every scene object's box, giving the (grasp,
   object) pairs that can touch at all.
2. **Support, vectorised**: the support is a box, so a gripper vertex inside it is an exact
   "collides" and a gripper box clear of it an exact "free"; only the rest go to fcl (box
   primitive, no mesh).
3. **Narrow phase**: python-fcl on BVHs built once per object and once for the gripper, only
   for the surviving pairs, stopping at the first hit of a grasp.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.grasps import invert_transform, transform_points

from grasplab_datagen.grasps.sampling import _bvh


@dataclass
class CollisionStats:
    """Counters of one collider (for benchmarks and ``datagen inspect``)."""

    poses: int = 0
    support_fcl: int = 0
    object_fcl: int = 0
    seconds: float = 0.0
    extra: dict[str, float] = field(default_factory=dict)


_EPS = 1e-6  # m: guard band of the float32 broad phase


def box_corners(extents: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box centred at the origin."""
    h = np.asarray(extents, np.float64) / 2
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h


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
        grip = G.collision_mesh(opening)
        self.grip_vertices = np.asarray(grip.vertices, np.float64)
        self._gv32t = np.ascontiguousarray(self.grip_vertices.T, dtype=np.float32)  # (3, V)
        self._grip = fcl.CollisionObject(_bvh(grip.vertices, grip.faces), fcl.Transform())
        self.world_from_support = np.array(world_from_support, np.float64)
        self.world_from_support[2, 3] -= support_clearance
        self.support_half = np.asarray(support_extents, np.float64) / 2
        self.support_from_world = invert_transform(self.world_from_support)
        t = self.world_from_support
        self._support = fcl.CollisionObject(fcl.Box(*np.asarray(support_extents, np.float64)),
                                            fcl.Transform(t[:3, :3], t[:3, 3]))
        self._objects, boxes = [], []
        for v, bvh, pose in meshes:
            self._objects.append(fcl.CollisionObject(bvh, fcl.Transform(pose[:3, :3], pose[:3, 3])))
            w = transform_points(self.support_from_world @ pose, v)  # boxes live in the support frame
            boxes.append(np.stack([w.min(0) - _EPS, w.max(0) + _EPS]))
        self.object_boxes = np.array(boxes).reshape(-1, 2, 3)
        self.stats = CollisionStats()

    def _collide(self, other: object, pose: np.ndarray) -> bool:
        fcl = self._fcl
        self._grip.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
        return fcl.collide(self._grip, other, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    def collides(self, world_from_grasp: np.ndarray, skip_object: np.ndarray | None = None,
                 chunk: int = 2048) -> np.ndarray:
        """Whether each gripper pose collides with the scene.

        Args:
            world_from_grasp: (n, 4, 4) hand poses, world frame.
            skip_object: (n,) int, a scene object to leave out per pose (the grasped object, for
                grasps known to be free of it); -1 or None checks every object.
            chunk: poses moved at once in the broad phase (memory bound).

        Returns:
            (n,) bool.
        """
        import time

        t0 = time.perf_counter()
        poses = np.asarray(world_from_grasp, np.float64)
        n = len(poses)
        skip = np.full(n, -1) if skip_object is None else np.asarray(skip_object)
        out = np.zeros(n, dtype=bool)
        half = self.support_half
        for s in range(0, n, chunk):
            p = poses[s:s + chunk]
            # the broad phase runs in the support frame, in float32, with a 1 um guard band:
            # anything it cannot decide exactly goes to fcl
            q = (self.support_from_world @ p).astype(np.float32)
            local = q[:, :3, :3] @ self._gv32t + q[:, :3, 3:4]  # (m, 3, V): reductions run on rows
            lo, hi = local.min(axis=2), local.max(axis=2)
            near = np.all((lo <= half + _EPS) & (hi >= -half - _EPS), axis=1)
            hit = np.zeros(len(p), dtype=bool)
            ni = np.flatnonzero(near)
            if len(ni):
                # a gripper vertex inside the (solid) support box is a collision
                a = np.abs(local[ni]) - half.astype(np.float32)[:, None]
                depth = np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2]).min(axis=1)
                hit[ni] = depth < -_EPS
                for i in ni[depth >= -_EPS]:
                    self.stats.support_fcl += 1
                    hit[i] = self._collide(self._support, p[i])
            if len(self._objects):
                ob = self.object_boxes
                pair = np.all((lo[:, None] <= ob[None, :, 1]) & (hi[:, None] >= ob[None, :, 0]), axis=2)
                sk = skip[s:s + chunk]
                valid = sk >= 0
                pair[np.flatnonzero(valid), sk[valid]] = False
                pair[hit] = False
                for i in np.flatnonzero(pair.any(axis=1)):
                    for k in np.flatnonzero(pair[i]):
                        self.stats.object_fcl += 1
                        if self._collide(self._objects[k], p[i]):
                            hit[i] = True
                            break
            out[s:s + chunk] = hit
        self.stats.poses += n
        self.stats.seconds += time.perf_counter() - t0
        return out
