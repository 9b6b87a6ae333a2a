"""A GraspNet-1Billion root with everything a predictor and an evaluator read, built from the committed
parity fixture (``tests/evaluation/fixtures/graspnet_parity``: two models, annotations, camera poses).

The parity fixture has what the evaluation reads (models, annotations, camera poses); this adds what
the models read, rendered from the same models and poses by the project's ray caster at graspnetAPI's
fixed intrinsics: ``depth/%04d.png`` (uint16 mm), ``label/%04d.png`` (obj_id + 1, 0 table),
``meta/%04d.mat`` (poses (3, 4, N), cls_indexes obj_id + 1, intrinsic_matrix, factor_depth) and the
GraspNet-CRV images ``crv/%04d.png`` (``datagen curvature --graspnet``). The table is the AP protocol's
1 m square, top at the table frame's z = 0.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

PARITY = Path(__file__).parent / "evaluation" / "fixtures" / "graspnet_parity"
SCENE = 100


def make_graspnet_layout(out: Path, frames: int = 2, camera: str = "realsense", crv: bool = True) -> Path:
    """Write the root to ``out`` (scene 100, ``frames`` annotated frames); returns ``out``."""
    import scipy.io
    import trimesh
    from grasplab_core.cameras import Intrinsics
    from grasplab_core.graspnet import INTRINSICS, read_annotation
    from grasplab_datagen.render.graspnet_crv import graspnet_crv
    from grasplab_datagen.render.raycast import SceneRaycaster
    from PIL import Image

    out = Path(out)
    shutil.copytree(PARITY / "models", out / "models")
    src = PARITY / "scenes" / f"scene_{SCENE:04d}"
    dst = out / "scenes" / f"scene_{SCENE:04d}"
    d = dst / camera
    for sub in ("annotations", "depth", "label", "meta"):
        (d / sub).mkdir(parents=True)
    shutil.copy(src / "object_id_list.txt", dst / "object_id_list.txt")
    for f in ("camera_poses.npy", "cam0_wrt_table.npy"):
        shutil.copy(src / "realsense" / f, d / f)
    cam_poses, align = np.load(d / "camera_poses.npy"), np.load(d / "cam0_wrt_table.npy")
    K = Intrinsics(*INTRINSICS[camera])
    Kmat = np.array([[K.fx, 0, K.cx], [0, K.fy, K.cy], [0, 0, 1.0]])
    table = trimesh.creation.box([1.0, 1.0, 0.05])
    table.apply_translation([0, 0, -0.025])
    for a in range(frames):
        shutil.copy(src / "realsense" / "annotations" / f"{a:04d}.xml", d / "annotations" / f"{a:04d}.xml")
        objs = [(oid, p.astype(np.float64)) for oid, p in read_annotation(d / "annotations" / f"{a:04d}.xml")]
        cam_from_table = np.linalg.inv(align @ cam_poses[a])
        meshes = [(np.asarray(table.vertices) @ cam_from_table[:3, :3].T + cam_from_table[:3, 3], table.faces, 0)]
        for oid, pose in objs:
            m = trimesh.load(out / "models" / f"{oid:03d}" / "textured.obj", force="mesh", process=False)
            meshes.append((np.asarray(m.vertices) @ pose[:3, :3].T + pose[:3, 3], np.asarray(m.faces), oid + 1))
        depth, seg = SceneRaycaster(meshes, threads=0).render(K, np.eye(4))
        Image.fromarray(np.round(depth * 1000).astype(np.uint16)).save(d / "depth" / f"{a:04d}.png")
        Image.fromarray(np.clip(seg, 0, 255).astype(np.uint8)).save(d / "label" / f"{a:04d}.png")
        poses = np.stack([p[:3] for _, p in objs], axis=-1)  # (3, 4, N) object -> camera
        scipy.io.savemat(d / "meta" / f"{a:04d}.mat", {
            "poses": poses, "cls_indexes": np.array([[oid + 1 for oid, _ in objs]]), "intrinsic_matrix": Kmat,
            "factor_depth": np.array([[1000]])})
    if crv:
        graspnet_crv(out, [SCENE], camera, progress=False)
    return out
