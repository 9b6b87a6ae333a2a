"""Benchmark: the modified mean curvature measure per 10-object scene, vectorised vs a per-vertex loop.

Writes reports/bench_curvature.json: seconds per scene (every object measured afresh, no cache),
the ratio against a straightforward per-vertex Python loop of the same formula on the same meshes
(in this process), and the projected time for 10,000 scenes (the thesis needed 160 h).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))


def main(out: str = "reports/bench_curvature.json", n_scenes: int = 4) -> None:
    import trimesh
    from bench_scenes import _fixture
    from grasplab_core.store import open_store
    from grasplab_datagen.curvature.measure import mean_curvature_measure, mean_curvature_measure_loop
    from grasplab_datagen.scenes.assets import library_index
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    lib, grasps = _fixture(Path("data/bench"))
    ds = Path("data/bench/fork01")
    build_scenes(ScenesConfig(variant="fork01", library=str(lib), grasps=str(grasps), scenes=n_scenes), ds)
    st = open_store(ds / "scenes.zarr")
    index = library_index(str(lib))
    names = st["scene_objects"].strings("object_name")
    fast = slow = 0.0
    verts = []
    agree = True
    for k in range(n_scenes):
        sl = st.child_slice("scenes", "object_ends", k)
        meshes = [trimesh.load(lib / index[n]["mesh_path"], force="mesh", process=False) for n in names[sl]]
        t = time.perf_counter()
        a = [mean_curvature_measure(m.vertices, m.faces, 0.01) for m in meshes]
        fast += time.perf_counter() - t
        if k == 0:  # the loop is slow: time it on one scene
            t = time.perf_counter()
            b = [mean_curvature_measure_loop(m.vertices, m.faces, 0.01) for m in meshes]
            slow = time.perf_counter() - t
            agree = float(np.mean(np.concatenate([np.isclose(x, y, rtol=1e-3, atol=1e-7) for x, y in zip(a, b, strict=True)])))
            fast0 = fast
        verts.append(sum(len(m.vertices) for m in meshes))
    rep = {"scenes": n_scenes, "vertices_per_scene": float(np.mean(verts)),
           "seconds_per_scene": fast / n_scenes, "loop_seconds_per_scene": slow,
           "speedup_vs_per_vertex_loop": slow / fast0, "vertices_agreeing_with_the_loop": agree,
           "projection_10000_scenes_hours": 10000 * fast / n_scenes / 3600, "thesis_hours_10000_scenes": 160}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
