"""Ground truth for arbitrary grasp poses: the real Panda collision mesh against the full scene meshes.

Used to re-check refined proposals independently of the model that refined them (thesis §5.3.3):
*collision-free* = python-fcl finds no contact between the Panda hand + fingers (open at 0.08 m,
BVH built once) and the support box or any object mesh (BVHs built once per scene); *grasping* =
at least ``min_points`` surface samples of some object lie in the closing region between the pads.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.grasps import invert_transform, transform_points
from grasplab_core.store import open_store


def _bvh(v: np.ndarray, f: np.ndarray):  # noqa: ANN202 - fcl type
    import fcl

    m = fcl.BVHModel()
    m.beginModel(len(v), len(f))
    m.addSubModel(np.asarray(v, np.float64), np.asarray(f, np.int32))
    m.endModel()
    return m


@lru_cache(maxsize=1024)
def _mesh(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.load(path, force="mesh", process=False)
    pts = np.asarray(trimesh.sample.sample_surface(m, 3000, seed=0)[0])
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64), pts


class SceneMeshChecker:
    """Full-mesh checks for the grasps of one scene of a scenes store (world frame)."""

    def __init__(self, scenes_store: str | Path, scene: int) -> None:
        import fcl

        st = open_store(scenes_store, kind="scenes")
        lib = Path(st.header["library"])
        libst = open_store(lib / "library.zarr", kind="library")
        mesh_of = dict(zip(libst["objects"].strings("name"), libst["objects"].strings("mesh_path"), strict=True))
        os_ = st.child_slice("scenes", "object_ends", scene)
        names = st["scene_objects"].strings("object_name")[os_]
        poses = np.asarray(st["scene_objects"]["world_from_object"][os_])
        self._fcl = fcl
        grip = G.collision_mesh(G.MAX_OPENING)
        self._grip = fcl.CollisionObject(_bvh(grip.vertices, grip.faces), fcl.Transform())
        ext = np.asarray(st["scenes"]["support_extents"][scene])
        wfs = np.asarray(st["scenes"]["world_from_support"][scene])
        self.objects = [fcl.CollisionObject(fcl.Box(*ext), fcl.Transform(wfs[:3, :3], wfs[:3, 3]))]
        surf = []
        for name, pose in zip(names, poses, strict=True):
            v, f, pts = _mesh(str(lib / mesh_of[name]))
            self.objects.append(fcl.CollisionObject(_bvh(v, f), fcl.Transform(pose[:3, :3], pose[:3, 3])))
            surf.append(transform_points(pose, pts))
        self.surface = np.concatenate(surf) if surf else np.zeros((0, 3))

    def collides(self, world_from_grasp: np.ndarray) -> np.ndarray:
        """(n,) bool: the Panda mesh at each pose touches the support or an object."""
        fcl = self._fcl
        out = np.zeros(len(world_from_grasp), bool)
        for i, t in enumerate(world_from_grasp):
            self._grip.setTransform(fcl.Transform(t[:3, :3], t[:3, 3]))
            out[i] = any(fcl.collide(self._grip, o, fcl.CollisionRequest(), fcl.CollisionResult()) > 0
                         for o in self.objects)
        return out

    def grasping(self, world_from_grasp: np.ndarray, min_points: int = 5) -> np.ndarray:
        """(n,) bool: object surface samples in the closing region of each pose."""
        region = G.closing_region(G.MAX_OPENING)
        out = np.zeros(len(world_from_grasp), bool)
        for s in range(0, len(world_from_grasp), 256):
            local = transform_points(invert_transform(world_from_grasp[s:s + 256]), self.surface)
            out[s:s + 256] = np.all((local >= region[0]) & (local <= region[1]), axis=2).sum(1) >= min_points
        return out


REFINE_SETTINGS = ("search", "accept", "max_tries", "checkpoint", "preset", "steps")
"""The 0-d entries of a ``models refine`` file that say how it searched (kept by :func:`recheck`)."""


def recheck(views: str | Path, refined: str | Path, out: str | Path) -> dict[str, int]:
    """Re-check a ``models refine`` file on the full meshes; writes the inputs of ``evaluation refine``."""
    from grasplab_core.reader import ViewReader

    r = ViewReader(views)
    scenes = r.store.header["scenes_store"]
    z = dict(np.load(refined))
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
           "original_colliding": orig_coll, "label": z["label"],
           **{k: z[k] for k in REFINE_SETTINGS if k in z}}  # the search settings travel to `evaluation refine`
    np.savez(out, **res)
    return {"proposals": n, "attempted": int(z["attempted"].sum()), "attempted_truly_colliding":
            int((z["attempted"] & orig_coll).sum())}
