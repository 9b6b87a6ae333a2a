"""Benchmark: our GraspNet-1Billion AP evaluator against the reference graspnetAPI 1.2.11, same frames.

Writes reports/bench_eval.json. One of our scenes (data/bench, see bench_scenes.py) is written in
GraspNet-1Billion's published layout as scene 160 (novel split), 256 camera views on the quarter
sphere: annotations xml, camera_poses.npy, cam0_wrt_table.npy, object_id_list.txt, and per object
models/NNN/{textured.obj, nontextured.ply, textured.sdf} (the SDF in dexnet's text format, from
Open3D signed distances). Predictions per frame: ground-truth collision-free grasps, perturbed
copies and random ones, with random scores, as graspnet-baseline dumps them. Both evaluators run
single-process on the same files; the reference runs in the separate venv of
scripts/setup_graspnetapi.sh (skipped, and said so, when that venv is missing).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
REF_PY = os.environ.get("GRASPNETAPI_PYTHON", ".venv-graspnetapi/bin/python")


def write_sdf(path: Path, vertices: np.ndarray, faces: np.ndarray, cells: int = 40, pad: int = 5) -> None:
    """dexnet's .sdf text: 'nx ny nz', origin, resolution, then values with x fastest, then y, then z."""
    import open3d as o3d

    lo, hi = vertices.min(0), vertices.max(0)
    res = float((hi - lo).max() / cells)
    origin = lo - pad * res
    n = np.ceil((hi - lo) / res).astype(int) + 2 * pad + 1
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(vertices.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32)))
    k, j, i = np.meshgrid(np.arange(n[2]), np.arange(n[1]), np.arange(n[0]), indexing="ij")
    pts = origin + res * np.stack([i, j, k], -1).reshape(-1, 3)  # x fastest
    d = scene.compute_signed_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy()
    with open(path, "w") as f:
        f.write(f"{n[0]} {n[1]} {n[2]}\n{origin[0]} {origin[1]} {origin[2]}\n{res}\n")
        f.write("\n".join(f"{v:.6f}" for v in d))
        f.write("\n")


def write_graspnet_layout(scenes_store: Path, k: int, root: Path, scene_id: int = 160, frames: int = 256,
                          per_frame: int = 150, seed: int = 0) -> Path:
    """Scene ``k`` of a scenes store in GraspNet-1Billion's layout, with a prediction dump; returns DUMP."""
    import trimesh
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_core.sampling import random_rotations
    from grasplab_core.store import open_store
    from grasplab_datagen.render.cameras import sample_camera_poses
    from grasplab_datagen.scenes.assets import library_index

    st = open_store(scenes_store, kind="scenes")
    lib = Path(st.header["library"])
    index = library_index(str(lib))
    os_ = st.child_slice("scenes", "object_ends", k)
    names = st["scene_objects"].strings("object_name")[os_]
    world_from_obj = np.asarray(st["scene_objects"]["world_from_object"][os_])
    gs = st.child_slice("scenes", "grasp_ends", k)
    gt = np.asarray(st["grasps"]["world_from_grasp"][gs], np.float64)
    d = root / "scenes" / f"scene_{scene_id:04d}" / "realsense"
    (d / "annotations").mkdir(parents=True, exist_ok=True)
    (d.parent / "object_id_list.txt").write_text("\n".join(str(j) for j in range(len(names))) + "\n")
    for j, name in enumerate(names):
        m = root / "models" / f"{j:03d}"
        m.mkdir(parents=True, exist_ok=True)
        mesh = trimesh.load(lib / index[name]["mesh_path"], force="mesh", process=False)
        mesh.export(m / "textured.obj")
        pts = trimesh.sample.sample_surface(mesh, 20000, seed=j)[0]
        trimesh.PointCloud(np.concatenate([pts, mesh.vertices])).export(m / "nontextured.ply")
        write_sdf(m / "textured.sdf", np.asarray(mesh.vertices), np.asarray(mesh.faces))
    rng = np.random.default_rng(seed)
    world_from_cam = sample_camera_poses(frames, rng)
    np.save(d / "cam0_wrt_table.npy", world_from_cam[0])  # our world frame is the table frame (top at z = 0)
    np.save(d / "camera_poses.npy", np.linalg.inv(world_from_cam[0]) @ world_from_cam)
    dump = root / "dump" / f"scene_{scene_id:04d}" / "realsense"
    dump.mkdir(parents=True, exist_ok=True)
    for a in range(frames):
        cam_from_world = np.linalg.inv(world_from_cam[a])
        objs = []
        for j in range(len(names)):
            t = cam_from_world @ world_from_obj[j]
            q = trimesh.transformations.quaternion_from_matrix(t)
            objs.append(f"<obj><obj_id>{j}</obj_id><obj_name>{names[j]}</obj_name><obj_path>models/{j:03d}</obj_path>"
                        f"<pos_in_world>{t[0, 3]} {t[1, 3]} {t[2, 3]}</pos_in_world>"
                        f"<ori_in_world>{q[0]} {q[1]} {q[2]} {q[3]}</ori_in_world></obj>")
        (d / "annotations" / f"{a:04d}.xml").write_text("<scene>" + "".join(objs) + "</scene>")
        pick = rng.choice(len(gt), size=min(per_frame, len(gt)), replace=False)
        poses = gt[pick].copy()
        third = len(poses) // 3
        poses[third:2 * third, :3, :3] = random_rotations(third, 0.4, rng) @ poses[third:2 * third, :3, :3]
        poses[third:2 * third, :3, 3] += rng.normal(0, 0.01, (third, 3))
        poses[2 * third:, :3, 3] += rng.normal(0, 0.03, (len(poses) - 2 * third, 3))
        rows = pose_to_graspnet(cam_from_world @ poses, rng.uniform(0.04, 0.1, len(poses)), rng.random(len(poses)))
        np.save(dump / f"{a:04d}.npy", rows)
    return root / "dump"


