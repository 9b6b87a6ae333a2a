"""The measured figures of README.md and docs/scale.md, generated from the committed reports.

Every figure in those two files that comes from a benchmark sits between marker comments::

    <!-- fig:NAME -->...<!-- /fig:NAME -->

and is written here from ``reports/*.json`` (each made through ``benchmarks/_report.py``, which
records the commit, CPU, cores, load and command). ``python scripts/readme_figures.py`` rewrites
the slots; ``--check`` only compares and exits 1 naming the slots that drift (a test runs it).
The evaluation slot takes ``benchmarks/bench_eval.py``'s own text (``readme_figure``) from its report;
slots listed in :data:`OWNED_ELSEWHERE` are left as they are.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FILES = [ROOT / "README.md", ROOT / "docs" / "scale.md"]
SLOT = re.compile(r"(<!-- fig:(?P<name>[\w-]+) -->)(?P<body>.*?)(<!-- /fig:(?P=name) -->)", re.S)

PRICE_CORE_HOUR = 0.04  # docs/scale.md's assumed price of one core-hour, $

OWNED_ELSEWHERE: dict[str, str] = {}  # slot -> owner, for figures another script writes


def _load(name: str) -> dict:
    p = ROOT / "reports" / f"{name}.json"
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError) as e:
        raise SystemExit(f"{p}: cannot read the report ({e}); run `make bench` (or the benchmark) to make it") from None


def _k(x: float) -> str:
    """A rate with a thousands unit: 94252 -> '94k', 944 -> '944'."""
    return f"{x / 1000:.0f}k" if x >= 10000 else (f"{x / 1000:.1f}k" if x >= 1000 else f"{x:.0f}")


def _same(frac: float) -> str:
    return "identical labels" if frac == 1.0 else f"{100 * frac:.1f} % of the labels agreeing"


def fig_grasps(_: str) -> str:
    r = _load("bench_grasps")["collision_check"]
    return (f"python-fcl, BVHs built once: {r['speedup_vs_baseline']:.0f}x the checks per CPU second of trimesh's "
            f"`CollisionManager` with the object added once, {_same(float(r['labels_agree_with_baseline']))}; "
            f"`reports/bench_grasps.json`")


def fig_scenes(_: str) -> str:
    r = _load("bench_scenes")
    f, o, c = r["filter_whole_scenes"], r["ours_whole_scene"], r["scene_speedup_vs_cgn_filter"]
    rate = f["checks_per_cpu_second"]
    cand = ", ".join(f"{n:,}" for n in f["candidates"])
    p = r["projection_10000_scenes_cpu_hours"]
    prev = ""
    if "previous" in rate:
        same = all(o[v].get("grasps_identical_to_previous") for v in ("fork01", "col"))
        prev = (f" The previous collider (python-fcl on every pair its box test left) made {_k(rate['previous'])}/s "
                f"and {o['col']['previous_cpu_seconds_per_scene']:.2f} s per COL scene "
                f"({'the same grasp arrays' if same else 'different grasp arrays'}; "
                f"{o['col']['previous_fcl_calls_per_scene']:,.0f} fcl calls per COL scene then, "
                f"{o['col']['fcl_calls_per_scene']:,.0f} now).")
    if "first_compiled_pass_cpu_seconds_per_scene" in o["col"]:
        same = all(o[v].get("grasps_identical_to_first_compiled_pass") for v in ("fork01", "col"))
        prev += (f" The first compiled pass (the gripper prepared per scene, the whole gripper moved at a pair's "
                 f"first leaf, a Python loop over perturbed sources) took {o['fork01']['first_compiled_pass_cpu_seconds_per_scene']:.3f} s / "
                 f"{o['col']['first_compiled_pass_cpu_seconds_per_scene']:.3f} s in the same run "
                 f"({'the same grasp arrays' if same else 'different grasp arrays'}).")
    return (f"Measured on this 2-core machine (`reports/bench_scenes.json`, CPU time, one process), on every "
            f"candidate grasp of {f['scenes']} whole scenes ({cand} candidates): {_k(rate['ours'])} checks per CPU "
            f"second vs {_k(rate['min_distance_single_cgn'])}/s for trimesh's `min_distance_single`, the query "
            f"Contact-GraspNet's generator makes ({f['speedup_vs_min_distance_single_cgn']:.0f}x), and "
            f"{_k(rate['in_collision_single'])}/s for `in_collision_single` ({f['speedup_vs_in_collision_single']:.0f}x), "
            f"{_same(min(f['labels_agreeing_with_in_collision_single'], f['labels_agreeing_with_min_distance_single']))}. "
            f"A whole scene takes {o['fork01']['cpu_seconds_per_scene']:.3f} s (fork01) / "
            f"{o['col']['cpu_seconds_per_scene']:.3f} s (col) of CPU, against "
            f"{c['cgn_style_filter_cpu_seconds_per_scene']:.0f} s measured for the Contact-GraspNet-style filter "
            f"alone on the same scenes; 10,000 scenes project to {p['fork01']:.2f} h / {p['col']:.2f} h on one core."
            + prev)


def fig_render(_: str) -> str:
    r = _load("bench_render")
    e, n, s = r["end_to_end"], r["end_to_end_depth_noise"], r["per_task_steady_state_extra_row"]
    ray, cm = r["ray_casting"], r["contact_mapping"]
    prev = ""
    if "previous_views_per_cpu_second" in e:
        sp = e["same_as_previous"]
        same = all(sp[k] for k in ("segmentation_identical", "point_instance_identical", "point_grasp_identical",
                                   "grasps_identical"))
        prev = (f" The renderer before the analytic support (every pixel of the meshes' window cast against every "
                f"mesh, with the contact mapping and store writes of commit fa82e0e) made "
                f"{e['previous_views_per_cpu_second']:.1f} views/s in the same run "
                f"({'the same segmentation, points and labels' if same else 'different images'}, depth within "
                f"{sp['max_depth_difference_m'] * 1e6:.0f} um); Open3D's cast alone costs "
                f"{r['floor']['open3d_cpu_ns_per_ray']:.0f} ns per ray, {r['floor']['cast_cpu_ms_per_view']:.1f} ms "
                f"per view for the {100 * r['floor']['share_of_pixels_cast']:.1f} % of pixels still cast.")
    if "box_projections_views_per_cpu_second" in e:
        sb = e["same_as_box_projections"]
        same = all(sb[k] for k in ("segmentation_identical", "point_instance_identical", "point_grasp_identical",
                                   "grasps_identical"))
        prev += (f" The renderer of commit fa82e0e (each object's pixels inside the projections of its two boxes, "
                 f"two KD-trees for the contact mapping, its store writes) made "
                 f"{e['box_projections_views_per_cpu_second']:.1f} views/s in the same run "
                 f"({'the same segmentation, points and labels' if same else 'different images'}, depth within "
                 f"{sb['max_depth_difference_m'] * 1e6:.1f} um).")
    if "interleaved_with_6d92a8a" in e:
        it = e["interleaved_with_6d92a8a"]
        si = it["same_as_previous"]
        same = all(si[k] for k in ("segmentation_identical", "point_instance_identical", "point_grasp_identical",
                                   "grasps_identical")) and si["max_depth_difference_m"] == 0 == si["max_point_difference_m"]
        prev += (f" Run in turn with the renderer of commit 6d92a8a (its support kernel visiting every pixel), three "
                 f"runs each: {statistics.median(it['ours_runs']):.1f} against "
                 f"{statistics.median(it['previous_runs']):.1f} views/s ({it['speedup_median']:.2f}x; "
                 f"{'the same stores, depth and points to the bit' if same else 'other stores'}).")
    return (f"End to end, the whole `render_dataset` call on one core (every task, the first included, and the "
            f"final commit) makes {e['views_per_cpu_second']:.1f} views per CPU second at 640x480 "
            f"({n['views_per_cpu_second']:.1f} with depth noise), {e['bytes_per_view'] / 1000:.0f} kB per view; "
            f"the store's own per-task figure (each process' first task and the commit left out, the larger of "
            f"wall and CPU time, so waiting on a shared core counts) is {s['views_per_second_per_core']:.1f}/s. "
            f"Ray casting is {ray['speedup_vs_baseline']:.0f}x trimesh's own ray engine (no embree) on the same rays "
            f"({100 * ray['same_hit_or_miss']:.1f} % the same hit or miss), contact mapping through the image "
            f"{cm['speedup_vs_baseline']:.1f}x plain scipy KD-tree queries with "
            f"{_same(cm['point_labels_agreeing_with_baseline'])} "
            f"({cm['speedup_vs_previous_two_trees']:.1f}x the two KD-trees it replaced, "
            f"{_same(cm['point_labels_agreeing_with_previous'])}; `reports/bench_render.json`)." + prev)


def fig_collision_speed(_: str) -> str:
    c = _load("bench_collision")["checks"]
    fast, mf = c["collision_graspnet_cpu-small-fast"], c["mfcm"]
    prev = ""
    if "previous_per_cpu_second" in fast and "previous_per_cpu_second" in mf:
        fl = fast["floor"]
        prev = (f" Previous versions in the same run: the fast model {_k(fast['previous_per_cpu_second'])} "
                f"(probabilities within {fast['max_abs_probability_difference_vs_previous']:.0e}), MFCM "
                f"{_k(mf['previous_per_cpu_second'])} ({'the same scores bit for bit' if mf['scores_identical_to_previous'] else 'other scores'}); "
                f"the fast model's point MLP alone runs {_k(fl['mlp_per_cpu_second'])}/s "
                f"({fl['mlp_gflop_per_s']:.0f} GFLOP/s) and its exact k-NN alone {_k(fl['knn_per_cpu_second'])}/s.")
        if "sgemm_peak_gflop_per_s" in fl:
            prev += (f" This core's best float32 matrix product runs {fl['sgemm_peak_gflop_per_s']:.0f} GFLOP/s, so "
                     f"the MLP is at {100 * fl['mlp_share_of_sgemm_peak']:.0f} % of it, and with the MLP at that peak "
                     f"and its k-NN as measured the model could make at most "
                     f"{_k(fl['proposals_per_cpu_second_with_the_mlp_at_sgemm_peak'])}/s; for 50k/s its k-NN would "
                     f"have to take under {20.0 - 1e6 * fl['mlp_gflop_per_proposal'] / fl['sgemm_peak_gflop_per_s']:.1f} us "
                     f"per proposal, not {1e6 / fl['knn_per_cpu_second']:.1f}.")
    return (f"Speed (`reports/bench_collision.json`, proposals per CPU second, the same proposals of the same "
            f"views): the fast model {_k(fast['per_cpu_second'])}, MFCM "
            f"{_k(mf['per_cpu_second'])}, the occlusion-aware check {_k(c['occlusion_aware']['per_cpu_second'])}, "
            f"python-fcl on the full meshes (the ground truth) {_k(c['fcl_full_mesh']['per_cpu_second'])}, the "
            f"faithful cgn-baseline {c['collision_graspnet_cgn-baseline']['per_cpu_second']:.2f}." + prev)


def fig_collision_quality(_: str) -> str:
    r = _load("experiment_collision")
    d, m = r["data"], r["methods"]
    sys.path.insert(0, str(ROOT / "packages" / "evaluation" / "src"))
    from grasplab_evaluation import thesis

    def run(v: dict) -> str:
        steps = (v.get("source") or {}).get("steps")
        return f" ({steps} steps)" if steps else ""

    parts = [f"{n}{run(v)} {v['accuracy']:.3f} / {v['auroc']:.3f}" for n, v in m.items()]
    s9 = thesis.REFINEMENT_SETTINGS_5_9
    ref = []
    for search, x in r["refinement"].items():
        st = x.get("settings") or {}
        ref.append(f"{100 * x['fully_valid_of_attempted']:.0f} % of the proposals it attempts fully valid with "
                   f"{search} search (accept below {st.get('accept')}, {st.get('max_tries')} tries; "
                   f"{100 * x['fully_valid_of_successful']:.0f} % of its successful refinements)")
    return (f"Quality (`reports/experiment_collision.json`, `pipelines/experiment_collision.sh`: {d['scenes']} COL "
            f"scenes of the benchmark library, {d['views']} views, up to {d['held_out_samples']} samples of the "
            f"held-out scenes): accuracy / AUROC "
            + ", ".join(parts) + ". Refinement, re-checked on the full meshes, makes " + "; ".join(ref)
            + f". None of this is comparable with the thesis: other objects, short trainings, and its "
            f"Table 5.9 (51.5 %) used {s9['search']} search accepting below {s9['accept']}, on Contact-GraspNet "
            f"proposals for GraspNet-1Billion scenes, as a share of the successful refinements." + _fast_steps())


def _fast_steps() -> str:
    """The fast model's accuracy against training steps (reports/collision_fast_steps.json), when present."""
    if not (ROOT / "reports" / "collision_fast_steps.json").exists():
        return ""
    parts = []
    for st in _load("collision_fast_steps")["stores"]:
        c = st["curve"]
        pts = ", ".join(f"{v['steps']}: {v['accuracy']:.3f}" for v in c)
        lo, hi = c[-1]["accuracy_ci95"]
        parts.append(f"{st['views']} views, held-out accuracy by steps {pts} (95 % CI {lo:.3f}-{hi:.3f} at the last)")
    return (" Trained longer (`reports/collision_fast_steps.json`, `benchmarks/collision_steps_report.py`), the fast "
            "model reaches: " + "; ".join(parts) + ".")


