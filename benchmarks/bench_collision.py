"""Benchmark: proposals per CPU second of every collision check, on the same proposals of the same views.

Writes reports/bench_collision.json (through ``_report.write_report``). Proposals: the visible
grasps of COL views (data/bench/col-views.zarr, made by bench_render.py), repeated to 1000 per
view. CPU time of this process (``time.process_time``; torch on one thread), so the rates are per
CPU second, i.e. per core. Checks:

* the reference every other check is scored against: the real Panda mesh against the full scene
  meshes, python-fcl with BVHs built once per scene (``SceneMeshChecker``; ground truth);
* the analytic alternative a user would otherwise run on a partial view: MFCM (graspnet-baseline's
  model-free collision detector, vectorised), and the occlusion-aware check;
* Collision-GraspNet: the fast query model (``cpu-small-fast``) and the faithful architecture
  (``cpu-small`` and the thesis' ``cgn-baseline`` sizes), untrained weights (speed does not depend
  on them), on fewer proposals because they are slow.

The analytic checks' agreement with the full-mesh labels is reported; the models' accuracy after
training is in the collision experiment (``reports/experiment_collision.json``), not here.

MFCM and the fast model are also timed in their previous versions (``benchmarks/_previous.py``:
the numpy MFCM over chunks of grasps with the ``np.unique`` voxel grid; the cKDTree + conv-BN
fast model) on the same proposals, outputs compared (MFCM scores bit for bit, probabilities to
float rounding). The fast model's floor: its point MLP alone on prepared neighbourhoods, the exact k-NN
alone, and the core's float32 matrix-product peak (what the MLP's flops would cost at it).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402


def main(out: str = "reports/bench_collision.json", views: int = 3, per_view: int = 1000) -> None:
    import _previous
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_core.reader import ViewReader
    from grasplab_evaluation.meshcheck import SceneMeshChecker
    from grasplab_models.collision.filters import MFCMConfig, mfcm_scores, occlusion_scores
    from grasplab_models.collision.net import PRESETS, build_model, classify

    path = Path("data/bench/col-views.zarr")
    if not path.exists():
        raise SystemExit(f"{path} is missing: run benchmarks/bench_render.py first (make bench does)")
    r = ViewReader(path, images=True)
    torch.set_num_threads(1)  # per core: with more threads, OpenMP's spin-waits on a shared machine count as CPU
    items = [r[i] for i in range(views)]
    props = []
    for it in items:
        p = it["grasps"]["cam_from_grasp"].astype(np.float64)
        props.append(p[np.arange(per_view) % len(p)])
    rep: dict = {"views": views, "proposals_per_view": per_view, "torch_threads": torch.get_num_threads(),
                 "timing": "CPU seconds of this process (all threads): rates are per CPU second"}

    def timed(fn):  # noqa: ANN001, ANN202
        t = time.process_time()
        res = fn()
        return res, time.process_time() - t

    scenes = r.store.header["scenes_store"]
    checkers, setup = timed(lambda: [SceneMeshChecker(scenes, int(it["scene_index"])) for it in items])
    truth, s = timed(lambda: [c.collides(it["world_from_cam"] @ p) for c, it, p in zip(checkers, items, props,
                                                                                          strict=True)])
    n = views * per_view
    rows = {"fcl_full_mesh": {"what": "reference: Panda mesh vs full scene meshes, python-fcl, BVHs built once",
                              "per_cpu_second": n / s, "setup_cpu_s_per_scene": setup / views,
                              "colliding_share": float(np.mean(np.concatenate(truth)))}}

    def agreement(pred: list[np.ndarray]) -> float:
        return float(np.mean(np.concatenate([p == t[:len(p)] for p, t in zip(pred, truth, strict=True)])))

    thr = MFCMConfig().collision_thresh  # MFCM's threshold on its score (graspnet-baseline's default)
    mfcm_scores(items[0]["points"].astype(np.float64), pose_to_graspnet(props[0][:2], 0.08))  # warm-up (kernel load)
    res, s = timed(lambda: [mfcm_scores(it["points"].astype(np.float64), pose_to_graspnet(p, 0.08))
                            for it, p in zip(items, props, strict=True)])
    rows["mfcm"] = {"what": "graspnet-baseline's model-free collision detector (vectorised), 0.08 m opening",
                    "per_cpu_second": n / s, "agreement_with_fcl": agreement([x > thr for x in res])}
    prev, s_prev = timed(lambda: [_previous.mfcm_scores(it["points"].astype(np.float64), pose_to_graspnet(p, 0.08))
                                  for it, p in zip(items, props, strict=True)])
    rows["mfcm"].update(previous_per_cpu_second=n / s_prev, speedup_vs_previous=s_prev / s,
                        scores_identical_to_previous=bool(all(np.array_equal(a, b) for a, b in zip(res, prev,
                                                                                                      strict=True))))
    res, s = timed(lambda: [occlusion_scores(it["points"].astype(np.float64), pose_to_graspnet(p, 0.08), it["depth"],
                                             it["intrinsics"]) for it, p in zip(items, props, strict=True)])
    rows["occlusion_aware"] = {"what": "MFCM plus gripper volume hidden behind the observed depth",
                               "per_cpu_second": n / s, "agreement_with_fcl": agreement([x > thr for x in res])}
    for name, limit in (("cpu-small-fast", per_view), ("cpu-small", 48), ("cgn-baseline", 12)):
        torch.manual_seed(0)
        model = build_model(PRESETS[name])
        model.eval()
        classify(model, items[0]["points"], props[0][:2])  # warm-up
        res, s = timed(lambda m=model, k=limit: [classify(m, it["points"], p[:k]) for it, p in zip(items, props,
                                                                                                  strict=True)])
        rows[f"collision_graspnet_{name}"] = {
            "what": f"Collision-GraspNet {name}, untrained weights", "proposals": views * limit,
            "per_cpu_second": views * limit / s, "outputs": int(sum(len(x) for x in res))}
        if name == "cpu-small-fast":
            prev, s_prev = timed(lambda m=model: [_previous.classify_fast(m, it["points"], p) for it, p in
                                                  zip(items, props, strict=True)])
            rows[f"collision_graspnet_{name}"].update(
                previous_per_cpu_second=n / s_prev, speedup_vs_previous=s_prev / s,
                max_abs_probability_difference_vs_previous=float(max(np.abs(a - b).max() for a, b in
                                                                     zip(res, prev, strict=True))))
            rows[f"collision_graspnet_{name}"]["floor"] = _fast_floor(model, items, props)
    rep["checks"] = rows
    rep["fast_model_vs_mfcm"] = rows["collision_graspnet_cpu-small-fast"]["per_cpu_second"] / rows["mfcm"]["per_cpu_second"]
    rep["fast_vs_faithful_cgn_baseline"] = (rows["collision_graspnet_cpu-small-fast"]["per_cpu_second"]
                                            / rows["collision_graspnet_cgn-baseline"]["per_cpu_second"])
    rep["projection_1_8M_proposals_cpu_hours"] = {k: 1.8e6 / v["per_cpu_second"] / 3600 for k, v in rows.items()}
    write_report(out, rep)
    print(rep)


def _fast_floor(model: torch.nn.Module, items: list, props: list) -> dict:
    """The fast model's point MLP alone (folded, on neighbourhoods gathered outside the timing), and the
    exact k-NN alone: what one proposal costs at least."""
    from grasplab_models.collision.net import ANCHORS, anchor_points
    from grasplab_models.ops.pointnet2 import knn, points_in_frames

    per = model.cfg.k_neighbours // len(ANCHORS)
    locs, t_knn = [], 0.0
    for it, p in zip(items, props, strict=True):
        pts = np.asarray(it["points"], np.float32)
        anc = anchor_points(torch.from_numpy(p.astype(np.float32))).numpy().reshape(-1, 3)
        t = time.process_time()
        idx = knn(pts, anc, per).reshape(len(p), -1)
        t_knn += time.process_time() - t
        locs.append(torch.from_numpy(points_in_frames(pts, idx, p)))
    n = sum(len(x) for x in locs)
    with torch.no_grad():
        for x in locs:
            model(x)
        t = time.process_time()
        for x in locs:
            model(x)
        t_mlp = time.process_time() - t
    flop = 2 * model.cfg.k_neighbours * sum(a * b for a, b in zip((3, *model.cfg.fast_mlp[:-1]), model.cfg.fast_mlp,
                                                                    strict=True))
    peak = _sgemm_peak_gflop_per_s()
    at_peak = 1.0 / (flop / (peak * 1e9) + t_knn / n)
    return {"mlp_per_cpu_second": n / t_mlp, "knn_per_cpu_second": n / t_knn,
            "mlp_gflop_per_proposal": flop / 1e9, "mlp_gflop_per_s": flop * n / t_mlp / 1e9,
            "sgemm_peak_gflop_per_s": peak, "mlp_share_of_sgemm_peak": flop * n / t_mlp / 1e9 / peak,
            "proposals_per_cpu_second_with_the_mlp_at_sgemm_peak": at_peak,
            "what": "the point MLP alone and the exact k-NN alone; the core's best float32 matrix product "
                    "(torch.mm of 1024 x 1024 matrices, one thread, the best of 5); and the proposals per CPU "
                    "second if the MLP ran at that rate and the k-NN as measured: this model's bound with this k-NN"}


def _sgemm_peak_gflop_per_s(n: int = 1024, repeats: int = 5) -> float:
    """This core's float32 matrix-product rate, GFLOP per CPU second: torch.mm of two n x n matrices on
    one thread, the best of ``repeats`` timings of 8 products."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    torch.mm(a, b)
    best = 0.0
    for _ in range(repeats):
        t = time.process_time()
        for _ in range(8):
            torch.mm(a, b)
        best = max(best, 8 * 2 * n**3 / (time.process_time() - t) / 1e9)
    return best


if __name__ == "__main__":
    main(*sys.argv[1:])
