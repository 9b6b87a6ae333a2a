"""Benchmark: the evaluation's grasp NMS on large prediction files, against the reference's C++ NMS.

Writes reports/bench_nms.json. Rows are seeded GraspNet rows (distinct random scores, uniform
rotations, translations in a 0.3 m cube: a dense, worst-case-like prediction file) of 1e3 to 1e5
grasps (ties, which the reference orders arbitrarily, are tested against a greedy loop in
tests/integrity). Per size, CPU seconds of:

* ``ours``: ``grasplab_evaluation.geometry.grasp_nms`` (blocked greedy pass over KD-trees);
* ``reference``: graspnetAPI's ``grasp_nms.nms_grasp`` (C++), run in the venv of
  ``scripts/setup_graspnetapi.sh`` (it is built against numpy 1.x, so it runs in its own process;
  its CPU time is measured there, around the call only);
* ``naive``: the per-grasp numpy loop this module replaced (quadratic; up to 3e4 rows), labelled.

The kept grasps are checked to be the same rows for every method (the reference returns rows, so
they are compared as sets of rows).

Usage: ``python benchmarks/bench_nms.py [OUT.json]``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
REF_PY = os.environ.get("GRASPNETAPI_PYTHON", ".venv-graspnetapi/bin/python")
TRANSLATION, ROTATION = 0.03, np.pi / 6
SIZES = (1_000, 10_000, 30_000, 100_000)
NAIVE_UP_TO = 30_000

_REF = """
import sys, time, numpy as np
from grasp_nms import nms_grasp
rows = np.load(sys.argv[1])
t = time.process_time()
kept = nms_grasp(rows, float(sys.argv[3]), float(sys.argv[4]))
sec = time.process_time() - t
np.save(sys.argv[2], kept)
print(sec)
"""


def rows(n: int, seed: int) -> np.ndarray:
    from grasplab_core.sampling import random_rotations

    rng = np.random.default_rng(seed)
    r = np.zeros((n, 17))
    r[:, 0] = rng.random(n)  # distinct scores: the reference's std::sort orders ties arbitrarily
    r[:, 1], r[:, 2], r[:, 3] = 0.05, 0.02, 0.02
    r[:, 4:13] = random_rotations(n, np.pi, rng).reshape(n, 9)
    r[:, 13:16] = rng.uniform(-0.15, 0.15, (n, 3))
    r[:, 16] = -1
    return r


def naive_nms(r: np.ndarray, translation: float, rotation: float) -> np.ndarray:
    """The loop this module replaced (labelled naive): each kept grasp tests every later one."""
    n = len(r)
    order = np.argsort(-r[:, 0], kind="stable")
    t = r[order, 13:16]
    rot = r[order, 4:13].reshape(-1, 3, 3)
    alive = np.ones(n, bool)
    cos_thr = np.cos(rotation)
    for i in range(n):
        if not alive[i]:
            continue
        j = np.arange(i + 1, n)[alive[i + 1:]]
        near = np.linalg.norm(t[j] - t[i], axis=1) < translation
        if near.any():
            jj = j[near]
            cos = np.clip((np.einsum("ab,nab->n", rot[i], rot[jj]) - 1) / 2, -1.0, 1.0)
            alive[jj[cos > cos_thr]] = False
    return order[alive]


def reference(r: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Kept rows and CPU seconds of graspnetAPI's C++ NMS, or None without its venv."""
    if not Path(REF_PY).exists():
        return None
    with tempfile.TemporaryDirectory() as d:
        src, dst = Path(d) / "rows.npy", Path(d) / "kept.npy"
        np.save(src, r)
        out = subprocess.run([REF_PY, "-c", _REF, str(src), str(dst), str(TRANSLATION), str(ROTATION)],
                             capture_output=True, text=True, check=True)
        return np.load(dst), float(out.stdout.strip().splitlines()[-1])


def same_rows(a: np.ndarray, b: np.ndarray) -> bool:
    key = lambda x: sorted(map(tuple, np.round(x, 12)))  # noqa: E731
    return len(a) == len(b) and key(a) == key(b)


def main(out: str = "reports/bench_nms.json") -> None:
    from _report import write_report
    from grasplab_evaluation.geometry import grasp_nms

    grasp_nms(rows(100, seed=0), TRANSLATION, ROTATION)  # imports (scipy.spatial) outside the timing
    results = []
    for n in SIZES:
        r = rows(n, seed=n)
        t = time.process_time()
        ours = grasp_nms(r, TRANSLATION, ROTATION)
        row = {"rows": n, "kept": int(len(ours)), "ours_cpu_seconds": time.process_time() - t}
        ref = reference(r)
        if ref is not None:
            row["reference_cpu_seconds"] = ref[1]
            row["same_as_reference"] = same_rows(r[ours], ref[0])
        if n <= NAIVE_UP_TO:
            t = time.process_time()
            naive = naive_nms(r, TRANSLATION, ROTATION)
            row["naive_cpu_seconds"] = time.process_time() - t
            row["same_as_naive"] = bool(np.array_equal(naive, ours))
        results.append(row)
        print(json.dumps(row), flush=True)
    write_report(out, {"benchmark": "grasp NMS (0.03 m, 30 degrees) on dense random prediction files",
                       "baseline": "graspnetAPI 1.2.11 grasp_nms.nms_grasp (C++, its own process: CPU time around "
                                   "the call); naive = the replaced per-grasp numpy loop",
                       "results": results})


if __name__ == "__main__":
    main(*sys.argv[1:])