def fig_eval(body: str) -> str:
    """The evaluation figure: ``benchmarks/bench_eval.py``'s own text from its report (kept as it is
    until that report is committed)."""
    if not (ROOT / "reports" / "bench_eval.json").exists():
        return body
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import bench_eval

    return bench_eval.readme_figure(_load("bench_eval"))


def _load_at_start(r: dict) -> float:
    """The 1-minute load average when a report's run began."""
    return float(r["provenance"]["load_average_at_start"][0])


def fig_contact(_: str) -> str:
    r = _load("bench_contact")
    f, b, t = r["fps"], r["ball_query"], r["three_nn"]
    ok = f["same_points_chosen"] and b["identical_indices"] and t["same_neighbours"]

    def vs(x: float) -> str:
        return f"{x:.1f}x" if x >= 1 else f"1/{1 / x:.1f}"

    text = (f"The PointNet++ ops (compiled on CPU, tensor ops elsewhere) give "
            f"{'the same answers as' if ok else 'answers that differ from'} Open3D's farthest point sampling and "
            f"scipy's KD-tree ball query and 3-NN, at {vs(f['ours_speed_vs_reference'])} / "
            f"{vs(b['ours_speed_vs_reference'])} / {vs(t['ours_speed_vs_reference'])} of their speed on one CPU "
            f"(512 centres in a random cube); inference takes {r['inference_cpu_seconds_per_scene']['thesis']:.2f} "
            f"CPU-s per 20000-point view with the `thesis` preset, {r['inference_cpu_seconds_per_scene']['cpu-small']:.3f} "
            f"with `cpu-small`")
    if "inference" in r:
        th, fl = r["inference"]["thesis"], r["floor_sa_matmuls"]
        text += (f", one thread ({th['previous_cpu_s_1_thread']:.2f} s for the previous version in the same run, "
                 f"the same grasps, poses within {th['max_abs_difference']['cam_from_grasp']:.0e}); the "
                 f"set-abstraction matmuls alone take {fl['cpu_s']:.2f} s ({fl['gflop_per_s']:.0f} GFLOP/s); on two "
                 f"threads a view takes {th['current_wall_s_2_threads']:.2f} s of wall time "
                 f"({th['current_cpu_s_2_threads']:.2f} CPU-s; wall time is the figure here: a latency on 2 cores, "
                 f"measured at load {_load_at_start(r):.1f})")
    return text + " (`reports/bench_contact.json`)."


