"""Parity sets for the evaluator: GraspNet-1Billion-layout roots written by grasplab's own code.

Each set is one root in the published layout (``scenes/scene_%04d/realsense/{annotations/%04d.xml,
camera_poses.npy, cam0_wrt_table.npy, object_id_list.txt}``, ``models/%03d/{textured.obj,
nontextured.ply, textured.sdf}``) plus a prediction dump ``dump/scene_%04d/realsense/%04d.npy`` of
256 frames per scene (graspnetAPI evaluates exactly 256), so that graspnetAPI and ``evaluation ap``
read the same files:

* scenes: ``datagen``'s scene builder (objects dropped on the support from the embedded library,
  FORK01 collision-free grasps), 1 to 12 objects per scene;
* models: the library meshes, 20k surface samples as ``nontextured.ply``, and dexnet's text
  ``.sdf`` (signed distances from Open3D on a grid of about 100 cells along the longest side, 5
  cells of padding, as dexnet's SDFGen defaults);
* cameras: 256 views on the quarter sphere around the support;
* predictions per frame, a mixture of what matters for the protocol: ground-truth grasps (widths
  spread over [0.02, 0.1] and depths over {0.01 ... 0.04}), jittered copies (contact angles spread
  across the friction thresholds), copies pushed into the objects or the table (collisions), random
  poses near the objects (mostly empty), widths at and around the 0.1 clip (0.0999, 0.1, 0.1001,
  0.12) and below 0 (clipped to 0), and NMS twins (copies 2.99 / 3.01 cm away, 29.9 / 30.1 degrees
  turned, and the 180-degree flip about the approach). Confidences are distinct (ties are broken
  differently by graspnetAPI's std::sort and numpy's sorts, see the protocol's deviations).

Usage: ``python benchmarks/parity_sets.py [OUT_DIR] [SET ...]`` (default ``data/parity``, all sets).
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

FRAMES = 256  # graspnetAPI's eval_scene evaluates annotation ids 0..255


@dataclass(frozen=True)
class ParitySet:
    """One parity set.

    Attributes:
        name: folder name.
        split: library split the objects come from.
        scenes: scenes (ids 100, 101, ...: GraspNet's seen test split).
        objects: (min, max) objects per scene.
        per_frame: predictions per frame.
        dtype: dtype of the dumps (graspnet-baseline writes float32).
        edge: share of edge cases (width clip, twins, pushed, random) among the predictions.
        seed: generator seed.
    """

    name: str
    split: str
    scenes: int
    objects: tuple[int, int]
    per_frame: int
    dtype: str = "float32"
    edge: float = 0.3
    seed: int = 0


SETS = {s.name: s for s in (
    ParitySet("obj1_p10", "seen", 2, (1, 1), 10, seed=1),
    ParitySet("obj6_p50", "seen", 2, (5, 6), 50, seed=2),
    ParitySet("obj12_p150", "seen", 1, (12, 12), 150, dtype="float64", seed=3),
    ParitySet("obj12_p1000", "novel", 1, (10, 12), 1000, seed=4),
    ParitySet("edge_obj4_p100", "novel", 1, (4, 5), 100, dtype="float64", edge=0.8, seed=5),
)}


def write_sdf(path: Path, vertices: np.ndarray, faces: np.ndarray, cells: int = 90, pad: int = 5) -> None:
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


def library_fixture(root: Path, per_object: int = 400) -> tuple[Path, Path]:
    """The embedded library (every split) and antipodal grasps for each of its objects."""
    from bench_fixtures import library_with_grasps

    return library_with_grasps(root, 14, per_object, seen_only=False)


def _rot_about(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations about unit axes (n, 3) by angles (n,) (Rodrigues)."""
    k = np.zeros((len(axis), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * k @ k


def predictions(gt_world: np.ndarray, centres: np.ndarray, n: int, edge: float, rng: np.random.Generator
                ) -> np.ndarray:
    """(n, 17) GraspNet rows in the world frame: ground truth, jittered, and edge cases.

    Args:
        gt_world: (g, 4, 4) ground-truth Panda hand poses in the scene, world frame.
        centres: (k, 3) object centres, world frame (random poses are drawn around them).
        n: rows.
        edge: share of edge cases.
        rng: generator.
    """
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_core.sampling import random_rotations

    n_edge = int(round(edge * n))
    n_base = n - n_edge
    pick = rng.choice(len(gt_world), size=n_base, replace=len(gt_world) < n_base)
    poses = gt_world[pick].copy()
    jit = rng.random(n_base) < 0.5  # half jittered: contact angles across the friction thresholds
    poses[jit, :3, :3] = random_rotations(int(jit.sum()), 0.35, rng) @ poses[jit, :3, :3]
    poses[jit, :3, 3] += rng.normal(0, 0.004, (int(jit.sum()), 3))
    width = rng.uniform(0.02, 0.1, n_base)
    depth = rng.choice([0.01, 0.02, 0.03, 0.04], n_base)
    rows = [pose_to_graspnet(poses, width, 0.0, depth=0.02)]
    rows[0][:, 3] = depth
    kinds = rng.choice(6, size=n_edge)  # 0 width clip, 1 pushed, 2 random, 3 twins (translation), 4 twins (rotation), 5 flip
    base = pose_to_graspnet(gt_world[rng.choice(len(gt_world), size=n_edge)], rng.uniform(0.03, 0.1, n_edge), 0.0)
    e = base.copy()
    r = e[:, 4:13].reshape(-1, 3, 3)
    m = kinds == 0
    e[m, 1] = rng.choice([0.0999, 0.1, 0.1001, 0.12, -0.01], int(m.sum()))
    m = kinds == 1
    e[m, 13:16] += rng.uniform(0.005, 0.03, (int(m.sum()), 1)) * r[m, :, 0]  # along the approach
    m = kinds == 2
    k = rng.integers(0, len(centres), int(m.sum()))
    e[m, 13:16] = centres[k] + rng.uniform(-0.12, 0.12, (int(m.sum()), 3))
    e[m, 4:13] = random_rotations(int(m.sum()), np.pi, rng).reshape(-1, 9)
    rows.append(e)
    # twins: a copy of each kind-3/4/5 row just inside or outside the NMS thresholds (3 cm, 30 degrees)
    twin = e[kinds >= 3].copy()
    tk = kinds[kinds >= 3]
    tr = twin[:, 4:13].reshape(-1, 3, 3)
    d = rng.normal(size=(len(twin), 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    m = tk == 3
    twin[m, 13:16] += rng.choice([0.0299, 0.0301], int(m.sum()))[:, None] * d[m]
    m = tk == 4
    tr[m] = _rot_about(d[m], np.radians(rng.choice([29.9, 30.1], int(m.sum())))) @ tr[m]
    m = tk == 5
    tr[m] = tr[m] @ np.diag([1.0, -1.0, -1.0])  # 180 degrees about the approach (x)
    twin[:, 4:13] = tr.reshape(-1, 9)
    return np.concatenate([np.concatenate(rows)[: n - len(twin)], twin])  # the twins replace the last rows


def distinct_scores(n: int, rng: np.random.Generator, dtype: str) -> np.ndarray:
    """(n,) confidences in (0, 1), distinct after rounding to ``dtype``."""
    grid = np.arange(1, 2**20) / 2**20  # exact in float32
    return rng.choice(grid, size=n, replace=False).astype(dtype)


def write_root(root: Path, lib: Path, scenes: list[tuple[list[str], np.ndarray, np.ndarray]], per_frame: int,
               edge: float, dtype: str, seed: int, sdf_cells: int = 90, ply_points: int = 20000) -> list[dict]:
    """A GraspNet-1Billion-layout root with 256 frames per scene and a prediction dump.

    Args:
        root: folder to write.
        lib: our object library (meshes).
        scenes: per scene (ids 100, 101, ...): object names, (k, 4, 4) ``world_from_object`` (world =
            table frame, top at z = 0) and (g, 4, 4) ground-truth Panda grasps, world frame.
        per_frame, edge, dtype, seed: predictions per frame, share of edge cases, dump dtype, seed.
        sdf_cells, ply_points: SDF cells along the longest side, surface samples of the point model.

    Returns:
        per scene: id, objects, ground-truth grasps.
    """
    import trimesh
    from grasplab_datagen.objects.library import library_index
    from grasplab_datagen.render.cameras import sample_camera_poses

    index = library_index(str(lib))
    model_id = {name: j for j, name in enumerate(sorted({n for names, _, _ in scenes for n in names}))}
    for name, j in model_id.items():
        m = root / "models" / f"{j:03d}"
        if (m / "textured.sdf").exists():
            continue
        m.mkdir(parents=True, exist_ok=True)
        mesh = trimesh.load(lib / index[name]["mesh_path"], force="mesh", process=False)
        mesh.export(m / "textured.obj")
        pts = trimesh.sample.sample_surface(mesh, ply_points, seed=j)[0]
        trimesh.PointCloud(np.concatenate([pts, mesh.vertices])).export(m / "nontextured.ply")
        from grasplab_core.files import atomic_path

        with atomic_path(m / "textured.sdf") as tmp:
            write_sdf(tmp, np.asarray(mesh.vertices), np.asarray(mesh.faces), cells=sdf_cells)
    rng = np.random.default_rng(seed)
    counts = []
    for k, (names, world_from_obj, gt) in enumerate(scenes):
        scene_id = 100 + k
        counts.append({"scene": scene_id, "objects": len(names), "ground_truth_grasps": len(gt)})
        d = root / "scenes" / f"scene_{scene_id:04d}" / "realsense"
        (d / "annotations").mkdir(parents=True, exist_ok=True)
        (d.parent / "object_id_list.txt").write_text("\n".join(str(model_id[n]) for n in names) + "\n")
        world_from_cam = sample_camera_poses(FRAMES, rng)
        np.save(d / "cam0_wrt_table.npy", world_from_cam[0])  # our world frame is the table frame (top at z = 0)
        np.save(d / "camera_poses.npy", np.linalg.inv(world_from_cam[0]) @ world_from_cam)
        dump = root / "dump" / f"scene_{scene_id:04d}" / "realsense"
        dump.mkdir(parents=True, exist_ok=True)
        centres = world_from_obj[:, :3, 3]
        for a in range(FRAMES):
            cam_from_world = np.linalg.inv(world_from_cam[a])
            objs = []
            for j, name in enumerate(names):
                t = cam_from_world @ world_from_obj[j]
                q = [float(v) for v in trimesh.transformations.quaternion_from_matrix(t)]
                p = [float(v) for v in t[:3, 3]]
                objs.append(f"<obj><obj_id>{model_id[name]}</obj_id><obj_name>{name}</obj_name>"
                            f"<obj_path>models/{model_id[name]:03d}</obj_path>"
                            f"<pos_in_world>{p[0]!r} {p[1]!r} {p[2]!r}</pos_in_world>"
                            f"<ori_in_world>{q[0]!r} {q[1]!r} {q[2]!r} {q[3]!r}</ori_in_world></obj>")
            (d / "annotations" / f"{a:04d}.xml").write_text("<scene>" + "".join(objs) + "</scene>")
            rows = predictions(gt, centres, per_frame, edge, rng)
            rows[:, 0] = distinct_scores(len(rows), rng, "float64")
            rot = rows[:, 4:13].reshape(-1, 3, 3)
            rows[:, 4:13] = (cam_from_world[:3, :3] @ rot).reshape(-1, 9)
            rows[:, 13:16] = rows[:, 13:16] @ cam_from_world[:3, :3].T + cam_from_world[:3, 3]
            rows[:, 16] = -1
            np.save(dump / f"{a:04d}.npy", rows.astype(dtype))
    return counts


def write_set(ps: ParitySet, out: Path, lib: Path, grasps: Path) -> Path:
    """Write parity set ``ps`` under ``out / ps.name`` (scenes from ``datagen``'s builder); returns the root.

    Skipped when the folder already holds the same set.
    """
    from grasplab_core.scenes import SceneReader
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    root = out / ps.name
    done = root / "parity_set.json"
    if done.exists() and json.loads(done.read_text())["set"] == asdict(ps) | {"objects": list(ps.objects)}:
        return root
    ds = out / f"{ps.name}-scenes"
    build_scenes(ScenesConfig(variant="fork01", library=str(lib), grasps=str(grasps), scenes=ps.scenes,
                              split=ps.split, min_objects=ps.objects[0], max_objects=ps.objects[1], seed=ps.seed),
                 ds, progress=False)
    reader = SceneReader(ds / "scenes.zarr")
    st = reader.store
    scenes = []
    for scene in reader.scenes(range(ps.scenes)):
        gs = st.child_slice("scenes", "grasp_ends", scene.index)
        scenes.append(([o.name for o in scene.objects], np.stack([o.world_from_object for o in scene.objects]),
                       np.asarray(st["grasps"]["world_from_grasp"][gs], np.float64)))
    counts = write_root(root, lib, scenes, ps.per_frame, ps.edge, ps.dtype, ps.seed)
    done.write_text(json.dumps({"set": asdict(ps) | {"objects": list(ps.objects)}, "scenes": counts}, indent=2))
    return root


def main(out: str = "data/parity", *names: str) -> None:
    out_p = Path(out)
    lib, grasps = library_fixture(out_p)
    for name in names or SETS:
        root = write_set(SETS[name], out_p, lib, grasps)
        print(f"{name}: {root}")


if __name__ == "__main__":
    main(*sys.argv[1:])
