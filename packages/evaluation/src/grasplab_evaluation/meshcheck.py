"""Ground truth for arbitrary grasp poses: the real Panda collision mesh against the full scene meshes.

Used to label predictions (``evaluation label-predictions``) and to re-check refined proposals
independently of the model that refined them (thesis §5.3.2-5.3.3):

* *colliding* = python-fcl finds a contact between the Panda hand + fingers (open at 0.08 m,
  BVH built once) and the support box or any object mesh (BVHs built once per scene). A
  vectorised broad phase decides most pairs exactly first: the gripper's vertices moved by all
  poses at once give each pose's axis-aligned box, which is compared with every object's box
  (no overlap: no contact) and tested against the support box (a gripper vertex inside it: a
  contact; a gripper box clear of it: none); fcl sees only the undecided (pose, object) pairs;
* *grasping* = at least ``min_points`` surface samples of the objects (3000 per mesh, seeded)
  lie in the box the finger pads sweep while closing (:func:`grasplab_core.gripper.closing_region`).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.collision import bvh_model
from grasplab_core.grasps import invert_transform, transform_points

SURFACE_SAMPLES = 3000
"""Surface samples per object mesh for the *grasping* test."""
_EPS = 1e-6  # m: guard band of the broad phase (anything it cannot decide goes to fcl)


@lru_cache(maxsize=1024)
def _mesh(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, faces and :data:`SURFACE_SAMPLES` seeded surface samples of a mesh file (object frame)."""
    import trimesh

    m = trimesh.load(path, force="mesh", process=False)
    pts = np.asarray(trimesh.sample.sample_surface(m, SURFACE_SAMPLES, seed=0)[0])
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64), pts


@lru_cache(maxsize=1024)
def _mesh_bvh(path: str):  # noqa: ANN202 - fcl type
    v, f, _ = _mesh(path)
    return bvh_model(v, f)


@lru_cache(maxsize=4)
def _gripper(opening: float):  # noqa: ANN202 - (vertices, fcl BVH)
    grip = G.collision_mesh(opening)
    return np.asarray(grip.vertices, np.float64), bvh_model(grip.vertices, grip.faces)


class MeshScene:
    """Full-mesh checks of Panda poses against one scene, all in one frame (world or camera).

    Args:
        meshes: per object ``(mesh path, frame_from_object (4, 4))``.
        box: the support / table ``(extents (3,), frame_from_box (4, 4) at its centre)``, or None.
        opening: the Panda opening of the collision mesh, m (it approaches fully open).
    """

    def __init__(self, meshes: list[tuple[str, np.ndarray]], box: tuple[np.ndarray, np.ndarray] | None = None,
                 opening: float = G.MAX_OPENING) -> None:
        import fcl

        self._fcl = fcl
        gv, gbvh = _gripper(float(opening))
        self.grip_vertices = gv
        self._grip = fcl.CollisionObject(gbvh, fcl.Transform())
        self.objects, boxes, surf = [], [], []
        for path, pose in meshes:
            pose = np.asarray(pose, np.float64)
            v, _, pts = _mesh(str(path))
            self.objects.append(fcl.CollisionObject(_mesh_bvh(str(path)), fcl.Transform(pose[:3, :3], pose[:3, 3])))
            w = transform_points(pose, v)
            boxes.append(np.stack([w.min(0) - _EPS, w.max(0) + _EPS]))
            surf.append(transform_points(pose, pts))
        self.object_boxes = np.array(boxes).reshape(-1, 2, 3)
        self.surface = np.concatenate(surf) if surf else np.zeros((0, 3))
        self.box = None
        if box is not None:
            ext, pose = np.asarray(box[0], np.float64), np.asarray(box[1], np.float64)
            self.box = (ext / 2, invert_transform(pose),
                        fcl.CollisionObject(fcl.Box(*ext), fcl.Transform(pose[:3, :3], pose[:3, 3])))

    def _collide(self, other: object, pose: np.ndarray) -> bool:
        fcl = self._fcl
        self._grip.setTransform(fcl.Transform(pose[:3, :3], pose[:3, 3]))
        return fcl.collide(self._grip, other, fcl.CollisionRequest(), fcl.CollisionResult()) > 0

    def collides(self, poses: np.ndarray, chunk: int = 1024) -> np.ndarray:
        """(n,) bool: the Panda mesh at each pose (n, 4, 4) touches the support or an object."""
        poses = np.asarray(poses, np.float64).reshape(-1, 4, 4)
        out = np.zeros(len(poses), bool)
        gvt = self.grip_vertices.T  # (3, V)
        for s in range(0, len(poses), chunk):
            p = poses[s:s + chunk]
            hit = np.zeros(len(p), bool)
            if self.box is not None:
                half, box_from_frame, obj = self.box
                q = box_from_frame @ p
                local = q[:, :3, :3] @ gvt + q[:, :3, 3:4]  # (m, 3, V), support-box frame
                lo, hi = local.min(axis=2), local.max(axis=2)
                near = np.flatnonzero(np.all((lo <= half + _EPS) & (hi >= -half - _EPS), axis=1))
                if len(near):
                    a = np.abs(local[near]) - half[:, None]
                    inside = np.maximum(np.maximum(a[:, 0], a[:, 1]), a[:, 2]).min(axis=1) < -_EPS
                    hit[near[inside]] = True  # a gripper vertex inside the solid box
                    for i in near[~inside]:
                        hit[i] = self._collide(obj, p[i])
            if len(self.objects):
                w = p[:, :3, :3] @ gvt + p[:, :3, 3:4]
                lo, hi = w.min(axis=2), w.max(axis=2)
                ob = self.object_boxes
                pair = np.all((lo[:, None] <= ob[None, :, 1]) & (hi[:, None] >= ob[None, :, 0]), axis=2)
                pair[hit] = False
                for i in np.flatnonzero(pair.any(axis=1)):
                    for k in np.flatnonzero(pair[i]):
                        if self._collide(self.objects[k], p[i]):
                            hit[i] = True
                            break
            out[s:s + chunk] = hit
        return out

    def grasping(self, poses: np.ndarray, min_points: int = 5, opening: float = G.MAX_OPENING) -> np.ndarray:
        """(n,) bool: at least ``min_points`` object surface samples in each pose's closing region."""
        return points_in_closing_region(self.surface, poses, opening) >= min_points


