"""One library object as a scene needs it: mesh, stable poses, successful grasps, fork contacts.

Everything here is in the **object frame** and does not depend on the scene, so it is computed
once per object and process (:func:`load_assets` caches) and reused by every scene the object
appears in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.errors import InputError
from grasplab_core.grasps import transform_points

from grasplab_datagen.objects.library import library_index


@dataclass
class ObjectAssets:
    """A library object with the grasps a scene may use.

    Attributes:
        index: row in the library's objects group.
        name, split: the object's name and split.
        mesh_path: repaired mesh, relative to the library folder.
        vertices: (V, 3) f8 object frame, m.  faces: (F, 3) i4.
        stable_poses: (P, 4, 4) ``support_from_object`` resting poses on z = 0.
        stable_probs: (P,) their probabilities (sum 1).
        obj_from_grasp: (n, 4, 4) physics-successful grasps whose two fork rays hit the object.
        contacts: (n, 2, 3) fork contacts (left, right), object frame, m.
        object_grasp: (n,) i8 row of each grasp in the object's grasp file.
        n_file: grasps in the file.  n_success: physics-successful grasps in the file.
    """

    index: int
    name: str
    split: str
    mesh_path: str
    vertices: np.ndarray
    faces: np.ndarray
    stable_poses: np.ndarray
    stable_probs: np.ndarray
    obj_from_grasp: np.ndarray
    contacts: np.ndarray
    object_grasp: np.ndarray
    n_file: int
    n_success: int
    _bvh: Any = field(default=None, repr=False)
    _tree: Any = field(default=None, repr=False)

    @property
    def bvh(self) -> Any:
        """python-fcl BVH of the mesh (built on first use, then reused)."""
        if self._bvh is None:
            from grasplab_core.collision import bvh_model

            self._bvh = bvh_model(self.vertices, self.faces)
        return self._bvh

    @property
    def box_tree(self) -> tuple[np.ndarray, ...]:
        """Axis-aligned boxes over the mesh's triangles, object frame (built on first use, then reused;
        :func:`~grasplab_datagen.scenes._collide_kernels.triangle_tree`)."""
        if self._tree is None:
            from grasplab_datagen.scenes._collide_kernels import triangle_tree

            self._tree = triangle_tree(self.vertices, self.faces)
        return self._tree


def fork_contacts(vertices: np.ndarray, faces: np.ndarray, obj_from_grasp: np.ndarray,
                  opening: float = G.FORK_OPENING) -> tuple[np.ndarray, np.ndarray]:
    """Contacts of the simplified fork gripper (Contact-GraspNet's rule, our fork opening).

    Two rays start at the finger-pad centres ``(+-opening/2, 0, PAD_DEPTH)`` and run inwards
    along the closing axis (the left one along -x, the right one along +x); a contact is the
    first hit within ``opening`` of its origin.

    Args:
        vertices: (V, 3) mesh vertices, object frame, m.  faces: (F, 3) triangles.
        obj_from_grasp: (n, 4, 4) hand poses, object frame.
        opening: fork opening, m.

    Returns:
        contacts (n, 2, 3) in the object frame (left, right; zeros where a ray missed) and
        ok (n,) bool, true where both rays hit.
    """
    import open3d as o3d

    n = len(obj_from_grasp)
    if n == 0:
        return np.zeros((0, 2, 3)), np.zeros(0, dtype=bool)
    origins = transform_points(obj_from_grasp, G.finger_pad_centres(opening))  # (n, 2, 3)
    x = obj_from_grasp[:, :3, 0]
    dirs = np.stack([-x, x], axis=1)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                        o3d.core.Tensor(np.asarray(faces, np.uint32)))
    rays = np.concatenate([origins, dirs], axis=2).reshape(-1, 6).astype(np.float32)
    t = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64).reshape(n, 2)
    hit = np.isfinite(t) & (t <= opening)
    contacts = origins + np.where(hit, t, 0.0)[..., None] * dirs
    contacts[~hit] = 0.0
    return contacts, hit.all(axis=1)


def grasp_file(grasps_dir: str | Path, name: str) -> Path:
    """Path of an object's grasp file."""
    return Path(grasps_dir) / f"{name}.h5"


@lru_cache(maxsize=4)
def _cached_index(grasps_dir: str, folder_stamp: int, store_stamp: int) -> Any:
    from grasplab_datagen.grasps.register import GraspsIndex, is_registered

    return GraspsIndex(grasps_dir) if is_registered(grasps_dir) else None


def _index(grasps_dir: str) -> Any:
    """The folder's registered index when it is up to date, else None.

    The check (every ``.h5`` against the store) runs once per version of the folder: grasp files
    are written under a temporary name and renamed, which changes the folder's mtime.
    """
    from grasplab_datagen.grasps.register import STORE_NAME

    header = Path(grasps_dir) / STORE_NAME / "zarr.json"
    if not header.exists():
        return None
    return _cached_index(grasps_dir, Path(grasps_dir).stat().st_mtime_ns, header.stat().st_mtime_ns)


def object_grasps(grasps_dir: str | Path, name: str) -> tuple[np.ndarray, np.ndarray] | None:
    """``(obj_from_grasp (n, 4, 4), success (n,) bool)`` of object ``name``, or None without grasps.

    Reads the folder's ``grasps.zarr`` (the shared-schema registration) when it is up to date,
    else the object's ACRONYM ``.h5`` (a folder of real ACRONYM files needs no registration).
    """
    idx = _index(str(grasps_dir))
    if idx is not None:
        return idx.grasps(name) if name in idx else None
    f = grasp_file(grasps_dir, name)
    if not f.exists():
        return None
    from grasplab_datagen.grasps.acronym_h5 import read_grasps

    g = read_grasps(f)
    return g.transforms, g.success > 0


_CACHE: dict[tuple[str, str, str], ObjectAssets] = {}
_CACHE_MAX = 2048  # ~0.5 MB an object: a worker can hold a whole 1000-object library


def load_assets(library: str, grasps_dir: str, name: str) -> ObjectAssets:
    """Load (or fetch from the per-process cache) the assets of object ``name``."""
    key = (str(library), str(grasps_dir), name)
    if key in _CACHE:
        return _CACHE[key]
    import trimesh

    row = library_index(str(library))[name]
    mesh = trimesh.load(Path(library) / row["mesh_path"], force="mesh", process=False)
    got = object_grasps(grasps_dir, name)
    if got is None:
        raise InputError(f"{grasps_dir}: no grasps for object {name!r}")
    transforms, success = got
    succ = np.flatnonzero(success)
    contacts, ok = fork_contacts(mesh.vertices, mesh.faces, transforms[succ])
    probs = np.asarray(row["stable_probs"], np.float64)
    a = ObjectAssets(
        index=row["index"], name=name, split=row["split"], mesh_path=row["mesh_path"],
        vertices=np.asarray(mesh.vertices, np.float64), faces=np.asarray(mesh.faces, np.int32),
        stable_poses=np.asarray(row["stable_poses"]), stable_probs=probs / probs.sum(),
        obj_from_grasp=transforms[succ[ok]], contacts=contacts[ok], object_grasp=succ[ok].astype(np.int64),
        n_file=len(success), n_success=len(succ),
    )
    if len(_CACHE) >= _CACHE_MAX:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = a
    return a
