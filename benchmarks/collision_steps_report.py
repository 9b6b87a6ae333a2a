"""Report: held-out accuracy of the fast Collision-GraspNet (``cpu-small-fast``) against training steps.

Issue 23 asks for >= 0.95 accuracy on the held-out COL split. This report collects the evaluation
package's own metrics (``evaluation collision``'s ``collision.json``, with the 95 % interval of the
accuracy) of one training run tested after several step counts (the run resumed to each count: the
learning rate decays with the samples seen, not with the planned steps, so a resumed run is the
same schedule as a longer one), next to the analytic checks on the same held-out samples.

How the inputs are made (pipelines/experiment_collision.sh's first stages, the benchmark library):

    datagen scenes --variant col --scenes 160 --library data/bench/library --grasps data/bench/grasps --out EXP/col
    datagen render --dataset EXP/col --views-per-scene 2 --depth-noise --out EXP/col-views.zarr
    models train --preset cpu-small-fast --data EXP/col-views.zarr --out EXP/runs/fast --steps N   (N = 500, 2000, ...)
        (after each: cp EXP/runs/fast/test.npz EXP/curve/steps-N.npz)
    models filter --method mfcm --data EXP/col-views.zarr --out EXP/curve/mfcm.npz
    evaluation collision --results steps-500=EXP/curve/steps-500.npz ... --results mfcm=EXP/curve/mfcm.npz --out EXP/curve/eval

Usage: python benchmarks/collision_steps_report.py OUT.json COLLISION.json VIEWS.zarr [COLLISION.json VIEWS.zarr ...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402


def _store(collision_json: str, views: str) -> dict:
    """One views store's rows: every results name of its ``collision.json`` with the accuracy and its interval."""
    from grasplab_core.reader import ViewReader

    rep = json.loads(Path(collision_json).read_text())
    rows = {}
    for name, m in rep.items():
        row = {"accuracy": m["accuracy"], "accuracy_ci95": m.get("ci95", {}).get("accuracy"), "auroc": m.get("auroc"),
               "colliding": m.get("colliding"), "valid": m.get("valid"), "samples": m.get("samples"),
               "analytic": m.get("analytic", False)}
        if name.startswith("steps-"):
            row["steps"] = int(name.split("-", 1)[1])
        rows[name] = row
    learned = sorted((v for v in rows.values() if "steps" in v), key=lambda v: v["steps"])
    return {"views_store": views, "views": len(ViewReader(views)), "source": collision_json, "results": rows,
            "curve": [{"steps": v["steps"], "accuracy": v["accuracy"], "accuracy_ci95": v["accuracy_ci95"]}
                      for v in learned]}


def main(out: str, pairs: list[str]) -> None:
    stores = [_store(pairs[i], pairs[i + 1]) for i in range(0, len(pairs), 2)]
    write_report(out, {
        "what": "held-out accuracy of Collision-GraspNet cpu-small-fast (batch 64) after N training steps, one run "
                "resumed to each N, per COL views store (2 views per scene, depth noise, the benchmark library "
                "data/bench of benchmarks/bench_fixtures.py); analytic checks on the same held-out samples",
        "stores": stores,
    })
    for st in stores:
        for v in st["curve"]:
            print(f"{st['views']} views, steps {v['steps']:6d}: accuracy {v['accuracy']:.3f}")


if __name__ == "__main__":
    if len(sys.argv) < 4 or len(sys.argv) % 2:
        sys.exit(__doc__.strip().splitlines()[-1])
    main(sys.argv[1], sys.argv[2:])
