"""Benchmark: Contact-GraspNet's PointNet++ ops against brute-force references, and inference time.

Writes reports/bench_contact.json. In this process, on the same random 20000-point clouds:
FPS (vectorised over the batch, one loop over samples) against a per-point numpy loop; ball query
(chunked cdist + top-k) against a per-centre numpy scan; three-NN interpolation against a
per-point argsort. Then seconds per 20000-point scene for inference with the `thesis` preset
(2048 centres) and `cpu-small` (untrained weights: the time does not depend on them). The
maintainer's figure for the TensorFlow original is ~0.2 s per scene on a GPU.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from grasplab_models.contact_net import PRESETS, ContactGraspNet, predict_view
from grasplab_models.pointnet2 import ball_query, farthest_point_sample, three_nn_interpolate


def _timed(f, repeat: int = 1) -> float:  # noqa: ANN001
    t = time.perf_counter()
    for _ in range(repeat):
        f()
    return (time.perf_counter() - t) / repeat


def main(out: str = "reports/bench_contact.json") -> None:
    rng = np.random.default_rng(0)
    x = rng.uniform(-0.3, 0.3, (20000, 3)).astype(np.float32)
    xt = torch.from_numpy(x)[None]
    rep: dict = {"points": 20000, "torch_threads": torch.get_num_threads()}

    npoint = 512
    ours = _timed(lambda: farthest_point_sample(xt, npoint))
    ref_n = 64  # the naive loop is slow: time 64 samples and scale linearly (it is O(npoint * N))

    def naive_fps() -> None:
        d = np.full(len(x), np.inf)
        last = 0
        for _ in range(ref_n):
            d = np.minimum(d, ((x - x[last]) ** 2).sum(1))
            last = int(d.argmax())

    naive = _timed(naive_fps) * npoint / ref_n
    rep["fps"] = {"centres": npoint, "ours_s": ours, "points_per_second": 20000 * npoint / ours,
                  "naive_loop_s": naive, "speedup": naive / ours}

    centres = xt[:, farthest_point_sample(xt, npoint)[0]]
    ours = _timed(lambda: ball_query(0.04, 64, xt, centres))
    ref_c = 32

    def naive_ball() -> None:
        for c in centres[0, :ref_c].numpy():
            inside = np.flatnonzero(((x - c) ** 2).sum(1) < 0.04 ** 2)[:64]
            np.concatenate([inside, np.full(64 - len(inside), inside[0] if len(inside) else 0)])

    naive = _timed(naive_ball) * npoint / ref_c
    rep["ball_query"] = {"centres": npoint, "nsample": 64, "ours_s": ours, "naive_loop_s": naive,
                         "speedup": naive / ours, "queries_per_second": npoint / ours}

    feats = torch.from_numpy(rng.normal(size=(1, npoint, 64)).astype(np.float32))
    unknown = xt[:, :4096]
    ours = _timed(lambda: three_nn_interpolate(unknown, centres, feats))
    ref_u = 256
    cn, fn = centres[0].numpy(), feats[0].numpy()

    def naive_nn() -> None:
        for u in x[:ref_u]:
            d = ((cn - u) ** 2).sum(1)
            j = np.argsort(d)[:3]
            w = 1 / (d[j] + 1e-8)
            (fn[j] * (w / w.sum())[:, None]).sum(0)

    naive = _timed(naive_nn) * 4096 / ref_u
    rep["three_nn"] = {"unknown": 4096, "known": npoint, "ours_s": ours, "naive_loop_s": naive,
                       "speedup": naive / ours, "points_per_second": 4096 / ours}

    for name in ("cpu-small", "thesis"):
        torch.manual_seed(0)
        model = ContactGraspNet(PRESETS[name])
        predict_view(model, x, 200, seed=0)  # warm-up
        with torch.no_grad():
            secs = _timed(lambda m=model: predict_view(m, x, 200, seed=1), repeat=2)
        rep[f"inference_{name}_seconds_per_scene"] = secs
    rep["reference_tf_gpu_seconds_per_scene"] = 0.2
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
