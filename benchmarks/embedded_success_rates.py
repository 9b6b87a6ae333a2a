"""The embedded library's grasp success rates at the default (calibrated) physics.

Writes ``reports/embedded_success_rates.json``: the demo-sized pybullet_data library (the first 20
objects of each split, as ``pipelines/embedded_grasps.sh`` builds it), 64 sampled grasps per
object labelled by ``datagen grasps``, and the per-object success-rate distribution (median,
p10, p90, per split) with the labelling speed in labels per CPU-second per core.

Usage: embedded_success_rates.py [OUT] [--workers N] [--grasps N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", nargs="?", default=str(REPO / "reports" / "embedded_success_rates.json"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--grasps", type=int, default=64)
    ap.add_argument("--cache", default=str(REPO / "data" / "bench" / "embedded"))
    a = ap.parse_args()
    from dataclasses import asdict

    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.label import GraspsConfig, grasps_summary, label_library
    from grasplab_datagen.grasps.physics import PhysicsConfig
    from grasplab_datagen.objects.library import build_library

    cache = Path(a.cache)
    lib = cache / "library"
    build_library(LibraryConfig(source="pybullet", limit=20), lib, workers=a.workers)
    out = cache / f"grasps-{a.grasps}"
    label_library(GraspsConfig(library=str(lib), grasps_per_object=a.grasps), out, workers=a.workers)
    s = grasps_summary(out)
    rates = np.array([p["success_rate"] for p in s["per_object"]])
    write_report(a.out, {
        "what": "per-object success rate of sampled grasps on the embedded demo library, default physics",
        "library": "pybullet_data, first 20 objects of each split", "grasps_per_object": a.grasps,
        "objects": s["objects"], "grasps": s["grasps"], "physics": asdict(PhysicsConfig()),
        "success_rate_per_object": {"median": float(np.median(rates)), "p10": float(np.percentile(rates, 10)),
                                    "p90": float(np.percentile(rates, 90)), "mean": float(rates.mean())},
        "success_rate_by_split": s["success_rate_by_split"],
        "labels_per_cpu_second_per_core": s["grasps_simulated_per_second"],
        "failures": s["failures"],
    })
    r = rates
    print(f"{s['objects']} objects: success rate per object median {np.median(r):.3f} p10 {np.percentile(r, 10):.3f} "
          f"p90 {np.percentile(r, 90):.3f}; by split {s['success_rate_by_split']}; "
          f"{s['grasps_simulated_per_second']:.1f} labels per CPU-second")


if __name__ == "__main__":
    main()