def points_in_closing_region(points: np.ndarray, poses: np.ndarray, opening: float = G.MAX_OPENING) -> np.ndarray:
    """(n,) how many of ``points`` (m, 3) lie in the closing region of each pose (n, 4, 4) (same frame).

    Candidates come from one KD-tree ball query around the region centres (radius: the region's
    half diagonal), then the exact box test in the hand frame, all vectorised.
    """
    from scipy.spatial import cKDTree

    poses = np.asarray(poses, np.float64).reshape(-1, 4, 4)
    out = np.zeros(len(poses), np.int64)
    if not len(poses) or not len(points):
        return out
    region = G.closing_region(opening)
    mid = region.mean(0)
    centre = transform_points(poses, mid[None])[:, 0]
    radius = float(np.linalg.norm(region[1] - region[0]) / 2) + _EPS
    lists = cKDTree(points).query_ball_point(centre, radius)
    counts = np.fromiter((len(x) for x in lists), np.int64, len(lists))
    if not counts.sum():
        return out
    pose_of = np.repeat(np.arange(len(poses)), counts)
    idx = np.concatenate([np.asarray(x, np.int64) for x in lists if len(x)])
    p = poses[pose_of]
    local = np.einsum("nj,nji->ni", points[idx] - p[:, :3, 3], p[:, :3, :3])  # R^T (x - t)
    inside = np.all((local >= region[0]) & (local <= region[1]), axis=1)
    return np.bincount(pose_of[inside], minlength=len(poses))


@lru_cache(maxsize=8)
def _scenes(scenes_store: str) -> Any:
    from grasplab_core.scenes import SceneReader

    return SceneReader(scenes_store)


def scene_meshes(scenes: str | Path | Any, scene: int) -> tuple[list[tuple[str, np.ndarray]], tuple[np.ndarray, np.ndarray]]:
    """The object meshes (checked path, world_from_object) and the support box (extents, world_from_support)
    of one scene of a scenes store (a path, opened once per process, or a
    :class:`~grasplab_core.scenes.SceneReader`)."""
    reader = _scenes(str(scenes)) if isinstance(scenes, str | Path) else scenes
    s = reader.scene(scene)
    return [(str(o.mesh), o.world_from_object) for o in s.objects], (s.support_extents, s.world_from_support)


class SceneMeshChecker(MeshScene):
    """Full-mesh checks for the grasps of one scene of a scenes store (world frame)."""

    def __init__(self, scenes_store: str | Path | Any, scene: int, opening: float = G.MAX_OPENING) -> None:
        meshes, box = scene_meshes(scenes_store, scene)
        super().__init__(meshes, box, opening)


REFINE_SETTINGS = ("search", "accept", "max_tries", "checkpoint", "preset", "steps", "threshold", "pivot", "min_points")
"""The 0-d entries of a ``models refine`` file that say how it searched (kept by :func:`recheck`)."""


def recheck(views: str | Path, refined: str | Path, out: str | Path) -> dict[str, int]:
    """Re-check a ``models refine`` file on the full meshes; writes the inputs of ``evaluation refine``."""
    from grasplab_core.artefacts import read_artefact, write_artefact
    from grasplab_core.reader import ViewReader
    from grasplab_core.scenes import SceneReader

    r = ViewReader(views)
    scenes = SceneReader.of_views(r)
    a = read_artefact(refined, "refinements")
    z = a.arrays
    n = len(z["view"])
    free = np.zeros(n, bool)
    grasp = np.zeros(n, bool)
    orig_coll = np.zeros(n, bool)
    for v in np.unique(z["view"]):
        m = np.flatnonzero(z["view"] == v)
        chk = SceneMeshChecker(scenes, int(r.scene_index[int(v)]))
        wfc = r.world_from_cam[int(v)]
        pose = wfc @ z["pose"][m]
        free[m] = ~chk.collides(pose)
        grasp[m] = chk.grasping(pose)
        orig_coll[m] = chk.collides(wfc @ z["original"][m])
    res = {"attempted": z["attempted"], "accepted": z["accepted"], "collision_free": free, "grasping": grasp,
           "original_colliding": orig_coll, "label": z["label"]}
    # the search settings travel to `evaluation refine`
    write_artefact(out, "refinement_checks", res, **{k: a.attrs[k] for k in REFINE_SETTINGS if k in a.attrs})
    return {"proposals": n, "attempted": int(z["attempted"].sum()), "attempted_truly_colliding":
            int((z["attempted"] & orig_coll).sum())}
