"""Compose a cluttered scene: objects dropped on a support box in stable poses (thesis §4.1.2.5).

World frame: z up, the support's top face is the plane z = 0 centred at the origin, so
``world_from_support`` is a translation by ``-extents_z / 2``.

Each object is placed by ACRONYM's rule: a stable pose drawn by its probability, a uniform yaw,
an xy position uniform over the positions that keep the object's footprint inside the support
top shrunk by ``margin``, lifted ``gap`` above the top; a placement that intersects an object
already placed (python-fcl on the meshes, after an axis-aligned box test) is retried up to
``max_tries`` times, then the object is given up and the next one drawn.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from grasplab_core.grasps import transform_points

from grasplab_datagen.scenes.assets import ObjectAssets


def support_pose(extents: np.ndarray) -> np.ndarray:
    """(4, 4) ``world_from_support``: the support box's top face is the plane z = 0."""
    t = np.eye(4)
    t[2, 3] = -float(extents[2]) / 2
    return t


def yaw_matrix(yaw: float) -> np.ndarray:
    """(4, 4) rotation about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    return t


@dataclass
class Composition:
    """Objects placed in one scene.

    Attributes:
        assets: the placed objects, in placement order.
        world_from_object: (K, 4, 4) their poses.
        stable_pose: (K,) index of the stable pose each rests in.
        tries: placement attempts in total.
        given_up: objects drawn but not placed (no collision-free spot within ``max_tries``).
    """

    assets: list[ObjectAssets]
    world_from_object: np.ndarray
    stable_pose: np.ndarray
    tries: int
    given_up: int


def compose_scene(pool: Sequence[ObjectAssets], n_objects: int, support_extents: np.ndarray,
                  rng: np.random.Generator, gap: float = 0.002, margin: float = 0.02,
                  max_tries: int = 100, min_grasps: int = 1) -> Composition:
    """Place up to ``n_objects`` distinct objects of ``pool`` on the support.

    Args:
        pool: candidate objects (drawn without replacement in a random order; a lazy sequence
            works: only the objects drawn are accessed).
        n_objects: objects wanted.
        support_extents: (3,) support box extents, m.
        rng: the scene's generator.
        gap: height of each object's lowest point above the support top, m.
        margin: keep footprints this far inside the support top's edges, m.
        max_tries: placement attempts per object.
        min_grasps: objects with fewer usable grasps are passed over.

    Returns:
        the :class:`Composition` (fewer objects than asked when the pool or the room ran out).
    """
    import fcl

    half = np.asarray(support_extents, np.float64)[:2] / 2 - margin
    placed: list[ObjectAssets] = []
    poses, boxes, stable, fobjs = [], [], [], []
    tries = given_up = 0
    req = fcl.CollisionRequest()
    for idx in rng.permutation(len(pool)):
        if len(placed) >= n_objects:
            break
        a = pool[int(idx)]
        if len(a.object_grasp) < min_grasps:
            continue
        ok = False
        for _ in range(max_tries):
            tries += 1
            k = int(rng.choice(len(a.stable_probs), p=a.stable_probs))
            rot = yaw_matrix(rng.uniform(0, 2 * np.pi)) @ a.stable_poses[k]
            v = transform_points(rot, a.vertices)
            lo, hi = v.min(0), v.max(0)
            x_lo, x_hi = -half[0] - lo[0], half[0] - hi[0]
            y_lo, y_hi = -half[1] - lo[1], half[1] - hi[1]
            if x_lo > x_hi or y_lo > y_hi:
                continue  # this pose does not fit on the support
            t = np.array([rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi), gap - lo[2]])
            pose = rot.copy()
            pose[:3, 3] += t
            box = np.stack([lo + t, hi + t])
            fo = fcl.CollisionObject(a.bvh, fcl.Transform(pose[:3, :3], pose[:3, 3]))
            clash = False
            for b, other in zip(boxes, fobjs, strict=True):
                if np.all(box[0] <= b[1]) and np.all(box[1] >= b[0]) and \
                        fcl.collide(fo, other, req, fcl.CollisionResult()) > 0:
                    clash = True
                    break
            if clash:
                continue
            placed.append(a)
            poses.append(pose)
            boxes.append(box)
            stable.append(k)
            fobjs.append(fo)
            ok = True
            break
        given_up += not ok
    return Composition(placed, np.array(poses).reshape(-1, 4, 4), np.array(stable, np.int64), tries, given_up)
