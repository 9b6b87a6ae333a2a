"""Benchmark: Contact-GraspNet's PointNet++ ops against real reference implementations, and inference time.

Writes reports/bench_contact.json (through ``_report.write_report``). In this process, on the
same random 20000-point cloud, CPU time (``time.process_time``; torch on one thread), each op
against the implementation a user would otherwise call on a CPU and against the previous version
of ours (``benchmarks/_previous.py``: tensor-op loops), outputs compared:

* farthest point sampling (512 centres from point 0) vs Open3D's
  ``PointCloud.farthest_point_down_sample`` (C++): the same set of points must be chosen;
* ball query (r = 0.04 m, 64 samples, the first points in index order, padded with the first) vs
  scipy ``cKDTree.query_ball_point(..., return_sorted=True)`` (tree build included): identical
  index arrays; and the fused query of a whole set-abstraction layer (the thesis' three radii);
* three-NN inverse-distance interpolation (4096 points from 512 centres, 64 channels) vs scipy
  ``cKDTree.query(k=3)`` with the same weights: the same neighbours, features within float32
  rounding.

Then CPU seconds per 20000-point view (a rendered view of ``data/bench/col-views.zarr`` when
present, else the random cloud) for ``predict_view`` with the ``thesis`` preset (2048 centres)
and ``cpu-small``, untrained weights (the time does not depend on them): the current version on
one thread (CPU time) and on two (CPU time and wall time: the issue's "on 2 CPU cores"), and the
previous version (tensor-op FPS and ball query, the conv-BN path at inference) on one thread,
with the largest difference of their outputs. The floor: the seconds of the set-abstraction
matmuls alone (the folded MLPs on the gathered groups) and their GFLOP/s.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402


def _cpu(f, repeat: int = 3):  # noqa: ANN001, ANN202
    """(result, median CPU seconds over ``repeat`` runs)."""
    times, out = [], None
    for _ in range(repeat):
        t = time.process_time()
        out = f()
        times.append(time.process_time() - t)
    return out, float(np.median(times))


def main(out: str = "reports/bench_contact.json") -> None:
    import open3d as o3d
    from grasplab_models.ops.pointnet2 import ball_query, farthest_point_sample, three_nn_interpolate
    from scipy.spatial import cKDTree

    torch.set_num_threads(1)  # per core: with more threads, OpenMP's spin-waits on a shared machine count as CPU
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.3, 0.3, (20000, 3)).astype(np.float32)
    xt = torch.from_numpy(x)[None]
    rep: dict = {"points": 20000, "torch_threads": torch.get_num_threads(),
                 "timing": "CPU seconds of this process (torch on one thread), median of 3 runs"}

    npoint = 512
    idx, ours = _cpu(lambda: farthest_point_sample(xt, npoint)[0].numpy())
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(x.astype(np.float64)))
    sel, ref = _cpu(lambda: np.asarray(pc.farthest_point_down_sample(npoint, 0).points))
    _, sel_idx = cKDTree(x.astype(np.float64)).query(sel)
    rep["fps"] = {"centres": npoint, "reference": f"open3d {o3d.__version__} PointCloud.farthest_point_down_sample",
                  "ours_cpu_s": ours, "reference_cpu_s": ref, "ours_speed_vs_reference": ref / ours,
                  "same_points_chosen": bool(np.array_equal(np.sort(sel_idx), np.sort(idx)))}

    centres = xt[:, farthest_point_sample(xt, npoint)[0]]
    c_np = centres[0].numpy()
    got, ours = _cpu(lambda: ball_query(0.04, 64, xt, centres)[0].numpy())

    def scipy_ball() -> np.ndarray:
        lists = cKDTree(x).query_ball_point(c_np, 0.04, return_sorted=True)
        res = np.zeros((len(lists), 64), np.int64)
        for i, li in enumerate(lists):  # scipy returns ragged lists: pad as the op does
            li = li[:64]
            res[i, :len(li)] = li
            res[i, len(li):] = li[0] if li else 0
        return res

    want, ref = _cpu(scipy_ball)
    rep["ball_query"] = {"centres": npoint, "radius": 0.04, "nsample": 64,
                         "reference": "scipy cKDTree.query_ball_point(return_sorted=True), tree build included",
                         "ours_cpu_s": ours, "reference_cpu_s": ref, "ours_speed_vs_reference": ref / ours,
                         "identical_indices": bool(np.array_equal(got, want))}

    feats = torch.from_numpy(rng.normal(size=(1, npoint, 64)).astype(np.float32))
    unknown = xt[:, :4096]
    got, ours = _cpu(lambda: three_nn_interpolate(unknown, centres, feats)[0].numpy())
    f_np = feats[0].numpy()

    def scipy_nn() -> tuple[np.ndarray, np.ndarray]:
        d, j = cKDTree(c_np).query(unknown[0].numpy(), k=3)
        w = 1.0 / (d ** 2 + 1e-8)
        w /= w.sum(1, keepdims=True)
        return (f_np[j] * w[..., None]).sum(1), j

    (want, j), ref = _cpu(scipy_nn)
    d2 = torch.cdist(unknown, centres)[0] ** 2
    ours_j = torch.topk(d2, 3, dim=-1, largest=False).indices.numpy()
    rep["three_nn"] = {"unknown": 4096, "known": npoint, "channels": 64,
                       "reference": "scipy cKDTree.query(k=3), the same inverse squared-distance weights",
                       "ours_cpu_s": ours, "reference_cpu_s": ref, "ours_speed_vs_reference": ref / ours,
                       "same_neighbours": bool(np.array_equal(np.sort(ours_j, 1), np.sort(j, 1))),
                       "max_abs_feature_difference": float(np.abs(got - want).max())}

    view = _bench_view(x)
    rep["view"] = view["what"]
    v = view["points"]
    rep["ball_query_fused_layer"] = _fused_layer(torch.from_numpy(v - v.mean(0))[None])
    rep["inference_cpu_seconds_per_scene"] = {}  # per preset: the current version, one thread
    rep["inference"] = {}
    for name in ("cpu-small", "thesis"):
        rep["inference"][name] = row = _inference(name, view["points"])
        rep["inference_cpu_seconds_per_scene"][name] = row["current_cpu_s_1_thread"]
    torch.set_num_threads(1)
    rep["floor_sa_matmuls"] = _sa_matmul_floor(view["points"])
    write_report(out, rep)
    print(rep)


def _bench_view(fallback: np.ndarray) -> dict:
    """A rendered 20000-point view (denser neighbourhoods than a random cube), or the random cloud."""
    path = Path("data/bench/col-views.zarr")
    if path.exists():
        from grasplab_core.reader import ViewReader

        return {"points": np.asarray(ViewReader(path)[0]["points"], np.float32),
                "what": "view 0 of data/bench/col-views.zarr (rendered by bench_render.py)"}
    return {"points": fallback, "what": "the random 20000-point cloud (data/bench/col-views.zarr missing)"}


def _fused_layer(xt: torch.Tensor) -> dict:
    """The ball queries of one thesis SA1 layer (2048 centres, radii 0.02/0.04/0.08, 32/64/128 samples)."""
    import _previous
    from grasplab_models.ops.pointnet2 import ball_query_multi, farthest_point_sample

    c = xt[:, farthest_point_sample(xt, 2048)[0]]
    radii, ns = [0.02, 0.04, 0.08], [32, 64, 128]
    got, cur = _cpu(lambda: ball_query_multi(radii, ns, xt, c))
    want, prev = _cpu(lambda: [_previous.ball_query(r, k, xt, c) for r, k in zip(radii, ns, strict=True)], repeat=1)
    same = [bool(torch.equal(a, b)) for a, b in zip(got, want, strict=True)]
    return {"centres": 2048, "radii": radii, "nsamples": ns, "current_cpu_s": cur, "previous_cpu_s": prev,
            "speedup_vs_previous": prev / cur, "identical_indices_per_radius": same,
            "note": "the current test is the CUDA op's exact (dx^2 + dy^2) + dz^2 < r^2; the previous one "
                    "squared torch.cdist, which differs within float rounding of the sphere"}


def _inference(name: str, pts: np.ndarray) -> dict:
    """CPU (and wall) seconds of predict_view, current and previous version, and their output difference."""
    import _previous
    from grasplab_models.contact.net import PRESETS, ContactGraspNet, predict_view

    torch.manual_seed(0)
    model = ContactGraspNet(PRESETS[name]).eval()
    row: dict = {}
    with torch.no_grad():
        for threads in (1, 2):
            torch.set_num_threads(threads)
            predict_view(model, pts, 2048, seed=0)  # warm-up (kernels compiled or loaded, caches)
            w = time.perf_counter()
            cur, secs = _cpu(lambda m=model: predict_view(m, pts, 2048, seed=1), repeat=3)
            row[f"current_cpu_s_{threads}_thread{'s' if threads > 1 else ''}"] = secs
            row[f"current_wall_s_{threads}_thread{'s' if threads > 1 else ''}"] = (time.perf_counter() - w) / 3
        torch.set_num_threads(1)
        with _previous.previous_pointnet2():
            prev, psecs = _cpu(lambda m=model: predict_view(m, pts, 2048, seed=1), repeat=1)
    row["previous_cpu_s_1_thread"] = psecs
    row["speedup_vs_previous_1_thread"] = psecs / row["current_cpu_s_1_thread"]
    n = min(len(cur["score"]), len(prev["score"]))
    row["same_grasp_count"] = len(cur["score"]) == len(prev["score"])
    row["max_abs_difference"] = {k: float(np.abs(cur[k][:n] - prev[k][:n]).max()) if n else 0.0
                                 for k in ("score", "contact", "cam_from_grasp", "contact_width")}
    return row


def _sa_matmul_floor(pts: np.ndarray) -> dict:
    """The set-abstraction layers' folded matmuls of one thesis forward pass, timed alone (their
    gathered inputs prepared outside the timing): the arithmetic no index op can remove."""
    from grasplab_models.contact.net import PRESETS, ContactGraspNet
    from grasplab_models.ops import pointnet2 as P

    torch.manual_seed(0)
    model = ContactGraspNet(PRESETS["thesis"]).eval()
    xyz = torch.from_numpy(pts - pts.mean(0))[None]
    work, flops = [], 0
    with torch.no_grad():
        feats = None
        for sa in model.sas:
            idx_c = P.farthest_point_sample(xyz, sa.npoint)
            centres = P.gather(xyz, idx_c)
            for r, k, mlp in zip(sa.radii, sa.nsamples, sa.mlps, strict=True):
                layers = P._folded(mlp)
                idx = P.ball_query(r, k, xyz, centres)
                w1, b1 = layers[0]
                pp = xyz[0] @ w1[:, :3].t() + b1
                if feats is not None:
                    pp = pp + feats[0] @ w1[:, 3:].t()
                h1 = torch.relu(pp[idx[0].reshape(-1)].view(-1, k, pp.shape[1]) - (centres[0] @ w1[:, :3].t())[:, None])
                work.append((layers[1:], h1.contiguous()))
                flops += 2 * h1.shape[0] * k * sum(w.shape[0] * w.shape[1] for w, _ in layers[1:])
            _, feats = sa(xyz, feats)
            xyz = centres

        def run() -> None:
            for layers, h1 in work:
                P.grouped_mlp_max(layers, h1)

        run()
        _, secs = _cpu(run, repeat=3)
    return {"what": "SA layers 2-3 of every scale, folded, on the gathered groups (first layer per point, "
                    "outside), one thread", "cpu_s": secs, "gflop": flops / 1e9, "gflop_per_s": flops / 1e9 / secs}


if __name__ == "__main__":
    main(*sys.argv[1:])
