"""The README's and docs/scale.md's measured figures are the committed reports', and the reports say what made them."""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _figures():
    spec = importlib.util.spec_from_file_location("readme_figures", ROOT / "scripts" / "readme_figures.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_readme_and_scale_figures_are_those_of_the_committed_reports():
    r = subprocess.run([sys.executable, "scripts/readme_figures.py", "--check"], cwd=ROOT, capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_figure_slot_has_a_generator_or_an_owner_and_a_drifted_slot_is_rewritten():
    fig = _figures()
    names = set()
    for path in fig.FILES:
        names |= {m.group("name") for m in fig.SLOT.finditer(path.read_text())}
    assert names == set(fig.GENERATORS) | set(fig.OWNED_ELSEWHERE)
    readme = (ROOT / "README.md").read_text()
    stale = re.sub(r"(<!-- fig:scenes -->).*?(<!-- /fig:scenes -->)", r"\1A scene takes 18 s.\2", readme, flags=re.S)
    assert stale != readme
    fixed, _ = fig.render(stale)
    assert fixed == readme  # the slot is written from reports/bench_scenes.json again
    if not (ROOT / "reports" / "bench_eval.json").exists():  # the evaluation slot waits for its report
        kept = re.sub(r"(<!-- fig:eval -->).*?(<!-- /fig:eval -->)", r"\1as written\2", readme, flags=re.S)
        assert "<!-- fig:eval -->as written<!-- /fig:eval -->" in fig.render(kept)[0]


def _keys(d, prefix=""):
    if isinstance(d, dict):
        for k, v in d.items():
            yield f"{prefix}{k}"
            yield from _keys(v, f"{prefix}{k}.")


def test_every_committed_report_carries_its_provenance_and_only_measured_fields():
    reports = sorted((ROOT / "reports").glob("*.json"))
    assert {p.stem for p in reports} >= {"bench_grasps", "bench_scenes", "bench_render", "bench_collision",
                                          "bench_contact", "bench_curvature"}
    for p in reports:
        d = json.loads(p.read_text())
        prov = d["provenance"]
        assert re.fullmatch(r"[0-9a-f]{40}", prov["commit"]), p
        assert prov["cpu_model"] and prov["cores"] >= 1 and len(prov["load_average_at_start"]) == 3, p
        assert prov["command"], p
        # thesis constants and goals live in grasplab_evaluation.thesis, never beside measured fields
        bad = [k for k in _keys({k: v for k, v in d.items() if k != "provenance"})  # ("thesis" alone: a preset)
               if re.search(r"thesis_|_thesis|goal", k.lower())]
        assert bad == [], f"{p.name}: {bad}"


def test_the_provenance_names_the_cpus_vector_extensions_from_its_flags_line(tmp_path):
    """cpu_simd keeps the extensions of SIMD that the first CPU's flags (x86) or Features (Arm) line lists, in
    SIMD's order, and nothing else; an unreadable file gives none. A fresh provenance block carries it."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import _report

    x86 = tmp_path / "x86"
    x86.write_text("processor\t: 0\nmodel name\t: Some CPU\nflags\t\t: fpu avx512f sse4_2 foo avx2 avx\n"
                   "processor\t: 1\nflags\t\t: fpu avx512bw\n")
    arm = tmp_path / "arm"
    arm.write_text("processor\t: 0\nFeatures\t: fp asimd evtstrm sve\n")
    assert _report.cpu_simd(x86) == ["sse4_2", "avx", "avx2", "avx512f"]
    assert _report.cpu_simd(arm) == ["asimd", "sve"]
    assert _report.cpu_simd(tmp_path / "missing") == []
    prov = _report.provenance(["x"])
    assert prov["cpu_simd"] == _report.cpu_simd() and set(prov["cpu_simd"]) <= set(_report.SIMD)


_AGREEMENT = {  # what each benchmark must find: ours and its baseline give the same answers
    "bench_curvature": lambda r: r["same_answers"]["fraction_agreeing"] == 1.0,
    "bench_contact": lambda r: r["fps"]["same_points_chosen"] and r["ball_query"]["identical_indices"]
    and r["three_nn"]["same_neighbours"] and r["three_nn"]["max_abs_feature_difference"] < 1e-3,
    "bench_grasps": lambda r: r["collision_check"]["labels_agree_with_baseline"]
    and r["collision_check"]["naive_extra_row"]["labels_agree"]
    and 0 < r["collision_check"]["colliding"] < r["collision_check"]["poses"],  # (its physics rows went in f528770)
    # the exact reference is fcl's boolean query; trimesh's min_distance_single (Contact-GraspNet's filter, a distance
    # query with its own tolerance) labels 1 of the 23397 candidates of reports/bench_scenes.json the other way
    "bench_scenes": lambda r: r["filter_whole_scenes"]["labels_agreeing_with_in_collision_single"] == 1.0
    and r["filter_whole_scenes"]["labels_agreeing_with_min_distance_single"] >= 0.9999,
    "bench_render": lambda r: r["ray_casting"]["same_hit_or_miss"] > 0.999
    and r["contact_mapping"]["point_labels_agreeing_with_baseline"] == 1.0
    and r["contact_mapping"]["visibility_agreeing_with_dense"] == 1.0,
    "bench_collision": lambda r: 0 < r["checks"]["fcl_full_mesh"]["colliding_share"] < 1,
}


@pytest.mark.slow
@pytest.mark.parametrize("bench", list(_AGREEMENT))  # in this order: bench_collision reads bench_render's views
def test_each_benchmark_agrees_with_its_baseline_and_writes_its_provenance(bench, tmp_path):
    out = tmp_path / f"{bench}.json"
    subprocess.run([sys.executable, f"benchmarks/{bench}.py", str(out)], cwd=ROOT, check=True, capture_output=True)
    r = json.loads(out.read_text())
    assert _AGREEMENT[bench](r), json.dumps(r, indent=1)[:2000]
    assert r["provenance"]["command"].endswith(f"benchmarks/{bench}.py {out}")
