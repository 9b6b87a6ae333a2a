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

from pathlib import Path

import numpy as np
from grasplab_core.files import atomic_path
from grasplab_core.grasps import invert_transform
from tqdm import tqdm


def export_cgn(store_path: str | Path, out: str | Path, progress: bool = True) -> int:
    """Write one ``.npz`` per scene into ``out/scene_contacts``; returns the number written."""
    from grasplab_core.scenes import SceneReader

    reader = SceneReader(store_path)  # the library found and checked as every package finds it
    st = reader.store
    folder = Path(out) / "scene_contacts"
    folder.mkdir(parents=True, exist_ok=True)
    centres: dict[str, np.ndarray] = {}
    gr = st["grasps"]
    free = np.asarray(gr["collision_free"][:])
    n = st.n("scenes")
    for i in tqdm(range(n), desc="export", disable=not progress):
        scene = reader.scene(i)
        gs = st.child_slice("scenes", "grasp_ends", i)
        cgn_from_world = invert_transform(scene.world_from_support)  # support centre -> identity
        paths, transforms, ends = [], [], []
        g_pose = np.asarray(gr["world_from_grasp"][gs], np.float64)
        g_c = np.asarray(gr["contacts"][gs], np.float64)
        g_obj = np.asarray(gr["scene_object"][gs])
        keep = free[gs]
        for local, o in enumerate(scene.objects):
            if o.name not in centres:
                centres[o.name] = reader.mesh(o.name)[0].mean(axis=0)
            shift = np.eye(4)
            shift[:3, 3] = centres[o.name]
            paths.append(reader.mesh_relative(o.name))
            transforms.append(cgn_from_world @ o.world_from_object @ shift)
            ends.append(int((keep & (g_obj <= local)).sum()))
        sel = np.flatnonzero(keep)
        c = g_c[sel] @ cgn_from_world[:3, :3].T + cgn_from_world[:3, 3]
        arrays = {"obj_paths": np.array(paths), "obj_scales": np.ones(len(paths)),
                  "obj_transforms": np.array(transforms).reshape(-1, 4, 4),
                  "grasp_transforms": cgn_from_world @ g_pose[sel], "scene_contact_points": c,
                  "obj_grasp_idcs": np.array(ends, np.int64)}
        path = folder / f"{i:06d}.npz"
        with atomic_path(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return n