def fig_curvature(_: str) -> str:
    r = _load("bench_curvature")
    s, a = r["cpu_seconds_per_scene"], r["same_answers"]
    sys.path.insert(0, str(ROOT / "packages" / "evaluation" / "src"))
    from grasplab_evaluation import thesis

    return (f"`reports/bench_curvature.json`: {s['ours_modified']:.3f} CPU-s per 10-object scene "
            f"(~{r['vertices_per_scene']:,.0f} vertices) for the modified measure; 10,000 scenes project to "
            f"{r['projection_10000_scenes_cpu_hours']:.2f} h on one core (the thesis reports about "
            f"{thesis.CRV_HOURS_ACRONYM_FORK01:.0f} h for ACRONYM-FORK01-CRV, hardware not stated). The unmodified "
            f"measure equals twice trimesh's `discrete_mean_curvature_measure` on "
            f"{100 * a['fraction_agreeing']:.1f} % of {a['vertices']:,} vertices; trimesh computes it "
            f"{1 / r['speedup_unmodified_vs_trimesh']:.1f}x faster than ours (it is not the hot path).")


def fig_scale_data(_: str) -> str:
    g, s, c, r = _load("bench_grasps"), _load("bench_scenes"), _load("bench_curvature"), _load("bench_render")
    o, p = s["ours_whole_scene"], s["projection_10000_scenes_cpu_hours"]
    e, n = r["end_to_end"], r["end_to_end_depth_noise"]
    samp = g["sampling"]["per_cpu_second"]
    phys = _physics_rate(_load("physics_fidelity"))  # the calibrated physics, one world per grasp
    hours = {"sampling": 1000 * 2000 / samp / 3600, "physics": 1000 * 2000 / phys / 3600, "fork01": p["fork01"],
             "col": p["col"], "crv": c["projection_10000_scenes_cpu_hours"],
             "render": 40000 / e["views_per_cpu_second"] / 3600, "noise": 40000 / n["views_per_cpu_second"] / 3600}

    def cost(h: float) -> str:
        return f"${h * PRICE_CORE_HOUR:.2f}" if h * PRICE_CORE_HOUR >= 0.01 else "<$0.01"

    rows = [
        "| stage | measured rate (one core, CPU time) | source | 10,000 scenes (projection) | cost |",
        "|---|---|---|---|---|",
        f"| object grasps, 2000 per object for ~1000 objects: antipodal sampling | {samp:.0f} candidates/s | "
        f"`reports/bench_grasps.json` | {hours['sampling']:.1f} core-h | {cost(hours['sampling'])} |",
        f"| object grasps: pybullet shake labels (calibrated, one world per grasp; ACRONYM's mug and table) | "
        f"{phys:.1f} grasps/s | `reports/physics_fidelity.json` | "
        f"{hours['physics']:.0f} core-h | {cost(hours['physics'])} |",
        f"| scenes, FORK01 | {o['fork01']['cpu_seconds_per_scene']:.3f} s per scene | `reports/bench_scenes.json` | "
        f"{hours['fork01']:.2f} core-h | {cost(hours['fork01'])} |",
        f"| scenes, COL (1:1 perturbed + clutter) | {o['col']['cpu_seconds_per_scene']:.2f} s per scene | same | "
        f"{hours['col']:.2f} core-h | {cost(hours['col'])} |",
        f"| curvature (CRV) per scene | {c['cpu_seconds_per_scene']['ours_modified']:.3f} s per scene | "
        f"`reports/bench_curvature.json` | {hours['crv']:.2f} core-h | {cost(hours['crv'])} |",
        f"| rendering, end to end (the whole `render_dataset` call: every task and the commit) | "
        f"{e['views_per_cpu_second']:.1f} views/s ({n['views_per_cpu_second']:.1f} with depth noise) | "
        f"`reports/bench_render.json` | 40,000 views: {hours['render']:.2f} core-h ({hours['noise']:.2f} with noise) | "
        f"{cost(hours['render'])} |",
        f"| shards on disk | {e['bytes_per_view'] / 1000:.0f} kB per view ({n['bytes_per_view'] / 1000:.0f} kB with "
        f"depth noise) | same | {40000 * e['bytes_per_view'] / 1e9:.0f} GB ({40000 * n['bytes_per_view'] / 1e9:.0f} GB) | |",
    ]
    total = sum(hours[k] for k in ("sampling", "physics", "col", "crv", "render"))
    return ("\n" + "\n".join(rows) + "\n\n"
            f"Sampling and physics labels for ~1000 objects, then 10,000 COL scenes with curvature and 4 views each: "
            f"about {total:.0f} core-hours ({100 * hours['physics'] / total:.0f} % of them the physics labels), "
            f"{cost(total)} of CPU at ${PRICE_CORE_HOUR} per core-hour, or {total / 16:.1f} hours on a 16-core machine "
            f"(a projection).\n")


