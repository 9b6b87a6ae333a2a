"""Benchmark: our GraspNet-1Billion AP evaluator against graspnetAPI 1.2.11, per scene and per grasp.

Writes reports/bench_eval.json. The parity sets of ``parity_sets.py`` (GraspNet-1Billion-layout
roots written by grasplab's own code: 1 to 12 objects per scene, 10 to 1000 predictions per frame,
widths at the 0.1 clip, NMS twins, grasps pushed into the objects and the table, random poses) are
evaluated by both evaluators on the same files, each single-process:

* graspnetAPI in the separate venv of scripts/setup_graspnetapi.sh: its own ``eval_scene`` with
  its functions wrapped to log the per-grasp record (``graspnet_ref_eval.py record``; the CPU time
  of that run), and on the sets of ``PLAIN_TIMED`` once more untouched (``time``: its CPU time is
  the one compared there, and the results must be the same as with the wrappers);
* ours through ``grasplab_evaluation.run.eval_group`` with the per-grasp record (CPU time with
  the model caches emptied first, so model loading is included for both).

Per scene: both APs and their difference; per grasp: the share of grasps with identical scores
(over the union of the grasps either evaluator checked), and every differing grasp with the first
step where the two records part (NMS, object, cut, collision, empty, min mu).

Usage: ``python benchmarks/bench_eval.py [OUT.json] [SET ...]``; ``BENCH_EVAL_REUSE=1`` reuses the
reference outputs already in ``data/parity/ref`` (they are slow: about a second per frame).
``python benchmarks/bench_eval.py --readme`` rewrites the README's evaluation figure from the report.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
REF_PY = os.environ.get("GRASPNETAPI_PYTHON", ".venv-graspnetapi/bin/python")
DATA = Path(os.environ.get("BENCH_EVAL_DATA", "data/parity"))
MU = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
PLAIN_TIMED = ("obj6_p50", "obj1_p10", "edge_obj4_p100", "obj12_p150", "obj12_p1000")  # timed untouched too


def run_ours(root: Path, scenes: list[int]) -> tuple[list[dict], float]:
    """Our evaluator on every frame of ``scenes`` with the per-grasp record; (frames, CPU seconds)."""
    import warnings

    from grasplab_evaluation import sources
    from grasplab_evaluation.protocol import Protocol
    from grasplab_evaluation.run import eval_group

    sources._graspnet_model.cache_clear()
    sources._mesh.cache_clear()
    t = time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        src = sources.GraspNetSource(str(root), "realsense", "test")
    frames = eval_group((src, str(root / "dump"), src.keys(), Protocol(), True))
    return frames, time.process_time() - t


def run_reference(mode: str, root: Path, scenes: list[int], out: Path) -> dict:
    """graspnetAPI in its venv (``time`` or ``record``); the npz it wrote, as a dict."""
    if not (os.environ.get("BENCH_EVAL_REUSE") and out.exists()):
        from grasplab_core.files import atomic_path

        with atomic_path(out) as tmp:
            subprocess.run([REF_PY, str(Path(__file__).parent / "graspnet_ref_eval.py"), mode, str(root),
                            str(root / "dump"), "realsense", str(tmp), *map(str, scenes)], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


def _ours_records(frames: list[dict]) -> dict[int, dict]:
    """frame number (scene * 1000 + annotation) -> our record: survivors {row: object}, evaluated {row: (...)}."""
    out = {}
    for f in frames:
        s, a = (int(x) for x in f["key"].split("/"))
        d = f["details"]
        surv = d["stage"] >= 1
        ev = d["stage"] == 3
        out[s * 1000 + a] = {
            "survivors": dict(zip(d["row"][surv].tolist(), d["object"][surv].tolist(), strict=True)),
            "evaluated": {int(r): (int(o), bool(c), bool(e), float(m)) for r, o, c, e, m in
                          zip(d["row"][ev], d["object"][ev], d["collision"][ev], d["empty"][ev], d["min_mu"][ev],
                              strict=True)},
            "precision": f["precision"]}
    return out


def _ref_records(z: dict) -> dict[int, dict]:
    out: dict[int, dict] = {}
    for f, row, obj in z["survivors"]:
        out.setdefault(int(f), {"survivors": {}, "evaluated": {}})["survivors"][int(row)] = int(obj)
    for f, row, obj, coll, empty, score in z["evaluated"]:
        out.setdefault(int(f), {"survivors": {}, "evaluated": {}})["evaluated"][int(row)] = (
            int(obj), bool(coll), bool(empty), float(score))
    return out


def first_difference(row: int, ours: dict, ref: dict) -> str:
    """The first protocol step where the two records of one grasp part."""
    so, sr = row in ours["survivors"], row in ref["survivors"]
    if so != sr:
        return "nms"
    if so and ours["survivors"][row] != ref["survivors"][row]:
        return "object"
    eo, er = ours["evaluated"].get(row), ref["evaluated"].get(row)
    if (eo is None) != (er is None):
        return "cut"
    if eo is None:
        return ""
    for name, i in (("collision", 1), ("empty", 2), ("min_mu", 3)):
        if eo[i] != er[i]:
            return name
    return ""


def compare(name: str, frames: list[dict], ref_rec: dict, ref_res: np.ndarray, scenes: list[int]) -> dict:
    """Per-scene AP of both, per-grasp identity and every differing grasp."""
    ours = _ours_records(frames)
    ref = _ref_records(ref_rec)
    per_scene, diffs = [], []
    for si, s in enumerate(scenes):
        keys = sorted(k for k in ours if k // 1000 == s)
        p_ours = np.stack([ours[k]["precision"] for k in keys])
        p_ref = ref_res[si][: len(keys)]
        union = same = 0
        for k in keys:
            o, r = ours[k], ref.get(k, {"survivors": {}, "evaluated": {}})
            rows = set(o["evaluated"]) | set(r["evaluated"])
            union += len(rows)
            for row in sorted(rows):
                eo, er = o["evaluated"].get(row), r["evaluated"].get(row)
                if eo is not None and er is not None and eo[3] == er[3]:
                    same += 1
                    continue
                where = first_difference(row, o, r)
                diffs.append({"set": name, "frame": f"{s:04d}/{k % 1000:04d}", "row": row, "first_difference": where,
                              "ours": None if eo is None else dict(zip(("object", "collision", "empty", "min_mu"), eo,
                                                                       strict=True)),
                              "graspnetAPI": None if er is None else dict(zip(("object", "collision", "empty",
                                                                               "min_mu"), er, strict=True))})
        outcomes = {"collision": 0, "empty": 0, "no_force_closure": 0, **{f"min_mu_{m}": 0 for m in MU}}
        for k in keys:
            for _, coll, empty, mu in ref.get(k, {"evaluated": {}})["evaluated"].values():
                key = "collision" if coll else "empty" if empty else "no_force_closure" if mu == -1 else f"min_mu_{mu}"
                outcomes[key] += 1
        per_scene.append({"scene": s, "frames": len(keys), "AP_graspnetAPI": 100 * float(p_ref.mean()),
                          "graspnetAPI_outcomes": outcomes,
                          "AP_ours": 100 * float(p_ours.mean()),
                          "AP_difference": 100 * float(p_ours.mean() - p_ref.mean()),
                          "frames_identical": int((np.abs(p_ours - p_ref).max(axis=(1, 2)) < 1e-12).sum()),
                          "grasps_compared": union, "grasps_identical": same,
                          "grasps_identical_percent": 100.0 * same / max(union, 1)})
    return {"per_scene": per_scene, "differences": diffs}


NO_AVX512 = "AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL"


def explain(root: Path, diffs: list[dict], out: Path) -> None:
    """Annotate each differing grasp (``min_mu`` differences) with graspnetAPI's score of it when its
    numpy runs without AVX-512 (``NPY_DISABLE_CPU_FEATURES``): where that equals ours, graspnetAPI's
    own verdict depends on the CPU (numpy's SVML arccos on AVX-512 vs libm's elsewhere)."""
    todo = [d for d in diffs if d["first_difference"] == "min_mu"]
    for d in diffs:
        d["explanation"] = "unexplained"
    if not todo:
        return
    req = out.with_suffix(".request.json")
    req.write_text(json.dumps([[int(d["frame"][:4]), int(d["frame"][5:]), d["row"], d["graspnetAPI"]["object"]]
                               for d in todo]))
    scores = {}
    for tag, env in (("avx512", {}), ("no_avx512", {"NPY_DISABLE_CPU_FEATURES": NO_AVX512})):
        dst = out.with_suffix(f".{tag}.json")
        subprocess.run([REF_PY, str(Path(__file__).parent / "graspnet_ref_eval.py"), "explain", str(root),
                        str(root / "dump"), "realsense", str(dst), str(req)], check=True, env={**os.environ, **env},
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        scores[tag] = [r["score"] for r in json.loads(dst.read_text())]
    for d, a, b in zip(todo, scores["avx512"], scores["no_avx512"], strict=True):
        d["graspnetAPI_min_mu_rerun"], d["graspnetAPI_min_mu_without_avx512"] = a, b
        if a == d["graspnetAPI"]["min_mu"] and b == d["ours"]["min_mu"] and a != b:
            d["explanation"] = ("graspnetAPI's own score depends on the CPU: with numpy's AVX-512 (SVML) arccos it "
                                f"is {a}, without AVX-512 (libm's arccos) {b}, as ours; a contact angle within an "
                                "ulp of atan(mu)")


def _old_grid(self, p: np.ndarray, o: np.ndarray) -> np.ndarray:  # the earlier evaluator: (p - origin) / res, float32
    g = (p.astype(np.float32).astype(np.float64) - self.origin[o]) / self.res[o][:, None]
    return g.astype(np.float32).astype(np.float64)


def _float64_pose(position: list[float], quaternion: list[float]) -> np.ndarray:  # the earlier evaluator's poses
    from grasplab_core.grasps import quaternion_matrix

    t = np.eye(4)
    t[:3, :3] = quaternion_matrix(np.asarray(quaternion, np.float64))
    t[:3, 3] = position
    return t


ABLATIONS = {
    "grid coordinates rounded to float32 (dexnet rounds only the object-frame point, then computes in float64)":
        ("geometry", "SdfBank", "to_grid", _old_grid),
    "object poses in float64 from the quaternion (graspnetAPI: Euler degrees and back, float32)":
        ("sources", None, "graspnet_pose", _float64_pose),
}


def ablations(root: Path, scenes: list[int], rec: dict) -> dict:
    """Where the earlier evaluator's upward bias came from: ours with one of its deviations put back at a time."""
    import importlib

    out = {}
    for what, (mod, cls, attr, fn) in ABLATIONS.items():
        owner = importlib.import_module(f"grasplab_evaluation.{mod}")
        owner = getattr(owner, cls) if cls else owner
        keep = getattr(owner, attr)
        setattr(owner, attr, fn)
        try:
            frames, _ = run_ours(root, scenes)
        finally:
            setattr(owner, attr, keep)
        c = compare("ablation", frames, rec, rec["res"], scenes)
        flips = {"fail_to_pass": 0, "pass_to_fail": 0, "other": 0}
        for d in c["differences"]:
            o, r = d["ours"], d["graspnetAPI"]
            k = "other"
            if o and r and (r["min_mu"] == -1) != (o["min_mu"] == -1):
                k = "fail_to_pass" if r["min_mu"] == -1 else "pass_to_fail"
            flips[k] += 1
        out[what] = {"AP_difference_per_scene": [s["AP_difference"] for s in c["per_scene"]],
                     "grasps_identical_percent": [s["grasps_identical_percent"] for s in c["per_scene"]],
                     "differing_grasps": flips}
    return out


