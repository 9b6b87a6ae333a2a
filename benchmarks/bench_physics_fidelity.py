"""Benchmark: do our pybullet labels agree with ACRONYM's FleX labels on ACRONYM's own grasps?

Writes ``reports/physics_fidelity.json`` (through ``_report.write_report``) and a PNG next to it.

The reference is the public sample of ACRONYM (a mug and a table, 2000 FleX-labelled grasps each,
``../shared/acronym_examples`` or ``--root``). The library is built from it with ``datagen
objects --source acronym`` (ACRONYM's scale, mass and centre of mass); every grasp is labelled
with ``datagen label``'s code at the default :class:`PhysicsConfig`. Reported per object:

* success rates, confusion matrix, agreement, Cohen's kappa with a bootstrap 95 % interval, and
  the same per band of width between the pads and per approach direction;
* placement invariance: the same poses labelled again in reverse order and in chunks of 7
  (each grasp is simulated in a world of its own, so the labels must be identical);
* labels per CPU-second per core (CPU time of the labelling processes, not wall time), over both
  objects; and the first 500 poses of each labelled three times more in one process, with the least
  and the median CPU time (CPU time per unit of work on this shared machine moves by up to 40 %);
* the sampler: our antipodal sampler on the same mesh against ACRONYM's grasps (widths between
  the pads, approach directions);
* the calibrated point's neighbours on every mug grasp (how flat the optimum is: rigid-body
  labels near a slip are chaotic, so nearby settings move kappa by about 0.01-0.02);
* ablations (``--ablation-grasps``): kappa on a fixed subset of the mug (the calibration object)
  when one constant at a time is set back, to show what each change does; and, as a diagnostic
  only, the held-out table's response to the friction coefficient.

The mug is the calibration object; the table is held out (reported, never tuned to).

Usage: bench_physics_fidelity.py [OUT] [--root ROOT] [--workers N] [--ablation-grasps N] [--limit N]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
DEFAULT_ROOT = REPO.parent / "shared" / "acronym_examples"
CALIBRATION, HELD_OUT = "Mug", "Table"

ABLATIONS = {  # one constant set back at a time, on the calibration subset
    "ACRONYM's nominal friction (finger friction 1.0)": {"finger_friction": 1.0},
    "finger friction 0.3": {"finger_friction": 0.3},
    "closing force 20 N": {"close_force": 20.0},
    "no friction anchors": {"friction_anchor": False},
    "friction pyramid (no cone)": {"cone_friction": False},
    "Bullet margin 0.2 mm": {"margin": 0.0002},
    "contact breaking threshold 1 cm": {"contact_threshold": 0.01},
    "shake 1 s (two periods)": {"shake_seconds": 1.0},
    "solver 8 iterations": {"solver_iterations": 8},
}

NEIGHBOURS = {  # the calibrated point's neighbours, on every mug grasp: how flat the optimum is
    "shake rotation 0.6 rad, tilt 0.45 rad": {"shake_rotation": 0.6, "shake_tilt": 0.45},
    "shake rotation 0.8 rad, tilt 0.6 rad, finger friction 0.19":
        {"shake_rotation": 0.8, "shake_tilt": 0.6, "finger_friction": 0.19},
    "finger friction 0.17": {"finger_friction": 0.17},
    "finger friction 0.19": {"finger_friction": 0.19},
    "12 solver iterations": {"solver_iterations": 12},
    "one solver step per 1/240 s in the shake (no sub-steps)": {"shake_substeps": 1},
    "the previous default (no sub-steps, 20 iterations, shake rotation 0.4, tilt 0.35, friction 0.16)":
        {"shake_substeps": 1, "solver_iterations": 20, "shake_rotation": 0.4, "shake_tilt": 0.35,
         "finger_friction": 0.16},
}


def _library(root: Path, out: Path, **cfg) -> Path:
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.objects.library import build_library

    build_library(LibraryConfig(source="acronym", root=str(root), **cfg), out, progress=False)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", nargs="?", default=str(REPO / "reports" / "physics_fidelity.json"))
    ap.add_argument("--root", default=str(DEFAULT_ROOT), help="ACRONYM root (grasps/ + meshes/)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limit", type=int, default=None, help="only the first N grasps per object")
    ap.add_argument("--ablation-grasps", type=int, default=400, help="mug grasps per ablation (0: none)")
    ap.add_argument("--no-neighbours", dest="neighbours", action="store_false",
                    help="skip the calibrated point's neighbours on every mug grasp")
    ap.add_argument("--speed-grasps", type=int, default=500, help="poses per object in the speed repeats")
    ap.add_argument("--speed-repeats", type=int, default=3)
    ap.add_argument("--cache", default=str(REPO / "data" / "bench" / "physics-fidelity"))
    a = ap.parse_args()
    root = Path(a.root)
    if not (root / "grasps").is_dir():
        sys.exit(f"error: --root {root}: no ACRONYM grasps/ folder there; give the ACRONYM sample's folder")

    import h5py
    import trimesh
    from grasplab_datagen.grasps.fidelity import compare, pad_line_widths
    from grasplab_datagen.grasps.label import library_rows
    from grasplab_datagen.grasps.physics import PhysicsConfig, ShakeSimulator
    from grasplab_datagen.grasps.relabel import LabelConfig, grasp_files, match_objects, relabel
    from grasplab_datagen.grasps.sampling import sample_antipodal
    from grasplab_datagen.objects.hulls import read_hull_obj

    cache = Path(a.cache)
    lib = _library(root, cache / "library")
    out_dir = cache / f"labels-{int(time.time())}"
    t0 = time.perf_counter()
    summaries = relabel(LabelConfig(library=str(lib), grasps=str(root / "grasps"), limit=a.limit), out_dir,
                        workers=a.workers, progress=True)
    wall = time.perf_counter() - t0
    _, rows = library_rows(lib)
    files = grasp_files(root / "grasps")
    matched = match_objects(files, rows)
    objects, plots, labelled = {}, {}, {}
    for f in files:
        kind = f.name.split("_")[0]
        row = matched[f]
        mesh = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
        with h5py.File(out_dir / f.name, "r") as h:
            poses = np.asarray(h["grasps/transforms"][:])
            flex = np.asarray(h["grasps/qualities/flex/object_in_gripper"][:])
            ours = np.asarray(h["grasps/qualities/pybullet/object_in_gripper"][:])
        labelled[f] = poses
        widths = pad_line_widths(mesh.vertices, mesh.faces, poses)
        summary = next(s for s in summaries if s["name"] == f.stem)
        res = compare(flex, ours, widths, poses[:, 2, 2])
        res["role"] = "calibration" if kind == CALIBRATION else "held out (never tuned to)"
        res["labels_per_cpu_second_per_core"] = summary["labels_per_cpu_second"]
        # the sampler on the same mesh against ACRONYM's grasps
        s = sample_antipodal(mesh.vertices, mesh.faces, len(poses), seed=np.random.default_rng(0))
        ws = pad_line_widths(mesh.vertices, mesh.faces, s.obj_from_grasp)
        res["sampler"] = {"acronym": _histograms(widths, poses[:, 2, 2]),
                          "ours": _histograms(ws, s.obj_from_grasp[:, 2, 2]), "ours_rejected": s.rejected}
        objects[kind] = res
        plots[kind] = (res, widths, ws, poses[:, 2, 2], s.obj_from_grasp[:, 2, 2])
        if kind == CALIBRATION:
            cal_row, cal_poses, cal_flex = row, poses, flex
    # placement invariance on the calibration object: other order, other chunking
    hulls = read_hull_obj(lib / cal_row["hull_path"])
    sub = cal_poses[: min(500, len(cal_poses))]
    args = (hulls, cal_row["mass"], np.asarray(cal_row["com"]), cal_row["friction"])
    with ShakeSimulator(*args, PhysicsConfig(), inertia=np.asarray(cal_row["inertia"])) as sim:
        ref = sim.label(sub).success
        rev = sim.label(sub[::-1]).success[::-1]
        chunks = np.concatenate([sim.label(sub[i:i + 7]).success for i in range(0, len(sub), 7)])
    invariance = {"poses": int(len(sub)), "identical_reverse_order": float((rev == ref).mean()),
                  "identical_chunks_of_7": float((chunks == ref).mean()),
                  "design": "each grasp is simulated in a world of its own, the object at the origin"}
    # speed at the calibrated settings, both objects, in this one process: the machine's CPU time per unit
    # of work moves by up to 40 % between minutes (other tenants), so the same labels are timed
    # `repeats` times and the least and the median CPU time reported (the other benches' convention)
    speed = _speed([(matched[f], labelled[f][: a.speed_grasps]) for f in files], lib, a.speed_repeats)
    # ablations: one constant set back at a time
    ablations = {}
    if a.ablation_grasps:
        idx = np.random.default_rng(0).permutation(len(cal_poses))[: a.ablation_grasps]
        base = PhysicsConfig()
        variants = {"calibrated (default)": base, **{k: replace(base, **v) for k, v in ABLATIONS.items()}}
        for name, cfg in variants.items():
            t = time.process_time()
            with ShakeSimulator(*args, cfg, inertia=np.asarray(cal_row["inertia"])) as sim:
                lab = sim.label(cal_poses[idx]).success
            r = compare(cal_flex[idx], lab, bootstrap=0)
            ablations[name] = {"kappa": r["kappa"], "agreement": r["agreement"], "our_success": r["our_success"],
                               "reference_success": r["reference_success"],
                               "labels_per_cpu_second": len(idx) / (time.process_time() - t)}
        coarse = _library(root, cache / "library-coarse-hulls", coacd_threshold=0.08, coacd_max_hulls=16)
        crow = next(r for r in library_rows(coarse)[1] if r["name"] == cal_row["name"])
        with ShakeSimulator(read_hull_obj(coarse / crow["hull_path"]), *args[1:], base,
                            inertia=np.asarray(cal_row["inertia"])) as sim:
            lab = sim.label(cal_poses[idx]).success
        r = compare(cal_flex[idx], lab, bootstrap=0)
        ablations["coarse hulls (coacd threshold 0.08, at most 16)"] = {
            "kappa": r["kappa"], "agreement": r["agreement"], "our_success": r["our_success"],
            "reference_success": r["reference_success"]}
    # the neighbours of the calibrated point on the whole calibration object (not a subset)
    neighbours = {}
    if a.neighbours:
        for name, v in {"calibrated (default)": {}, **NEIGHBOURS}.items():
            t = time.process_time()
            with ShakeSimulator(*args, replace(PhysicsConfig(), **v), inertia=np.asarray(cal_row["inertia"])) as sim:
                lab = sim.label(cal_poses).success
            r = compare(cal_flex, lab, bootstrap=0)
            neighbours[name] = {"changed": v, "kappa": r["kappa"], "agreement": r["agreement"],
                                "our_success": r["our_success"], "reference_success": r["reference_success"],
                                "labels_per_cpu_second": len(cal_poses) / (time.process_time() - t)}
    # diagnostic only (the defaults come from the mug): how the held-out object responds to friction
    sensitivity = {}
    if a.ablation_grasps:
        held = next(f for f in files if f.name.startswith(HELD_OUT))
        hrow = matched[held]
        with h5py.File(out_dir / held.name, "r") as h:
            hposes = np.asarray(h["grasps/transforms"][:])
            hflex = np.asarray(h["grasps/qualities/flex/object_in_gripper"][:])
        hidx = np.random.default_rng(0).permutation(len(hposes))[: a.ablation_grasps]
        hargs = (read_hull_obj(lib / hrow["hull_path"]), hrow["mass"], np.asarray(hrow["com"]), hrow["friction"])
        for mu in (PhysicsConfig().finger_friction, 0.3, 0.5, 1.0):
            with ShakeSimulator(*hargs, replace(PhysicsConfig(), finger_friction=mu),
                                inertia=np.asarray(hrow["inertia"])) as sim:
                lab = sim.label(hposes[hidx]).success
            r = compare(hflex[hidx], lab, bootstrap=0)
            sensitivity[f"finger friction {mu:g}"] = {"kappa": r["kappa"], "agreement": r["agreement"],
                                                     "our_success": r["our_success"],
                                                     "reference_success": r["reference_success"]}
    n_labels = int(sum(s["grasps"] for s in summaries))
    cpu_labels = float(sum(s["cpu_seconds"] for s in summaries))
    png = Path(a.out).with_suffix(".png")
    _plot(plots, png)
    write_report(a.out, {
        "what": "our pybullet labels against ACRONYM's FleX labels on ACRONYM's own grasps",
        "reference": str(root), "physics": asdict(PhysicsConfig()), "objects": objects,
        "placement_invariance": invariance, "ablations_on_calibration_subset": ablations,
        "neighbours_on_calibration_object": {
            "note": "every mug grasp at the default and with one or a few constants moved: labels of a rigid "
                    "simulator are chaotic near slips, so nearby settings differ by about this much",
            "results": neighbours},
        "held_out_friction_sensitivity": {"note": "diagnostic on the held-out object, not used to set the defaults",
                                          "grasps": a.ablation_grasps, "results": sensitivity},
        "labelling_wall_seconds": wall, "workers": a.workers, "figure": png.name,
        "labels_per_cpu_second_over_both_objects": {
            "what": "the labelling run above (datagen label's code, --workers as given): all labels over the CPU "
                    "seconds of its labelling processes",
            "labels": n_labels, "cpu_seconds": cpu_labels, "labels_per_cpu_second": n_labels / cpu_labels},
        "speed_repeats": speed,
    })
    for kind, r in objects.items():
        ci = r["kappa_95ci"]
        print(f"{kind:6s} ({r['role']}): FleX {r['reference_success']:.3f} ours {r['our_success']:.3f} "
              f"agreement {r['agreement']:.3f} kappa {r['kappa']:.3f} [{ci[0]:.3f}, {ci[1]:.3f}] "
              f"{r['labels_per_cpu_second_per_core']:.1f} labels/CPU-s")
    print(f"invariance: {invariance['identical_reverse_order']:.4f} / {invariance['identical_chunks_of_7']:.4f}")
    print(f"speed over both objects: {speed['labels_per_cpu_second_least_time']:.1f} labels/CPU-s (least of "
          f"{speed['repeats']}), median {speed['labels_per_cpu_second_median_time']:.1f}")
    for k, v in ablations.items():
        print(f"  {k:50s} kappa {v['kappa']:.3f} success {v['our_success']:.3f}")
    for k, v in neighbours.items():
        print(f"  neighbour {k:42s} kappa {v['kappa']:.3f} success {v['our_success']:.3f}")
    for k, v in sensitivity.items():
        print(f"  held out, {k:39s} kappa {v['kappa']:.3f} success {v['our_success']:.3f}")


def _speed(work: list[tuple[dict, np.ndarray]], lib: Path, repeats: int) -> dict:
    """Labels per CPU-second at the default physics on ``work`` ((library row, (n, 4, 4) poses) per object),
    timed ``repeats`` times in this process (one core): the least and the median CPU time of the whole set."""
    from grasplab_datagen.grasps.physics import PhysicsConfig, ShakeSimulator
    from grasplab_datagen.objects.hulls import read_hull_obj

    n = sum(len(p) for _, p in work)
    times = []
    for _ in range(repeats):
        t = time.process_time()
        for row, poses in work:
            with ShakeSimulator(read_hull_obj(lib / row["hull_path"]), row["mass"], np.asarray(row["com"]),
                                row["friction"], PhysicsConfig(), inertia=np.asarray(row["inertia"])) as sim:
                sim.label(poses)
        times.append(time.process_time() - t)
    per = max(len(p) for _, p in work)
    return {"what": f"the first {per} poses of each object labelled {repeats} times at the default physics, "
                    "one process, one core (simulator set-up included)",
            "labels": n, "repeats": repeats, "cpu_seconds": times,
            "labels_per_cpu_second_least_time": n / min(times),
            "labels_per_cpu_second_median_time": n / float(np.median(times))}


def _histograms(widths: np.ndarray, approach_z: np.ndarray) -> dict:
    from grasplab_datagen.grasps.fidelity import APPROACH_BANDS, WIDTH_BANDS

    n = max(len(widths), 1)
    return {"width_between_pads_m": {f"{lo:g}-{min(hi, 0.08):g}": float(((widths >= lo) & (widths < hi)).sum() / n)
                                     for lo, hi in WIDTH_BANDS},
            "approach": {k: float(((approach_z >= lo) & (approach_z <= hi if hi == 1 else approach_z < hi)).sum() / n)
                         for k, (lo, hi) in APPROACH_BANDS.items()}}


def _plot(plots: dict, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(plots), figsize=(6 * len(plots), 8), squeeze=False)
    for col, (kind, (res, w, ws, _az, _azs)) in enumerate(plots.items()):
        ax = axes[0, col]
        bands = list(res["by_width_between_pads_m"]) + list(res["by_approach"])
        vals = [*res["by_width_between_pads_m"].values(), *res["by_approach"].values()]
        x = np.arange(len(bands))
        ax.bar(x - 0.2, [v["reference_success"] or 0 for v in vals], 0.4, label="FleX (ACRONYM)")
        ax.bar(x + 0.2, [v["our_success"] or 0 for v in vals], 0.4, label="ours (pybullet)")
        for xi, v in zip(x, vals, strict=True):
            ax.text(xi, 1.02, f"n={v['n']}", ha="center", fontsize=7)
        ax.set_xticks(x, [b.replace("-", "–") + (" m" if b[0].isdigit() else "") for b in bands], rotation=40,
                      ha="right", fontsize=8)
        ax.set_ylim(0, 1.1)
        ax.set_title(f"{kind} ({res['role']}): kappa {res['kappa']:.2f}, agreement {res['agreement']:.2f}")
        ax.set_ylabel("success rate")
        ax.legend(fontsize=8)
        ax = axes[1, col]
        bins = np.linspace(0, 0.08, 33)
        ax.hist([w, ws], bins=bins, label=["ACRONYM's grasps", "our sampler"], density=True)
        ax.set_xlabel("width of object between the pads (m)")
        ax.set_ylabel("density")
        ax.set_title(f"{kind}: sampler, same mesh")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
