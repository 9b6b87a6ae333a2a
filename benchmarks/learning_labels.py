"""Positive-label density and what the grasp generators see of a view, per input option.

For each views store: the share of the rendered points on the support's top, on its sides (below the
top) and on the objects; the positive points (a ground-truth contact within 5 mm) per view; and, for
each input option of :func:`grasplab_models.data.view_input` (the reference's uniform 20000 / our
CPU 4096 points in the camera frame, or the support plane's frame with a cap on the support's share
and the sides left out), the positive share of the input points and the positive centres among the
first set-abstraction layer's farthest-point-sampled centres (what the losses see).

Usage: python benchmarks/learning_labels.py OUT.json NAME=VIEWS.zarr ... [--views 32]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

OPTIONS = {  # name: (points, centres, frame, support_share, drop_below)
    "camera-20000": (20000, 2048, "camera", None, False),
    "camera-4096": (4096, 512, "camera", None, False),
    "plane-4096-share0.2-nosides": (4096, 512, "plane", 0.2, True),
    "plane-2048-share0.2-nosides": (2048, 256, "plane", 0.2, True),
}


def measure(path: str, views: int) -> dict:
    import torch
    from grasplab_core.reader import ViewReader
    from grasplab_models.data import plane_frame, view_input
    from grasplab_models.ops.pointnet2 import farthest_point_sample

    r = ViewReader(path)
    n = min(views, len(r))
    rows: dict[str, list] = {"top": [], "sides": [], "objects": [], "positive": [], "grasps": []}
    opt: dict[str, dict[str, list]] = {k: {"input_positive": [], "centre_positive": [], "centres_positive_n": []}
                                       for k in OPTIONS}
    for i in range(n):
        v = r[i]
        p, pg = v["points"], v["point_grasp"]
        _, h = plane_frame(p, seed=i)
        rows["top"].append(float((np.abs(h) <= 0.005).mean()))
        rows["sides"].append(float((h < -0.005).mean()))
        rows["objects"].append(float((h > 0.005).mean()))
        rows["positive"].append(int((pg >= 0).sum()))
        rows["grasps"].append(len(v["grasps"]["contact_width"]))
        for k, (npts, m, frame, share, drop) in OPTIONS.items():
            idx, t = view_input(p, npts, np.random.default_rng(i), frame, share, drop, seed=i)
            x = p[idx] @ t[:3, :3].T + t[:3, 3]
            pos = pg[idx] >= 0
            c = farthest_point_sample(torch.from_numpy(np.ascontiguousarray(x, np.float32))[None], m)[0].numpy()
            opt[k]["input_positive"].append(float(pos.mean()))
            opt[k]["centre_positive"].append(float(pos[c].mean()))
            opt[k]["centres_positive_n"].append(int(pos[c].sum()))
    out = {"views": n, "points_per_view": int(len(r[0]["points"])),
           "share_support_top": float(np.mean(rows["top"])), "share_support_sides": float(np.mean(rows["sides"])),
           "share_objects": float(np.mean(rows["objects"])),
           "positive_points_per_view": float(np.mean(rows["positive"])),
           "positive_share": float(np.mean(rows["positive"])) / len(r[0]["points"]),
           "grasps_per_view": float(np.mean(rows["grasps"])),
           "inputs": {k: {"points": OPTIONS[k][0], "centres": OPTIONS[k][1],
                          "positive_share_of_input": float(np.mean(o["input_positive"])),
                          "positive_share_of_centres": float(np.mean(o["centre_positive"])),
                          "positive_centres_per_view": float(np.mean(o["centres_positive_n"]))}
                      for k, o in opt.items()}}
    return out


def main(argv: list[str]) -> None:
    from _report import write_report

    out, views, stores = argv[0], 32, []
    rest = argv[1:]
    if "--views" in rest:
        j = rest.index("--views")
        views = int(rest[j + 1])
        rest = rest[:j] + rest[j + 2:]
    for a in rest:
        name, path = a.split("=", 1)
        stores.append((name, path))
    t0 = time.process_time()
    data = {"what": "positive-label density per view and what each input option shows the grasp generators",
            "stores": {name: {"path": path, **measure(path, views)} for name, path in stores},
            "cpu_seconds": time.process_time() - t0}
    write_report(out, data, ["python", "benchmarks/learning_labels.py", *argv])


if __name__ == "__main__":
    main(sys.argv[1:])
