"""Benchmark: scene generation (ACRONYM-FORK01 / -COL) per core against Contact-GraspNet's check.

Writes reports/bench_scenes.json. On the same composed scenes, in this process:

* ours: :class:`SceneCollider` (vectorised broad phase + python-fcl on prebuilt BVHs);
* naive: one trimesh ``CollisionManager`` query per grasp, both the ``min_distance_single`` that
  Contact-GraspNet's generator uses and the cheaper ``in_collision_single``; their labels must
  agree with ours.

The library is built once into ``data/bench/`` from the embedded pybullet_data objects (no hulls,
which scenes do not need); each object gets 1000 antipodal grasps, all taken as successful (the
number of successful grasps per ACRONYM object: 2000 sampled at about 50 % success).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np


def _fixture(root: Path, n_objects: int = 14, per_object: int = 1000) -> tuple[Path, Path]:
    import trimesh
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.acronym_h5 import ObjectGrasps, write_grasps
    from grasplab_datagen.grasps.sampling import sample_antipodal
    from grasplab_datagen.objects.library import build_library
    from grasplab_datagen.scenes.assets import library_index

    lib, grasps = root / "library", root / "grasps"
    if not (lib / "library.zarr").exists():
        build_library(LibraryConfig(source="pybullet", limit=n_objects, hulls=False), lib)
    grasps.mkdir(parents=True, exist_ok=True)
    for name, row in library_index(str(lib)).items():
        f = grasps / f"{name}.h5"
        if row["split"] != "seen" or f.exists():
            continue
        m = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
        s = sample_antipodal(m.vertices, m.faces, per_object, seed=0)
        write_grasps(f, ObjectGrasps(transforms=s.obj_from_grasp, success=np.ones(len(s.obj_from_grasp), np.int64),
                                     simulator="pybullet", object_file=row["mesh_path"], object_scale=1.0))
    return lib, grasps


def main(out: str = "reports/bench_scenes.json", n_scenes: int = 6) -> None:
    import trimesh
    from grasplab_core import gripper as G
    from grasplab_datagen.scenes import build
    from grasplab_datagen.scenes.build import ScenesConfig, eligible_objects, make_scene
    from grasplab_datagen.scenes.collide import SceneCollider
    from grasplab_datagen.scenes.compose import compose_scene, support_pose
    from grasplab_datagen.scenes.label import candidate_grasps

    lib, grasps = _fixture(Path("data/bench"))
    rep: dict = {"library": str(lib)}
    ext = np.array([0.6, 0.6, 0.6])
    wfs = support_pose(ext)
    grip = G.collision_mesh()
    per_variant = {}
    for variant in ("fork01", "col"):
        cfg = ScenesConfig(variant=variant, library=str(lib), grasps=str(grasps), scenes=n_scenes)
        names = eligible_objects(cfg)
        make_scene(cfg, names, 0)  # warm the per-process object cache (as a long run does)
        t = time.perf_counter()
        res = [make_scene(cfg, names, k) for k in range(n_scenes)]
        per_variant[variant] = {"seconds_per_scene": (time.perf_counter() - t) / n_scenes,
                                "grasps_per_scene": float(np.mean([len(r["grasps"]["width"]) for r in res])),
                                "candidates_per_scene": float(np.mean([r["stats"]["candidates"] for r in res]))}
    rep["ours"] = per_variant
    rep["pool_objects"] = len(names)

    # the collision filter alone, ours vs naive, on the candidates of the same scenes
    pool = build._LazyPool(str(lib), str(grasps), names)
    ours_s = naive_in_s = naive_md_s = 0.0
    n_checks = n_naive_in = n_naive_md = 0
    agree = True
    for k in range(3):
        rng, _ = build.scene_streams(0, k)
        comp = compose_scene(pool, int(rng.integers(8, 13)), ext, rng)
        cand = candidate_grasps(comp)
        poses = cand["world_from_grasp"]
        t = time.perf_counter()
        col = SceneCollider(ext, wfs, [(a.vertices, a.bvh, p) for a, p in zip(comp.assets, comp.world_from_object,
                                                                              strict=True)])
        ours = col.collides(poses)  # every object checked, as the naive check does
        ours_s += time.perf_counter() - t
        n_checks += len(poses)
        cm = trimesh.collision.CollisionManager()
        box = trimesh.creation.box(ext)
        box.apply_transform(wfs)
        cm.add_object("support", box)
        for j, (a, p) in enumerate(zip(comp.assets, comp.world_from_object, strict=True)):
            cm.add_object(str(j), trimesh.Trimesh(a.vertices, a.faces, process=False), transform=p)
        sub = np.random.default_rng(k).permutation(len(poses))[:600]
        t = time.perf_counter()
        ref = np.array([cm.in_collision_single(grip, transform=poses[i]) for i in sub])
        naive_in_s += time.perf_counter() - t
        n_naive_in += len(sub)
        t = time.perf_counter()
        md = np.array([cm.min_distance_single(grip, transform=poses[i]) for i in sub[:200]])
        naive_md_s += time.perf_counter() - t
        n_naive_md += 200
        agree &= bool(np.array_equal(ref, ours[sub])) and bool(np.array_equal(md < 1e-6, ours[sub[:200]]))
    rep["filter"] = {
        "ours_checks_per_second": n_checks / ours_s,
        "naive_in_collision_checks_per_second": n_naive_in / naive_in_s,
        "naive_min_distance_checks_per_second": n_naive_md / naive_md_s,
        "speedup_vs_in_collision_single": (naive_in_s / n_naive_in) / (ours_s / n_checks),
        "speedup_vs_min_distance_single_cgn": (naive_md_s / n_naive_md) / (ours_s / n_checks),
        "labels_agree_with_trimesh": agree,
    }
    cand_per_scene = per_variant["fork01"]["candidates_per_scene"]
    cgn_scene = cand_per_scene * naive_md_s / n_naive_md
    rep["scene_speedup_vs_cgn_check"] = {
        "cgn_style_seconds_per_scene_same_scenes": cgn_scene,
        "fork01": cgn_scene / per_variant["fork01"]["seconds_per_scene"],
        "col": cgn_scene / per_variant["col"]["seconds_per_scene"],
    }
    rep["projection_10000_scenes_hours_one_core"] = {v: 10000 * d["seconds_per_scene"] / 3600
                                                     for v, d in per_variant.items()}
    rep["scenes_per_hour_one_core"] = {v: 3600 / d["seconds_per_scene"] for v, d in per_variant.items()}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
