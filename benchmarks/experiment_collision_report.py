"""Collect the outputs of ``pipelines/experiment_collision.sh`` into one committed report.

Usage: ``python benchmarks/experiment_collision_report.py EXP_DIR OUT.json [PIPELINE ARGS...]``

Reads ``EXP_DIR/reports/collision/collision.json`` (every method on the same held-out samples),
``EXP_DIR/reports/refine-*/refine.json`` (one per search), the views store's identity and the
training runs' metrics, and writes ``OUT.json`` through ``_report.write_report`` (commit, CPU,
cores, load, command). Only measured fields: the thesis' numbers stay in
``grasplab_evaluation.thesis``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402


def collect(exp: Path) -> dict:
    from grasplab_core.store import open_store

    col = json.loads((exp / "reports" / "collision" / "collision.json").read_text())
    views = open_store(exp / "col-views.zarr")
    scenes = open_store(views.header["scenes_store"])
    out: dict = {"data": {"views_store": str(exp / "col-views.zarr"), "variant": views.header.get("variant"),
                          "views": views.n("views"), "scenes": scenes.n("scenes"),
                          "library": scenes.header.get("library")}, "methods": {}, "refinement": {}}
    for name, m in col.items():
        c, v = m["colliding"], m["valid"]
        out["methods"][name] = {
            "samples": m["samples"], "colliding_share": m["colliding_share"], "accuracy": m["accuracy"],
            "auroc": m["auroc"], "precision_colliding": c["precision"], "recall_colliding": c["recall"],
            "precision_valid": v["precision"], "recall_valid": v["recall"],
            "colliding_precision_at_recall_0.75": c["precision_at_recall_0.75"],
            "ci95_accuracy": (m.get("ci95") or {}).get("accuracy"), "source": m.get("source")}
    for d in sorted((exp / "reports").glob("refine-*")):
        r = json.loads((d / "refine.json").read_text())
        succ = max(int(r["successful"]), 1)
        out["refinement"][d.name.removeprefix("refine-")] = {
            **{k: r[k] for k in ("attempted", "successful", "non_colliding", "still_grasping", "fully_valid")},
            "fully_valid_of_attempted": r["fully_valid"] / max(int(r["attempted"]), 1),
            "fully_valid_of_successful": r["fully_valid"] / succ,
            "settings": r.get("settings"), "rescued_of_truly_colliding": r["rates"].get("rescued_of_truly_colliding")}
    first = next(iter(col.values()))
    out["data"]["held_out_samples"] = first["samples"]
    return out


def main(exp: str, out: str, *pipeline_args: str) -> None:
    rep = collect(Path(exp))
    command = ["bash", "pipelines/experiment_collision.sh", *pipeline_args] if pipeline_args else None
    write_report(out, rep, command)
    print(json.dumps({k: rep[k] for k in ("data", "refinement")}, indent=2, default=str))


if __name__ == "__main__":
    main(*sys.argv[1:])
