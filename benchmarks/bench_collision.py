"""Benchmark: proposals per second of every collision check, on the same proposals of the same views.

Writes reports/bench_collision.json. Checks: Collision-GraspNet faithful (cpu-small and the
thesis' cgn-baseline sizes, untrained weights: speed does not depend on them), the fast query
model (cpu-small-fast), MFCM (graspnet-baseline's detector), the occlusion-aware check, and the
real Panda mesh against the full scene meshes with prebuilt BVHs (python-fcl). Proposals: the
visible grasps of COL views (data/bench/col-views.zarr, made by bench_render.py), repeated to
1000 per view.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))


def main(out: str = "reports/bench_collision.json", views: int = 3, per_view: int = 1000) -> None:
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_core.reader import ViewReader
    from grasplab_evaluation.meshcheck import SceneMeshChecker
    from grasplab_models.collision_net import PRESETS, build_model, classify
    from grasplab_models.filters import mfcm_scores, occlusion_scores

    path = Path("data/bench/col-views.zarr")
    if not path.exists():
        import bench_render

        bench_render.main("reports/bench_render.json")
    r = ViewReader(path, images=True)
    torch.set_num_threads(2)
    items = [r[i] for i in range(views)]
    props = []
    for it in items:
        p = it["grasps"]["cam_from_grasp"].astype(np.float64)
        props.append(p[np.arange(per_view) % len(p)])
    rep: dict = {"views": views, "proposals_per_view": per_view, "torch_threads": 2}

    def rate(fn, n_total: int) -> float:
        t = time.perf_counter()
        fn()
        return n_total / (time.perf_counter() - t)

    n = views * per_view
    for name, limit in (("cpu-small-fast", per_view), ("cpu-small", 48), ("cgn-baseline", 12)):
        model = build_model(PRESETS[name])
        model.eval()
        classify(model, items[0]["points"], props[0][:2])  # warm-up
        rep[f"model_{name}_per_second"] = rate(
            lambda m=model, k=limit: [classify(m, it["points"], p[:k]) for it, p in zip(items, props, strict=True)],
            views * limit)
    rep["mfcm_per_second"] = rate(lambda: [mfcm_scores(it["points"].astype(np.float64), pose_to_graspnet(p, 0.08))
                                           for it, p in zip(items, props, strict=True)], n)
    rep["occlusion_aware_per_second"] = rate(lambda: [occlusion_scores(
        it["points"].astype(np.float64), pose_to_graspnet(p, 0.08), it["depth"], it["intrinsics"])
        for it, p in zip(items, props, strict=True)], n)
    scenes = r.store.header["scenes_store"]
    checkers = [SceneMeshChecker(scenes, int(it["scene_index"])) for it in items]
    rep["fcl_full_mesh_per_second"] = rate(lambda: [c.collides(it["world_from_cam"] @ p) for c, it, p in
                                                    zip(checkers, items, props, strict=True)], n)
    rep["fast_vs_faithful_cgn_baseline"] = rep["model_cpu-small-fast_per_second"] / rep["model_cgn-baseline_per_second"]
    rep["thesis_faithful_seconds_per_proposal"] = 0.1
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