def fig_scale_proposals(_: str) -> str:
    c = _load("bench_collision")["checks"]
    names = [("collision_graspnet_cpu-small-fast", "Collision-GraspNet fast mode (`cpu-small-fast`)"),
             ("fcl_full_mesh", "python-fcl on the full meshes, prebuilt BVHs (ground truth)"),
             ("mfcm", "MFCM (graspnet-baseline's detector, vectorised)"),
             ("occlusion_aware", "occlusion-aware analytic check"),
             ("collision_graspnet_cgn-baseline", "faithful Collision-GraspNet (`cgn-baseline`, 22,000 points per proposal)")]
    rows = ["| check | proposals per CPU second | 1.8M proposals, one core (projection) | source |", "|---|---|---|---|"]
    for key, label in names:
        rate = c[key]["per_cpu_second"]
        h = 1.8e6 / rate / 3600
        when = f"{h * 3600:.0f} s" if h < 0.1 else (f"{h * 60:.0f} min" if h < 2 else f"{h:.0f} h")
        rows.append(f"| {label} | {rate:,.{2 if rate < 10 else 0}f} | {when} | `reports/bench_collision.json` |")
    return "\n" + "\n".join(rows) + "\n"


def fig_physics(_: str) -> str:
    r = _load("physics_fidelity")
    m, t, inv = r["objects"]["Mug"], r["objects"]["Table"], r["placement_invariance"]
    rate = _physics_rate(r)

    def one(o: dict) -> str:
        lo, hi = o["kappa_95ci"]
        return (f"success {o['reference_success']:.3f} (FleX) vs {o['our_success']:.3f} (ours), agreement "
                f"{o['agreement']:.3f}, Cohen's kappa {o['kappa']:.3f} (95 % CI {lo:.3f}-{hi:.3f})")

    return (f"On ACRONYM's own 2000 FleX-labelled poses per object (`reports/physics_fidelity.json`, "
            f"`docs/physics.md`): the mug, on which the constants were calibrated: {one(m)}; the held-out table: "
            f"{one(t)}. The same poses in another order or other chunks get "
            f"{100 * min(inv['identical_reverse_order'], inv['identical_chunks_of_7']):.1f} % identical labels; "
            f"{m['labels_per_cpu_second_per_core']:.0f} / {t['labels_per_cpu_second_per_core']:.0f} labels per "
            f"CPU-second per core (mug / table; {rate:.0f} over both)" + _physics_repeats(r) + ".")