def main(out: str = "reports/bench_eval.json", *names: str) -> None:
    from _report import write_report
    from parity_sets import SETS, library_fixture, write_set

    lib, grasps = library_fixture(DATA)
    refdir = DATA / "ref"
    refdir.mkdir(parents=True, exist_ok=True)
    have_ref = Path(REF_PY).exists()
    rep: dict = {"reference": "graspnetAPI 1.2.11 (scripts/setup_graspnetapi.sh), single process",
                 "timing": "CPU seconds (time.process_time) of each evaluator's evaluation, model loading included, "
                           "interpreter start and imports excluded; one process each",
                 "reference_outputs_reused": bool(os.environ.get("BENCH_EVAL_REUSE")),
                 "earlier_bias": (
                     "The evaluator issue 21 measured (+0.43 / +0.84 AP) rounded the SDF grid coordinates of every jaw "
                     "sample to float32 after the object-to-grid transform; dexnet rounds only the object-frame point "
                     "and computes the grid coordinates in float64. On flat faces the signed distance along a jaw is "
                     "linear, dexnet's quadratic fit through three samples then has |w0| of about 1e-11, below its "
                     "1e-10 cut, and it finds no contact (the grasp fails); the float32 noise lifted w0 to about 1e-7 "
                     "and the contact was accepted. Put back alone into today's evaluator (sets.obj6_p50.ablations) "
                     "it turns about twice as many failures into passes as the reverse. The float64 object poses "
                     "(graspnetAPI: Euler degrees and back, float32) moved about as many grasps each way."),
                 "sets": {}}
    for name in names or SETS:
        ps = SETS[name]
        root = write_set(ps, DATA, lib, grasps)
        scenes = [100 + k for k in range(ps.scenes)]
        frames, ours_cpu = run_ours(root, scenes)
        row: dict = {"set": ps.__dict__ | {"objects": list(ps.objects)}, "ours_cpu_seconds": ours_cpu,
                     "frames": len(frames)}
        if not have_ref:
            row["graspnetAPI"] = f"skipped: {REF_PY} missing (run scripts/setup_graspnetapi.sh)"
        else:
            rec = run_reference("record", root, scenes, refdir / f"{name}_record.npz")
            ref_cpu, how = float(rec["cpu_seconds"].sum()), "eval_scene with the record wrappers"
            if name in PLAIN_TIMED:  # graspnetAPI untouched: the wrappers' cost, and the same results
                timed = run_reference("time", root, scenes, refdir / f"{name}_time.npz")
                if not np.array_equal(timed["res"], rec["res"]):
                    raise SystemExit(f"{name}: graspnetAPI gave other results with the record wrappers than without")
                row["graspnetAPI_cpu_seconds_with_wrappers"] = ref_cpu
                ref_cpu, how = float(timed["cpu_seconds"].sum()), "eval_scene untouched"
            cmp = compare(name, frames, rec, rec["res"], scenes)
            explain(root, cmp["differences"], refdir / f"{name}_explain.json")
            union = sum(s["grasps_compared"] for s in cmp["per_scene"])
            same = sum(s["grasps_identical"] for s in cmp["per_scene"])
            row |= {"graspnetAPI_cpu_seconds": ref_cpu, "graspnetAPI_timed": how, "speedup": ref_cpu / ours_cpu,
                    "AP_graspnetAPI": 100 * float(rec["res"].mean()),
                    "AP_ours": float(np.mean([100 * f["precision"].mean() for f in frames])),
                    "grasps_identical_percent": 100.0 * same / max(union, 1), **cmp}
            row["AP_difference"] = row["AP_ours"] - row["AP_graspnetAPI"]
            if name == "obj6_p50":
                row["ablations"] = ablations(root, scenes, rec)
        rep["sets"][name] = row
        print(json.dumps({k: v for k, v in row.items() if k not in ("differences", "set")}, indent=1), flush=True)
    rep["table"] = [{"set": n, "scene": s["scene"], "frames": s["frames"], "AP_graspnetAPI": s["AP_graspnetAPI"],
                     "AP_ours": s["AP_ours"], "AP_difference": s["AP_difference"],
                     "grasps_identical_percent": s["grasps_identical_percent"],
                     "cpu_seconds_graspnetAPI_set": r["graspnetAPI_cpu_seconds"], "cpu_seconds_ours_set": r["ours_cpu_seconds"],
                     "speedup_set": r["speedup"]}
                    for n, r in rep["sets"].items() if "per_scene" in r for s in r["per_scene"]]
    write_report(out, rep)


