"""AP with per-view confidence intervals, where the predicted grasps land, and score calibration.

The library part of the learning reports (issue 23): :func:`evaluate_predictions` scores one prediction
folder on our views store with the evaluation package's own per-frame AP (its mean over frames is the
``evaluation ap`` figure, AP being linear in the frames' precisions), and adds

* the 95 % confidence interval of the mean over views (Student t over the per-view APs);
* where the grasps land: the share of predicted grasp points (the grasp point between the finger pads)
  whose nearest observed point lies on the support (instance 0) rather than on an object, over all
  predictions and over the 50 best-scored (what AP looks at);
* why the evaluated grasps (the protocol's top 10 per object after NMS) fail: the shares that
  collide with the scene and that hold no object points between the fingers;
* score calibration: the evaluated grasps binned by predicted score, with the share that succeed
  (not colliding, not empty, force closure for some friction of the protocol).

Usage (a JSON spec of rows): python benchmarks/learning_eval.py OUT.json SPEC.json
SPEC: {"what": ..., "rows": [{"name": ..., "predictions": DIR, "data": VIEWS.zarr, "split": ..., ...}]}
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

SCORE_BINS = (0.0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0001)


def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """``(mean, lo, hi)``: the Student-t confidence interval of the mean of ``x``."""
    from scipy import stats

    x = np.asarray(x, np.float64)
    m = float(x.mean()) if len(x) else 0.0
    if len(x) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - h, m + h


def grasp_points(f: Any) -> np.ndarray:
    """(G, 3) the point between the finger pads of each predicted grasp, camera frame."""
    from grasplab_core.gripper import PAD_DEPTH

    pose = np.asarray(f["cam_from_grasp"], np.float64)
    return pose[:, :3, 3] + PAD_DEPTH * pose[:, :3, 2] if len(pose) else np.zeros((0, 3))


def evaluate_predictions(predictions: str | Path, data: str | Path, top: int = 50) -> dict[str, Any]:
    """Per-view AP, its CI, landing shares and calibration of one prediction folder (see module doc)."""
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.reader import ViewReader
    from grasplab_evaluation.protocol import Protocol
    from grasplab_evaluation.run import eval_frames
    from grasplab_evaluation.sources import EmbeddedSource
    from scipy.spatial import cKDTree

    src, proto = EmbeddedSource(str(data)), Protocol()
    frames = eval_frames(src, str(predictions), src.keys(), proto, True)
    ap = np.array([100 * float(np.mean(f["precision"])) for f in frames])
    r = ViewReader(data)
    on_support_all, on_support_top, n_grasps = [], [], []
    conf, ok, col, emp = [], [], [], []
    for f in frames:
        v = r[int(f["key"])]
        z = read_artefact(src.prediction_path(str(predictions), f["key"]), "grasps")
        g = grasp_points(z)
        n_grasps.append(len(g))
        if len(g):
            _, j = cKDTree(v["points"]).query(g)
            sup = v["point_instance"][j] == 0
            order = np.argsort(-np.asarray(z["score"]), kind="stable")[:top]
            on_support_all.append(float(sup.mean()))
            on_support_top.append(float(sup[order].mean()))
        d = f["details"]
        ev = np.asarray(d["rank"]) >= 0
        conf.append(np.asarray(d["confidence"])[ev])
        col.append((np.asarray(d["collision"]) == 1)[ev])
        emp.append((np.asarray(d["empty"]) == 1)[ev])
        ok.append(((np.asarray(d["collision"]) == 0) & (np.asarray(d["empty"]) == 0) & (np.asarray(d["min_mu"]) > 0))[ev])
    conf_a, ok_a = (np.concatenate(conf), np.concatenate(ok)) if conf else (np.zeros(0), np.zeros(0, bool))
    bins = []
    for lo, hi in zip(SCORE_BINS[:-1], SCORE_BINS[1:], strict=True):
        m = (conf_a >= lo) & (conf_a < hi)
        bins.append({"score_from": lo, "score_to": min(hi, 1.0), "grasps": int(m.sum()),
                     "success_share": float(ok_a[m].mean()) if m.any() else None})
    m, lo, hi = mean_ci(ap)
    scenes = sorted({src.group_of(f["key"]) for f in frames})
    return {"AP": m, "AP_ci95": [lo, hi], "AP_per_view": ap.tolist(), "views": len(frames), "scenes": len(scenes),
            "grasps_per_view": float(np.mean(n_grasps)) if n_grasps else 0.0,
            "support_share_of_grasps": float(np.mean(on_support_all)) if on_support_all else None,
            f"support_share_of_top{top}": float(np.mean(on_support_top)) if on_support_top else None,
            "evaluated_grasps": int(len(conf_a)), "evaluated_success_share": float(ok_a.mean()) if len(ok_a) else None,
            "evaluated_colliding_share": float(np.concatenate(col).mean()) if len(conf_a) else None,
            "evaluated_empty_share": float(np.concatenate(emp).mean()) if len(conf_a) else None,
            "calibration": bins}


def main(argv: list[str]) -> None:
    from _report import write_report

    out, spec = argv[0], json.loads(Path(argv[1]).read_text())
    rows = []
    for row in spec["rows"]:
        res = evaluate_predictions(row["predictions"], row["data"])
        rows.append({**row, **res})
        print(f"{row['name']} [{row.get('split')}]: AP {res['AP']:.2f} (95% CI {res['AP_ci95'][0]:.2f}-"
              f"{res['AP_ci95'][1]:.2f}) over {res['views']} views of {res['scenes']} scenes")
    write_report(out, {**{k: v for k, v in spec.items() if k != "rows"}, "rows": rows},
                 ["python", "benchmarks/learning_eval.py", *argv])


if __name__ == "__main__":
    main(sys.argv[1:])
