"""Benchmark: rendering views into shards (``datagen render``) per core, end to end.

Writes reports/bench_render.json: views per second on one core at 640 x 480 (ray casting, point
sampling, contact mapping and the Zarr write, as the task code runs them), bytes per view, and
the ratio of the KD-tree contact mapping to a brute-force distance computation on the same views.
The per-core figure is the tasks' own wall time per view, end to end, after the first task (imports).
Uses the scenes fixture of bench_scenes.py (data/bench).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


def main(out: str = "reports/bench_render.json", n_scenes: int = 24, repeats: int = 5) -> None:
    import shutil

    from bench_scenes import _fixture
    from grasplab_core.grasps import invert_transform, transform_points
    from grasplab_core.reader import ViewReader
    from grasplab_core.store import open_store
    from grasplab_datagen.render.build import RenderConfig, render_dataset, views_summary
    from grasplab_datagen.render.points import map_contacts, map_contacts_brute_force
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    lib, grasps = _fixture(Path("data/bench"))
    ds = Path("data/bench/col")
    build_scenes(ScenesConfig(variant="col", library=str(lib), grasps=str(grasps), scenes=n_scenes), ds)
    rep: dict = {"scenes": n_scenes, "views_per_scene": 4, "camera": "realsense 640x480", "points": 20000,
                 "repeats": repeats}
    runs = []
    ref = np.random.default_rng(0).random(2_000_000)
    ref_ms = []
    for i in range(repeats):  # this machine is noisy: the median of a few full runs
        t = time.process_time()
        np.sort(ref)  # a fixed CPU workload: how fast this core is right now
        ref_ms.append(1e3 * (time.process_time() - t))
        out_i = Path(f"data/bench/col-views-run{i}.zarr")
        shutil.rmtree(out_i, ignore_errors=True)
        t = time.perf_counter()
        render_dataset(RenderConfig(dataset=str(ds), views_per_scene=4), out_i, workers=1, progress=False)
        runs.append((time.perf_counter() - t, views_summary(out_i), out_i))
    rates = [s["timing"]["views_per_second_per_core"] for _, s, _ in runs]
    rep["reference_sort_ms_runs"] = ref_ms  # the same work took this long before each run
    noisy = []
    for i in range(3):  # the same with the depth augmentation (noise, clip, 3x3 blur)
        out_i = Path(f"data/bench/col-views-noise{i}.zarr")
        shutil.rmtree(out_i, ignore_errors=True)
        render_dataset(RenderConfig(dataset=str(ds), views_per_scene=4, depth_noise=True), out_i, workers=1,
                       progress=False)
        t_i = views_summary(out_i)
        noisy.append((t_i["timing"]["views_per_second_per_core"], t_i["bytes_per_view"]))
        shutil.rmtree(out_i)
    rep["depth_noise"] = {"views_per_second_per_core": float(np.median([r for r, _ in noisy])),
                          "views_per_second_per_core_runs": [r for r, _ in noisy], "bytes_per_view": noisy[0][1]}
    wall, s, median_out = runs[int(np.argsort(rates)[len(rates) // 2])]
    views = Path("data/bench/col-views.zarr")  # the median run's store, for bench_collision.py
    shutil.rmtree(views, ignore_errors=True)
    median_out.rename(views)
    for _, _, o in runs:
        shutil.rmtree(o, ignore_errors=True)
    n = s["views"]
    rep["views_per_second_one_core_wall_with_startup"] = n / wall  # imports and the first BVH included
    rep["per_view_ms"] = {k.replace("_seconds_per_view", ""): 1e3 * v for k, v in s["timing"].items()
                          if k.endswith("_seconds_per_view") and v is not None}
    # end to end per core: a task's time (the larger of wall and CPU) from opening the scenes to its
    # task file, per view, over the tasks after the first one of the process (which pays the imports)
    rep["views_per_second_per_core"] = s["timing"]["views_per_second_per_core"]
    rep["views_per_second_per_core_runs"] = rates
    rep["views_per_second_per_core_best"] = max(rates)
    rep["goal_views_per_second_per_core"] = 20.0
    rep["bytes_per_view"] = s["bytes_per_view"]
    rep["grasps_per_view"] = s["grasps_per_view"]["mean"]
    rep["positive_points_per_view"] = s["positive_points_per_view"]["mean"]

    # contact mapping: KD-trees vs brute force, same points and contacts
    r = ViewReader(views)
    sc = open_store(ds / "scenes.zarr")
    fast = slow = 0.0
    for i in range(0, n, 4):
        v = r[i]
        gs = sc.child_slice("scenes", "grasp_ends", v["scene_index"])
        c = transform_points(invert_transform(v["world_from_cam"]), np.asarray(sc["grasps"]["contacts"][gs], np.float64))
        free = np.asarray(sc["grasps"]["collision_free"][gs])
        pts = v["points"].astype(np.float64)
        t = time.perf_counter()
        a = map_contacts(pts, c, 0.005, free)
        fast += time.perf_counter() - t
        t = time.perf_counter()
        b = map_contacts_brute_force(pts, c, 0.005, free)
        slow += time.perf_counter() - t
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    rep["contact_mapping_speedup_vs_brute_force"] = slow / fast
    rep["contact_mapping_ms"] = 1e3 * fast / len(range(0, n, 4))
    rep["projection_10000_scenes_4_views_hours_one_core"] = 40000 / rep["views_per_second_per_core"] / 3600
    rep["projection_10000_scenes_4_views_bytes"] = 40000 * rep["bytes_per_view"]
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
