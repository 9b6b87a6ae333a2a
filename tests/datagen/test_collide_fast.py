"""The compiled scene collider gives the previous implementation's decisions on every pose.

The previous :class:`SceneCollider` (float32 box broad phase, fcl on every (pose, object) pair
it left) is kept here as the reference. The new one decides most pairs itself (box tests and
fcl's triangle test clear of a 1 um guard band), so the comparison is run on poses that make it
use every path: far, grazing, straddling and penetrating grasps, in a scene of meshes with
triangle trees, and on whole composed COL scenes.
"""

from __future__ import annotations

import numpy as np
import trimesh
from grasplab_core import gripper as G
from grasplab_core.collision import bvh_model
from grasplab_core.grasps import invert_transform, transform_points
from grasplab_core.sampling import random_rotations
from grasplab_datagen.scenes._collide_kernels import triangle_tree
from grasplab_datagen.scenes.build import ScenesConfig, eligible_objects, make_scene
from grasplab_datagen.scenes.collide import SceneCollider
from grasplab_datagen.scenes.compose import support_pose
from grasplab_datagen.scenes.label import PerturbConfig, candidate_grasps, perturbations

EXT = np.array([0.6, 0.6, 0.6])


class _PreviousSceneCollider:
    """The replaced collider: float32 vertex boxes in the support frame, fcl on every pair left."""

    def __init__(self, support_extents, world_from_support, meshes) -> None:  # noqa: ANN001
        import fcl

        self.fcl = fcl
        grip = G.collision_mesh()
        self.gv32t = np.ascontiguousarray(np.asarray(grip.vertices).T, dtype=np.float32)
        self.grip = fcl.CollisionObject(bvh_model(grip.vertices, grip.faces), fcl.Transform())
        self.half = np.asarray(support_extents, np.float64) / 2
        self.s_from_w = invert_transform(np.asarray(world_from_support, np.float64))
        t = np.asarray(world_from_support, np.float64)
        self.support = fcl.CollisionObject(fcl.Box(*np.asarray(support_extents, np.float64)),
                                           fcl.Transform(t[:3, :3], t[:3, 3]))
        self.objects, boxes = [], []
        for v, bvh, pose, *_ in meshes:
            self.objects.append(fcl.CollisionObject(bvh, fcl.Transform(pose[:3, :3], pose[:3, 3])))
            w = transform_points(self.s_from_w @ pose, v)
            boxes.append(np.stack([w.min(0) - 1e-6, w.max(0) + 1e-6]))
        self.boxes = np.array(boxes).reshape(-1, 2, 3)

    def _collide(self, other, pose) -> bool:  # noqa: ANN001
        fcl = self.fcl
        self.grip.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
        return fcl.collide(self.grip, other, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    def collides(self, poses: np.ndarray, skip: np.ndarray | None = None) -> np.ndarray:
        skip = np.full(len(poses), -1) if skip is None else skip
        q = (self.s_from_w @ poses).astype(np.float32)
        local = q[:, :3, :3] @ self.gv32t + q[:, :3, 3:4]
        lo, hi = local.min(axis=2), local.max(axis=2)
        near = np.all((lo <= self.half + 1e-6) & (hi >= -self.half - 1e-6), axis=1)
        hit = np.zeros(len(poses), bool)
        for i in np.flatnonzero(near):
            depth = (np.abs(local[i]) - self.half.astype(np.float32)[:, None]).max(0).min()
            hit[i] = depth < -1e-6 or self._collide(self.support, poses[i])
        pair = np.all((lo[:, None] <= self.boxes[None, :, 1]) & (hi[:, None] >= self.boxes[None, :, 0]), axis=2)
        valid = skip >= 0
        pair[np.flatnonzero(valid), skip[valid]] = False
        pair[hit] = False
        for i in np.flatnonzero(pair.any(axis=1)):
            hit[i] = any(self._collide(self.objects[k], poses[i]) for k in np.flatnonzero(pair[i]))
        return hit


def _clutter():
    """A box, a sphere, a thin wall and a cylinder on the support, all but the sphere with their triangle trees."""
    parts = [(trimesh.creation.box([0.04, 0.04, 0.04]), [0.0, 0.0, 0.021]),
             (trimesh.creation.icosphere(3, 0.03), [0.07, 0.05, 0.031]),
             (trimesh.creation.box([0.01, 0.3, 0.2]), [0.065, -0.02, 0.101]),
             (trimesh.creation.cylinder(0.02, 0.1, sections=24), [-0.06, 0.0, 0.051])]
    meshes = []
    for m, t in parts:
        pose = np.eye(4)
        pose[:3, 3] = t
        meshes.append((np.asarray(m.vertices), bvh_model(m.vertices, m.faces), pose, triangle_tree(m.vertices, m.faces)))
    meshes[1] = meshes[1][:3]  # one object without a tree: fcl decides what its box cannot
    return meshes


def test_compiled_collider_matches_the_previous_one_on_every_kind_of_pose(rng):
    meshes = _clutter()
    wfs = support_pose(EXT)
    new, old = SceneCollider(EXT, wfs, meshes), _PreviousSceneCollider(EXT, wfs, meshes)
    poses = np.tile(np.eye(4), (4000, 1, 1))
    poses[:, :3, :3] = random_rotations(4000, np.pi, rng)
    poses[:, :3, 3] = rng.uniform([-0.15, -0.15, -0.05], [0.15, 0.15, 0.25], size=(4000, 3))
    motion = perturbations(poses, rng, PerturbConfig(max_angle=0.05, max_translation=0.004))
    poses = np.concatenate([poses, motion @ poses])  # near-duplicates: grazing contacts on both sides
    skip = rng.integers(-1, len(meshes), len(poses))
    got, want = new.collides(poses, skip_object=skip), old.collides(poses, skip)
    assert 0.2 < want.mean() < 0.9
    np.testing.assert_array_equal(got, want)
    assert new.stats.object_fcl < 0.3 * old_object_pairs(old, poses, skip)  # fcl is left the close calls only


def old_object_pairs(old: _PreviousSceneCollider, poses: np.ndarray, skip: np.ndarray) -> int:
    """How many (pose, object) pairs the previous broad phase handed to fcl at most."""
    q = (old.s_from_w @ poses).astype(np.float32)
    local = q[:, :3, :3] @ old.gv32t + q[:, :3, 3:4]
    lo, hi = local.min(axis=2), local.max(axis=2)
    pair = np.all((lo[:, None] <= old.boxes[None, :, 1]) & (hi[:, None] >= old.boxes[None, :, 0]), axis=2)
    pair[np.flatnonzero(skip >= 0), skip[skip >= 0]] = False
    return int(pair.sum())


def test_compiled_collider_matches_the_previous_one_on_composed_scenes(lib_and_grasps, rng):
    lib, grasps = lib_and_grasps
    cfg = ScenesConfig(library=str(lib), grasps=str(grasps), scenes=3, min_objects=4, max_objects=6, seed=5,
                       variant="col")
    names = eligible_objects(cfg)
    import grasplab_datagen.scenes.label as label

    seen = []
    real = label.label_scene

    def spy(comp, ext, wfs, *a, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
        seen.append((comp, ext, wfs))
        return real(comp, ext, wfs, *a, **k)

    label.label_scene = spy
    try:
        for k in range(3):
            make_scene(cfg, names, k)
    finally:
        label.label_scene = real
    for comp, ext, wfs in seen:
        meshes = [(a.vertices, a.bvh, p, a.box_tree) for a, p in zip(comp.assets, comp.world_from_object, strict=True)]
        cand = candidate_grasps(comp)["world_from_grasp"]
        poses = np.concatenate([cand, perturbations(cand, rng, PerturbConfig()) @ cand])
        got = SceneCollider(ext, wfs, meshes).collides(poses)
        want = _PreviousSceneCollider(ext, wfs, meshes).collides(poses)
        assert 0.05 < want.mean() < 0.95
        np.testing.assert_array_equal(got, want)
