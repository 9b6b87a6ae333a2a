"""Stage timer of `evaluation ap` on a parity set (docs/eval_profile.md): CPU ms per frame per stage.

Each stage's function is wrapped with ``time.process_time``; the whole set runs through
``run.eval_group`` in this process (imports done first, outside the timing).

Usage: ``python benchmarks/profile_eval.py SET [DATA]`` (a set of ``parity_sets.py``, default under
data/parity).
"""

from __future__ import annotations

import collections
import sys
import time
import warnings
from collections.abc import Callable
from typing import Any

STAGES = (("sources", "_graspnet_model", "model loading (ply, voxels, sdf parse)"),
          ("sources", "read_annotation", "annotation xml + float32 poses"),
          ("table", "near", "table grid near the objects"),
          ("ap", "grasp_nms", "NMS"),
          ("ap", "nearest_points", "object assignment"),
          ("ap", "collision_and_empty", "collision / empty check"),
          ("bank", "contact_alphas", "force closure (SDF contacts, normals)"))


def main(name: str, data: str = "data/parity") -> None:
    import open3d  # noqa: F401  (imported before the timing, as the CLI has)
    import scipy.spatial  # noqa: F401
    import threadpoolctl  # noqa: F401
    from grasplab_evaluation import ap, run, sources
    from grasplab_evaluation.geometry import SdfBank
    from grasplab_evaluation.protocol import Protocol

    spent: dict[str, float] = collections.defaultdict(float)
    owners = {"sources": sources, "table": sources._Table, "ap": ap, "bank": SdfBank}

    def timed(f: Callable, label: str) -> Callable:
        def w(*a: Any, **k: Any) -> Any:
            t = time.process_time()
            r = f(*a, **k)
            spent[label] += time.process_time() - t
            return r
        return w

    for owner, attr, label in STAGES:
        setattr(owners[owner], attr, timed(getattr(owners[owner], attr), label))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = sources.GraspNetSource(f"{data}/{name}", "realsense", "test")
    t = time.process_time()
    frames = run.eval_group((src, f"{data}/{name}/dump", src.keys(), Protocol(), False))
    total = time.process_time() - t
    n = len(frames)
    print(f"{name}: {n} frames, {total:.2f} s CPU, {1e3 * total / n:.2f} ms/frame")
    for label, v in sorted(spent.items(), key=lambda kv: -kv[1]):
        print(f"  {label}: {1e3 * v / n:.2f} ms/frame ({100 * v / total:.0f} %)")
    rest = total - sum(spent.values())
    print(f"  rest (prediction file, crops, cuts, sorts, records): {1e3 * rest / n:.2f} ms/frame ({100 * rest / total:.0f} %)")


if __name__ == "__main__":
    main(*sys.argv[1:])
