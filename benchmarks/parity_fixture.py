"""Regenerate the committed parity fixture: a tiny GraspNet-layout root and graspnetAPI's per-grasp record.

``tests/evaluation/fixtures/graspnet_parity/`` holds two library objects (a box and a cylinder,
coarse SDFs) on the table, the first ``FRAMES_KEPT`` frames of one scene (annotations and float32
prediction dumps rich in edge cases: widths at the clip, twins, pushed and random grasps) and
``golden.npz``: what graspnetAPI 1.2.11 made of each of those frames (``survivors``: frame, row,
object after NMS; ``evaluated``: frame, row, object, collision, empty, min mu; ``res``: the
(frames, 50, 6) precision). ``tests/evaluation/test_parity.py`` checks our evaluator against it in
a second, without graspnetAPI.

graspnetAPI evaluates 256 frames per scene, so the full root is written to ``data/parity/fixture``
and evaluated there; only the kept frames are copied. Needs the venv of scripts/setup_graspnetapi.sh.

Usage: ``python benchmarks/parity_fixture.py [OUT_DIR]``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
REF_PY = os.environ.get("GRASPNETAPI_PYTHON", ".venv-graspnetapi/bin/python")
OBJECTS = ("jenga", "toy_cylinder")
FRAMES_KEPT = 8


def main(out: str = "tests/evaluation/fixtures/graspnet_parity") -> None:
    import trimesh
    from grasplab_datagen.grasps.sampling import sample_antipodal
    from grasplab_datagen.objects.library import library_index
    from parity_sets import library_fixture, write_root

    data = Path("data/parity")
    lib, _ = library_fixture(data)
    index = library_index(str(lib))
    world_from_obj, gt = [], []
    for j, name in enumerate(OBJECTS):
        mesh = trimesh.load(lib / index[name]["mesh_path"], force="mesh", process=False)
        pose = np.eye(4)
        pose[:3, 3] = [0.06 * (1 - 2 * j), 0.02 * j, -mesh.bounds[0, 2] + 0.002]  # resting on the top (z = 0)
        s = sample_antipodal(mesh.vertices, mesh.faces, 200, seed=j)
        world_from_obj.append(pose)
        gt.append(pose @ s.obj_from_grasp)
    full = data / "fixture"
    shutil.rmtree(full, ignore_errors=True)
    write_root(full, lib, [(list(OBJECTS), np.stack(world_from_obj), np.concatenate(gt))], per_frame=40, edge=0.6,
               dtype="float32", seed=7, sdf_cells=24, ply_points=3000)
    rec = full / "record.npz"
    subprocess.run([REF_PY, str(Path(__file__).parent / "graspnet_ref_eval.py"), "record", str(full), str(full / "dump"),
                    "realsense", str(rec), "100"], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out_p = Path(out)
    shutil.rmtree(out_p, ignore_errors=True)
    shutil.copytree(full / "models", out_p / "models")
    cam = Path("scenes/scene_0100/realsense")
    (out_p / cam / "annotations").mkdir(parents=True)
    (out_p / "dump" / "scene_0100" / "realsense").mkdir(parents=True)
    for f in ("camera_poses.npy", "cam0_wrt_table.npy"):
        shutil.copy(full / cam / f, out_p / cam / f)
    shutil.copy(full / cam.parent / "object_id_list.txt", out_p / cam.parent / "object_id_list.txt")
    for a in range(FRAMES_KEPT):
        shutil.copy(full / cam / "annotations" / f"{a:04d}.xml", out_p / cam / "annotations" / f"{a:04d}.xml")
        shutil.copy(full / "dump" / "scene_0100" / "realsense" / f"{a:04d}.npy",
                    out_p / "dump" / "scene_0100" / "realsense" / f"{a:04d}.npy")
    with np.load(rec) as z:
        keep_s = z["survivors"][:, 0] < 100 * 1000 + FRAMES_KEPT
        keep_e = z["evaluated"][:, 0] < 100 * 1000 + FRAMES_KEPT
        np.savez_compressed(out_p / "golden.npz", survivors=z["survivors"][keep_s], evaluated=z["evaluated"][keep_e],
                            res=z["res"][0, :FRAMES_KEPT])
    print(f"wrote {out_p}")


if __name__ == "__main__":
    main(*sys.argv[1:])