def main(out: str = "reports/bench_eval.json") -> None:
    from bench_scenes import _fixture
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes
    from grasplab_evaluation.protocol import Protocol
    from grasplab_evaluation.run import _eval_group
    from grasplab_evaluation.sources import GraspNetSource

    lib, grasps = _fixture(Path("data/bench"))
    ds = Path("data/bench/fork01")
    build_scenes(ScenesConfig(variant="fork01", library=str(lib), grasps=str(grasps), scenes=2), ds)
    root = Path("data/bench/graspnet")
    if not (root / "dump").exists():
        write_graspnet_layout(ds / "scenes.zarr", 0, root)
    rep: dict = {"frames": 256, "scene": 160, "camera": "realsense"}
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = GraspNetSource(str(root), "realsense", "novel")
    proto = Protocol()
    t = time.perf_counter()
    frames = _eval_group((src, str(root / "dump"), src.keys(), proto))
    ours_s = time.perf_counter() - t
    ours = np.stack([f["precision"] for f in frames])  # (256, 50, 6)
    rep["ours"] = {"AP": 100 * float(ours.mean()), "AP0.8": 100 * float(ours[..., 3].mean()),
                   "AP0.4": 100 * float(ours[..., 1].mean()), "seconds": ours_s}
    if not Path(REF_PY).exists():
        rep["reference"] = f"skipped: {REF_PY} missing (run scripts/setup_graspnetapi.sh)"
    else:
        tmp = Path("data/bench/ref_res.npz")
        t = time.perf_counter()
        subprocess.run([REF_PY, str(Path(__file__).parent / "graspnet_ref_eval.py"), str(root), str(root / "dump"),
                        "realsense", str(tmp), "160"], check=True, capture_output=True)
        ref_wall = time.perf_counter() - t
        z = np.load(tmp)
        ref = z["res"][0]
        rep["reference"] = {"AP": 100 * float(ref.mean()), "AP0.8": 100 * float(ref[..., 3].mean()),
                            "AP0.4": 100 * float(ref[..., 1].mean()), "seconds": float(z["seconds"][0]),
                            "seconds_with_start_up": ref_wall}
        diff = np.abs(ours - ref).mean(axis=(1, 2))
        rep["comparison"] = {"AP_difference_points": rep["ours"]["AP"] - rep["reference"]["AP"],
                             "frames_identical": int((diff < 1e-9).sum()),
                             "mean_abs_frame_difference_points": 100 * float(diff.mean()),
                             "speedup": float(z["seconds"][0]) / ours_s}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