def _physics_rate(r: dict) -> float:
    """Labels per CPU-second of the physics report's labelling run over all objects (all labels over all
    their CPU seconds, not the mean of the per-object rates)."""
    return r["labels_per_cpu_second_over_both_objects"]["labels_per_cpu_second"]


def _physics_repeats(r: dict) -> str:
    """The speed repeats of the physics report, when it has them."""
    sp = r.get("speed_repeats")
    if not sp:
        return ""
    return (f"; {sp['labels_per_cpu_second_least_time']:.0f} (least CPU time) and "
            f"{sp['labels_per_cpu_second_median_time']:.0f} (median) over both when the first "
            f"{sp['labels'] // len(r['objects'])} poses of each are labelled {sp['repeats']} more times in one process")


def fig_embedded_grasps(_: str) -> str:
    r = _load("embedded_success_rates")
    q = r["success_rate_per_object"]
    return (f"On the {r['objects']}-object demo library ({r['grasps_per_object']} grasps each, "
            f"`reports/embedded_success_rates.json`) the success rate per object has median {q['median']:.2f} "
            f"(p10 {q['p10']:.2f}, p90 {q['p90']:.2f}), {r['labels_per_cpu_second_per_core']:.0f} labels per "
            f"CPU-second per core.")


GENERATORS: dict[str, Callable[[str], str]] = {
    "grasps": fig_grasps, "scenes": fig_scenes, "render": fig_render, "collision-speed": fig_collision_speed,
    "collision-quality": fig_collision_quality, "eval": fig_eval,
    "contact": fig_contact, "curvature": fig_curvature, "scale-data": fig_scale_data,
    "scale-proposals": fig_scale_proposals, "physics": fig_physics, "embedded-grasps": fig_embedded_grasps,
}