def readme_figure(rep: dict) -> str:
    """The README's evaluation figure (its ``fig:eval`` slot), from a bench_eval report."""
    sets = [r for r in rep["sets"].values() if "per_scene" in r]
    scenes = [s for r in sets for s in r["per_scene"]]
    frames = sum(s["frames"] for s in scenes)
    union = sum(s["grasps_compared"] for s in scenes)
    same = sum(s["grasps_identical"] for s in scenes)
    diffs = [d for r in sets for d in r["differences"]]
    explained = sum(d["explanation"] != "unexplained" for d in diffs)
    worst = max(abs(s["AP_difference"]) for s in scenes)
    speed = sorted(r["speedup"] for r in sets)
    mid = rep["sets"].get("obj6_p50", sets[0])
    return (f"Against graspnetAPI 1.2.11 on the same files (`make bench`; {len(sets)} parity sets written from our "
            f"library by `benchmarks/parity_sets.py`: 1 to 12 objects per scene, 10 to 1000 predictions per frame, "
            f"widths at the clip, NMS twins, pushed and random grasps; {len(scenes)} scenes, {frames:,} frames): "
            f"the AP of every scene within {worst:.3f} points, {100 * same / union:.2f} % of {union:,} per-grasp "
            f"scores identical; {f'all {len(diffs)}' if explained == len(diffs) else f'{explained} of the {len(diffs)}'} "
            f"differing grasps have a contact angle within an ulp of atan(mu), where graspnetAPI's own score changes with the "
            f"CPU it runs on (rerun without AVX-512 it gives ours)"
            f"{'' if explained == len(diffs) else f'; the other {len(diffs) - explained} are listed in the report'}. "
            f"{speed[0]:.0f}x to {speed[-1]:.0f}x less CPU time than graspnetAPI, model loading "
            f"included (5-6 objects, 50 predictions per frame: {mid['ours_cpu_seconds']:.1f} s vs "
            f"{mid['graspnetAPI_cpu_seconds']:.0f} s for {mid['frames']} frames); `reports/bench_eval.json`, "
            f"`docs/eval_profile.md`. `evaluation ap --details` writes the per-grasp record compared here "
            f"(`details.csv`: NMS, object, cuts, collision, empty, min mu, rank of every predicted row).")


def write_readme(report: str = "reports/bench_eval.json", readme: str = "README.md") -> None:
    """Rewrite the README's ``fig:eval`` slot from the committed report."""
    import re

    text = Path(readme).read_text()
    new, n = re.subn(r"(<!-- fig:eval -->).*?(<!-- /fig:eval -->)",
                     lambda m: m.group(1) + readme_figure(json.loads(Path(report).read_text())) + m.group(2),
                     text, flags=re.S)
    if n != 1:
        raise SystemExit(f"{readme}: expected one <!-- fig:eval --> slot, found {n}")
    Path(readme).write_text(new)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--readme"]:
        write_readme(*sys.argv[2:])
    else:
        main(*sys.argv[1:])
