"""Benchmark: the curvature measure per 10-object scene against trimesh's, same meshes, same process.

Writes reports/bench_curvature.json (through ``_report.write_report``). Per scene of the
benchmark library (``data/bench``, see bench_scenes.py), every object measured afresh (no cache),
CPU time of this process:

* ours, modified (the production measure: the thesis' edge filter, eq. 4.22);
* ours, unmodified (every edge crossing the ball);
* baseline: ``trimesh.curvature.discrete_mean_curvature_measure`` on a fresh ``Trimesh`` (the
  library function a user would otherwise call; rtree batch queries), which is the unmodified
  measure with Cohen-Steiner and Morvan's factor 1/2: ours unmodified must equal 2x it, checked
  vertex by vertex.

The projection to 10,000 scenes is a projection (per-scene CPU time x 10,000).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402


def main(out: str = "reports/bench_curvature.json", n_scenes: int = 4) -> None:
    import trimesh
    from bench_fixtures import library_with_grasps
    from grasplab_core.scenes import SceneReader
    from grasplab_datagen.curvature.measure import mean_curvature_measure
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    lib, grasps = library_with_grasps(Path("data/bench"))
    ds = Path("data/bench/fork01")
    build_scenes(ScenesConfig(variant="fork01", library=str(lib), grasps=str(grasps), scenes=n_scenes), ds,
                 progress=False)
    reader = SceneReader(ds / "scenes.zarr")
    cpu = {"ours_modified": 0.0, "ours_unmodified": 0.0, "trimesh": 0.0}
    verts, agree, worst = [], [], 0.0
    r = 0.01
    for k in range(n_scenes):
        arrays = [reader.mesh(o.name) for o in reader.scene(k).objects]
        t = time.process_time()
        [mean_curvature_measure(v, f, r) for v, f in arrays]
        cpu["ours_modified"] += time.process_time() - t
        t = time.process_time()
        unmod = [mean_curvature_measure(v, f, r, modified=False) for v, f in arrays]
        cpu["ours_unmodified"] += time.process_time() - t
        t = time.process_time()
        ref = [trimesh.curvature.discrete_mean_curvature_measure(trimesh.Trimesh(v, f, process=False), v, r)
               for v, f in arrays]
        cpu["trimesh"] += time.process_time() - t
        for a, b in zip(unmod, ref, strict=True):
            agree.append(np.isclose(a, 2 * b, rtol=1e-9, atol=1e-12))
            worst = max(worst, float(np.abs(a - 2 * b).max()))
        verts.append(sum(len(v) for v, _ in arrays))
    per_scene = {k: v / n_scenes for k, v in cpu.items()}
    rep = {
        "what": "curvature measure (r = 0.01 m) of every object of a scene, CPU seconds per scene, one process",
        "baseline": "trimesh.curvature.discrete_mean_curvature_measure (trimesh "
                    f"{trimesh.__version__}), fresh Trimesh per object",
        "scenes": n_scenes, "vertices_per_scene": float(np.mean(verts)),
        "cpu_seconds_per_scene": per_scene,
        "speedup_modified_vs_trimesh": per_scene["trimesh"] / per_scene["ours_modified"],
        "speedup_unmodified_vs_trimesh": per_scene["trimesh"] / per_scene["ours_unmodified"],
        "same_answers": {"check": "ours unmodified == 2 x trimesh, every vertex (rtol 1e-9)",
                         "vertices": int(sum(len(a) for a in agree)),
                         "fraction_agreeing": float(np.mean(np.concatenate(agree))),
                         "max_abs_difference": worst},
        "projection_10000_scenes_cpu_hours": 10000 * per_scene["ours_modified"] / 3600,
    }
    write_report(out, rep)
    print(rep)


if __name__ == "__main__":
    main(*sys.argv[1:])