def render(text: str) -> tuple[str, list[str]]:
    """``text`` with every known slot regenerated, and the names of the slots found."""
    found: list[str] = []

    def sub(m: re.Match) -> str:
        name = m.group("name")
        found.append(name)
        if name in OWNED_ELSEWHERE:
            return m.group(0)
        if name not in GENERATORS:
            raise SystemExit(f"unknown figure slot '{name}': add a generator to scripts/readme_figures.py")
        return m.group(1) + GENERATORS[name](m.group("body")) + m.group(4)

    return SLOT.sub(sub, text), found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare only; exit 1 when a file drifts from the reports")
    args = ap.parse_args(argv)
    drift = []
    for path in FILES:
        old = path.read_text()
        new, found = render(old)
        if new != old:
            if args.check:
                drift.append(f"{path.relative_to(ROOT)}: " + ", ".join(
                    n for n in found if n not in OWNED_ELSEWHERE and SLOT.search(old) and
                    _slot(old, n) != _slot(new, n)))
            else:
                path.write_text(new)
                print(f"wrote {path.relative_to(ROOT)} ({', '.join(found)})")
    if drift:
        print("figures drift from reports/*.json (run `python scripts/readme_figures.py`): " + "; ".join(drift))
        return 1
    return 0


def _slot(text: str, name: str) -> str | None:
    for m in SLOT.finditer(text):
        if m.group("name") == name:
            return m.group("body")
    return None


if __name__ == "__main__":
    sys.exit(main())
