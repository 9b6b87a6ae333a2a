"""Benchmark: Contact-GraspNet's PointNet++ ops against real reference implementations, and inference time.

Writes reports/bench_contact.json (through ``_report.write_report``). In this process, on the
same random 20000-point cloud, CPU time (``time.process_time``; torch on one thread), each op
against the implementation a user would otherwise call on a CPU, outputs compared:

* farthest point sampling (512 centres from point 0) vs Open3D's
  ``PointCloud.farthest_point_down_sample`` (C++): the same set of points must be chosen;
* ball query (r = 0.04 m, 64 samples, the first points in index order, padded with the first) vs
  scipy ``cKDTree.query_ball_point(..., return_sorted=True)`` (tree build included): identical
  index arrays;
* three-NN inverse-distance interpolation (4096 points from 512 centres, 64 channels) vs scipy
  ``cKDTree.query(k=3)`` with the same weights: the same neighbours, features within float32
  rounding.

Ours are pure PyTorch (no compiled ops) so they run batched on any device; on one CPU the
KD-tree references are faster, and the report says by how much. Then CPU seconds per
20000-point scene for inference with the ``thesis`` preset (2048 centres) and ``cpu-small``
(untrained weights: the time does not depend on them).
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
    from grasplab_models.contact_net import PRESETS, ContactGraspNet, predict_view
    from grasplab_models.pointnet2 import ball_query, farthest_point_sample, three_nn_interpolate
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

    rep["inference_cpu_seconds_per_scene"] = {}  # per preset
    for name in ("cpu-small", "thesis"):
        torch.manual_seed(0)
        model = ContactGraspNet(PRESETS[name])
        predict_view(model, x, 200, seed=0)  # warm-up
        with torch.no_grad():
            _, secs = _cpu(lambda m=model: predict_view(m, x, 200, seed=1), repeat=2)
        rep["inference_cpu_seconds_per_scene"][name] = secs
    write_report(out, rep)
    print(rep)


if __name__ == "__main__":
    main(*sys.argv[1:])
