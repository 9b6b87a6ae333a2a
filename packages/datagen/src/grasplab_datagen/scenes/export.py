"""Export a scenes store as Contact-GraspNet ``scene_contacts/NNNNNN.npz`` files.

Keys (as ``tools/create_table_top_scenes.py`` writes them, so that Contact-GraspNet's loaders
train on our scenes):

=======================  ============  ==================================================
``obj_paths``            (K,) str      mesh paths relative to the library folder
``obj_scales``           (K,) f8       1.0 (library meshes are in metres)
``obj_transforms``       (K, 4, 4)     ``world_from_centred_mesh``: Contact-GraspNet centres
                                       every mesh on its vertex mean when loading, so our
                                       object pose is composed with that shift
``grasp_transforms``     (N, 4, 4)     ``world_from_grasp`` of the collision-free grasps
``scene_contact_points`` (N, 2, 3)     their fork contacts, world frame
``obj_grasp_idcs``       (K,) i8       end offset of each object's grasps (cumulative)
=======================  ============  ==================================================

World frame: Contact-GraspNet puts its support box at the identity, so the export moves our
world (support top at z = 0) by ``+extents_z / 2``. Only collision-free grasps are exported
(Contact-GraspNet's positives); COL's colliding grasps have no Contact-GraspNet key.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.grasps import invert_transform
from grasplab_core.store import open_store
from tqdm import tqdm


def export_cgn(store_path: str | Path, out: str | Path, progress: bool = True) -> int:
    """Write one ``.npz`` per scene into ``out/scene_contacts``; returns the number written."""
    import trimesh

    st = open_store(store_path, kind="scenes")
    lib = Path(st.header.get("library", ""))
    if not (lib / "library.zarr").exists():
        raise InputError(f"{store_path}: its library {lib} is not there; the export needs the meshes")
    folder = Path(out) / "scene_contacts"
    folder.mkdir(parents=True, exist_ok=True)
    from grasplab_datagen.scenes.assets import library_index

    index = library_index(str(lib))
    centres: dict[str, np.ndarray] = {}
    so, gr, sc = st["scene_objects"], st["grasps"], st["scenes"]
    names = so.strings("object_name")
    obj_pose = np.asarray(so["world_from_object"][:])
    wfs = np.asarray(sc["world_from_support"][:])
    free = np.asarray(gr["collision_free"][:])
    n = st.n("scenes")
    for i in tqdm(range(n), desc="export", disable=not progress):
        os_, gs = st.child_slice("scenes", "object_ends", i), st.child_slice("scenes", "grasp_ends", i)
        cgn_from_world = invert_transform(wfs[i])  # support centre -> identity
        paths, transforms, ends = [], [], []
        g_pose = np.asarray(gr["world_from_grasp"][gs], np.float64)
        g_c = np.asarray(gr["contacts"][gs], np.float64)
        g_obj = np.asarray(gr["scene_object"][gs])
        keep = free[gs]
        for local, k in enumerate(range(os_.start, os_.stop)):
            name = names[k]
            row = index[name]
            if name not in centres:
                m = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
                centres[name] = np.asarray(m.vertices).mean(axis=0)
            shift = np.eye(4)
            shift[:3, 3] = centres[name]
            paths.append(row["mesh_path"])
            transforms.append(cgn_from_world @ obj_pose[k] @ shift)
            ends.append(int((keep & (g_obj <= local)).sum()))
        sel = np.flatnonzero(keep)
        c = g_c[sel] @ cgn_from_world[:3, :3].T + cgn_from_world[:3, 3]
        arrays = {"obj_paths": np.array(paths), "obj_scales": np.ones(len(paths)),
                  "obj_transforms": np.array(transforms).reshape(-1, 4, 4),
                  "grasp_transforms": cgn_from_world @ g_pose[sel], "scene_contact_points": c,
                  "obj_grasp_idcs": np.array(ends, np.int64)}
        path = folder / f"{i:06d}.npz"
        tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        tmp.replace(path)
    return n
