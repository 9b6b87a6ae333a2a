"""``evaluation``: command-line interface (heavy imports stay inside the commands)."""

from __future__ import annotations

import json
from pathlib import Path

import click
from grasplab_core.cli import tool
from grasplab_core.gripper import MAX_OPENING

cli = tool("evaluation", "grasplab-evaluation", "GraspNet-1Billion AP, collision and refinement metrics: score predictions against scenes stores.")


@cli.command()
@click.option("--split", required=True, help="seen | similar | novel (GraspNet-1Billion also: test, train).")
@click.option("--data", type=click.Path(exists=True), help="Our views store (SHARDS.zarr) to evaluate on.")
@click.option("--graspnet-root", type=click.Path(exists=True, file_okay=False), help="A GraspNet-1Billion root.")
@click.option("--camera", type=click.Choice(["realsense", "kinect"]), default="realsense", show_default=True)
@click.option("--predictions", required=True, type=click.Path(), help="Folder of per-frame prediction files.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Report folder.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Processes (Dask) over scenes.")
@click.option("--allow-missing", is_flag=True, help="Score frames without a prediction file 0 instead of refusing.")
@click.option("--max-rows", default=250_000, show_default=True, type=click.IntRange(min=1),
              help="Refuse a prediction file with more grasps than this.")
@click.option("--details", is_flag=True, help="Also write OUT/details.csv: the per-grasp record of every frame "
              "(NMS, object, cut, collision, empty, colliding parts, min mu, rank) to compare with another evaluator.")
def ap(split: str, data: str | None, graspnet_root: str | None, camera: str, predictions: str, out: str,
       workers: int, allow_missing: bool, max_rows: int, details: bool) -> None:
    """GraspNet-1Billion AP of predictions: report.json, report.md, precision@k plot.

    \b
    evaluation ap --split novel --data data/novel-views.zarr --predictions preds/ --out report/
    evaluation ap --split novel --graspnet-root /data/graspnet --camera realsense --predictions dump/ --out report/
    """
    from grasplab_core.cli import writable_folder

    from grasplab_evaluation.predictions import check_predictions
    from grasplab_evaluation.protocol import Protocol
    from grasplab_evaluation.run import evaluate_ap, write_report
    from grasplab_evaluation.sources import GRASPNET_SPLITS, EmbeddedSource, GraspNetSource

    if (data is None) == (graspnet_root is None):
        raise click.UsageError("give exactly one of --data (our views store) or --graspnet-root")
    valid = ("seen", "similar", "novel") if data is not None else tuple(GRASPNET_SPLITS)
    if split not in valid:
        raise click.BadParameter(f"{split!r} is not a split of {'our datasets' if data else 'GraspNet-1Billion'}; "
                                 f"use one of {', '.join(valid)}", param_hint="'--split'")
    writable_folder(out, "--out")  # before the evaluation, not after it
    if data is not None:
        src = EmbeddedSource(data)
        if src.split is not None and src.split != split:
            raise click.UsageError(f"--split {split}: {data} holds '{src.split}' scenes")
        title = f"AP on {Path(data).name} ({split})"
    else:
        src = GraspNetSource(graspnet_root, camera, split)
        title = f"AP on GraspNet-1Billion {split} ({camera})"
    checked = check_predictions(src, predictions, allow_missing=allow_missing, max_rows=max_rows)
    rep = evaluate_ap(src, predictions, Protocol(), workers=workers, details=Path(out) / "details.csv" if details else None)
    rep["warnings"], rep["warning_count"] = checked + rep["warnings"], rep["warning_count"] + len(checked)
    write_report(rep, out, title)
    mu = rep["AP_mu"]
    click.echo(f"{title}: AP {rep['AP']:.2f}  AP0.8 {mu['0.8']:.2f}  AP0.4 {mu['0.4']:.2f}  over {rep['frames']} frames "
               f"({rep['timing']['wall_seconds']:.1f} s)")
    if rep["warning_count"]:
        click.echo(f"  {rep['warning_count']} warnings (first: {rep['warnings'][0]})")
    click.echo(f"  report: {Path(out) / 'report.md'}")


@cli.command()
@click.option("--data", required=True, type=click.Path(exists=True), help="Views store.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Prediction folder to write.")
@click.option("--seed", default=0, show_default=True)
def oracle(data: str, out: str, seed: int) -> None:
    """Write the dataset's own valid grasps as predictions (an upper reference for AP).

    \b
    evaluation oracle --data data/novel-views.zarr --out preds/oracle
    """
    from grasplab_evaluation.sources import write_oracle

    n = write_oracle(data, out, seed=seed)
    click.echo(f"wrote {n} prediction files to {out}")


@cli.command()
@click.option("--results", "results", multiple=True, required=True,
              help="NAME=FILE.npz with per-sample 'label' (1 colliding), 'score' (higher = colliding), 'scene'.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Report folder.")
@click.option("--threshold", default=0.5, show_default=True, help="Decision threshold on the scores.")
@click.option("--also-threshold", "also", type=float, multiple=True,
              help="Also report the learned models at this threshold (the thesis: 0.046; repeatable).")
def collision(results: tuple[str, ...], out: str, threshold: float, also: tuple[float, ...]) -> None:
    """Collision-classifier metrics of one or more methods on the same samples, with PR curves of both
    classes (Fig. 5.5: colliding, Fig. 5.6: valid; the analytic checks also as their decision's point).

    \b
    evaluation collision --results cgn=runs/cgn/test.npz --results mfcm=runs/mfcm.npz --out report/
    """
    import numpy as np
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.files import atomic_write_text

    from grasplab_evaluation.collision import collision_metrics, plot_pr, pr_curve
    from grasplab_evaluation.tables import run_info

    outp = Path(out)
    outp.mkdir(parents=True, exist_ok=True)
    rep, curves, curves_col, points, points_col = {}, {}, {}, {}, {}
    samples = None
    for item in results:
        name, _, path = item.partition("=")
        if not path:
            name, path = Path(item).stem, item
        z = read_artefact(path, "collision_scores", ("label", "score", "scene"))
        label, score, scene = z["label"], z["score"], z.get("scene")
        analytic = str(z.attrs.get("method")) in ("mfcm", "occlusion-aware")
        key = (len(label), int(np.sum(label)))
        if samples is not None and key != samples:
            raise click.UsageError(f"{path}: {key[0]} samples ({key[1]} colliding), the first results file has "
                                   f"{samples[0]} ({samples[1]}); compare methods on the same samples")
        samples = key
        analytic = analytic or name in ("mfcm", "occlusion-aware")
        rep[name] = collision_metrics(label, score, scene, threshold=threshold, also=() if analytic else also)
        rep[name]["source"] = run_info(path)  # the results file and the run (preset, steps) that made it
        rep[name]["analytic"] = analytic
        m = rep[name]
        p, r, _ = pr_curve((label == 0).astype(np.int64), -np.asarray(score, float))  # valid: low scores first
        pc, rc, _ = pr_curve((label == 1).astype(np.int64), np.asarray(score, float))
        if analytic:  # a decision, not a ranking: its point (the thesis draws MFCM so)
            points[f"{name} (decision)"] = (m["valid"]["precision"], m["valid"]["recall"])
            points_col[f"{name} (decision)"] = (m["colliding"]["precision"], m["colliding"]["recall"])
        curves[f"{name} (valid AP {m['valid']['average_precision']:.3f})"] = (p, r)
        curves_col[f"{name} (colliding AP {m['colliding']['average_precision']:.3f})"] = (pc, rc)
        click.echo(f"{name}: accuracy {m['accuracy']:.3f}  valid P/R {m['valid']['precision']:.3f}/{m['valid']['recall']:.3f}"
                   f"  colliding P/R {m['colliding']['precision']:.3f}/{m['colliding']['recall']:.3f}  weighted acc/F1 "
                   f"{m['weighted_accuracy']:.3f}/{m['weighted_f1']:.3f}  AUROC {m['auroc']:.3f}")
    atomic_write_text(outp / "collision.json", json.dumps(rep, indent=2))
    plot_pr(curves, str(outp / "collision_pr.png"), "Fig. 5.6 layout: valid-class PR (positives = valid grasps)", points)
    plot_pr(curves_col, str(outp / "collision_pr_colliding.png"),
            "Fig. 5.5 layout: colliding-class PR (positives = colliding grasps)", points_col)
    click.echo(f"  report: {outp / 'collision.json'}, {outp / 'collision_pr_colliding.png'}, {outp / 'collision_pr.png'}")


@cli.group()
def table() -> None:
    """Results tables in the thesis' layout, our numbers next to the thesis' (TABLE.md + TABLE.json)."""


@table.command("collision")
@click.option("--collision", "collision_report", type=click.Path(exists=True),
              help="`evaluation collision` report folder (collision.json) on the held-out COL samples: Table 5.7.")
@click.option("--refine", "refine_report", type=click.Path(exists=True),
              help="`evaluation refine` report folder: Table 5.9 (the thesis' settings).")
@click.option("--refine-extra", "refine_extra", multiple=True,
              help="NAME=REPORT_DIR: a refinement with other settings (greedy, other thresholds), a labelled extra row.")
@click.option("--data", type=click.Path(exists=True), help="The views store the samples come from (recorded in the table).")
@click.option("--predictions", "predictions_report", type=click.Path(exists=True),
              help="`evaluation collision` report on labelled predictions: Table 5.8 and Fig. 5.5 (stage 2).")
@click.option("--labels", type=click.Path(exists=True, dir_okay=False),
              help="The `evaluation label-predictions` file of those predictions (what they are, in the table).")
@click.option("--profile", help="The recipe profile that made the reports (recorded in the table).")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Table path without suffix (writes .md, .json).")
def table_collision(collision_report: str | None, refine_report: str | None, refine_extra: tuple[str, ...],
                    data: str | None, predictions_report: str | None, labels: str | None, profile: str | None,
                    out: str) -> None:
    """Tables 5.7-5.9 and Fig. 5.5 (Collision-GraspNet vs MFCM on COL samples and on predictions, refinement).

    \b
    evaluation table collision --collision reports/collision --predictions reports/predictions --labels labels.npz --refine reports/refine --out reports/table_collision
    """
    from grasplab_evaluation.tables import collision_tables, write_table

    if collision_report is None and predictions_report is None:
        raise click.UsageError("give --collision (held-out COL samples) and/or --predictions (labelled predictions)")
    extra = {}
    for item in refine_extra:
        name, _, path = item.partition("=")
        if not path or not Path(path).exists():
            raise click.BadParameter(f"{item!r}: expected NAME=REPORT_DIR of `evaluation refine`",
                                     param_hint="'--refine-extra'")
        extra[name] = path
    md, table = collision_tables(collision_report, refine_report, data=data, profile=profile,
                                 predictions=predictions_report, labels=labels, refine_extra=extra)
    path = write_table(md, table, out)
    click.echo(md)
    click.echo(f"wrote {path} and {Path(path).with_suffix('.json')}")


@table.command("ap")
@click.option("--report", "reports", multiple=True, required=True,
              help="NAME=REPORT_DIR (an `evaluation ap` report; repeat a NAME for its other splits).")
@click.option("--profile", help="The recipe profile that made the reports (recorded in the table).")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Table path without suffix (writes .md, .json).")
def table_ap(reports: tuple[str, ...], profile: str | None, out: str) -> None:
    """Tables 5.1-5.3: AP per split of each model next to the thesis' rows.

    \b
    evaluation table ap --report contact-graspnet=reports/ap-seen --report contact-graspnet=reports/ap-novel --out t
    """
    from grasplab_evaluation.tables import _load, ap_table, write_table

    rows: dict[str, dict[str, str]] = {}
    for item in reports:
        name, _, path = item.partition("=")
        if not path:
            raise click.UsageError(f"--report {item}: expected NAME=REPORT_DIR")
        split = (_load(path, "report.json").get("dataset") or {}).get("split", path)
        rows.setdefault(name, {})[split] = path
    md, data = ap_table(rows, profile=profile)
    path = write_table(md, data, out)
    click.echo(md)
    click.echo(f"wrote {path}")


@cli.command()
@click.option("--results", required=True, type=click.Path(exists=True),
              help="FILE.npz with per-proposal booleans attempted, accepted, collision_free, grasping.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Report folder.")
def refine(results: str, out: str) -> None:
    """The refinement table: attempted, successful, non-colliding (re-checked), still grasping, fully valid.

    \b
    evaluation refine --results runs/cgn/refined.npz --out report/
    """
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.files import atomic_write_text

    from grasplab_evaluation.collision import refinement_table
    from grasplab_evaluation.meshcheck import REFINE_SETTINGS

    z = read_artefact(results, "refinement_checks")
    t = refinement_table(z["attempted"], z["accepted"], z["collision_free"], z["grasping"], z.get("original_colliding"))
    t["settings"] = {k: z.attrs[k] for k in REFINE_SETTINGS if k in z.attrs}  # how `models refine` searched
    if "label" in z:  # the classifier on the refinement subset: attempted = classified colliding
        lab, att = z["label"] == 1, z["attempted"].astype(bool)
        t["classification"] = {"precision": float((lab & att).sum() / max(att.sum(), 1)),
                               "recall": float((lab & att).sum() / max(lab.sum(), 1)), "support": int(lab.sum()),
                               "proposals": int(len(lab))}
    if "frame" in z:
        t["proposals_from"] = "predictions"
    Path(out).mkdir(parents=True, exist_ok=True)
    atomic_write_text(Path(out) / "refine.json", json.dumps(t, indent=2, default=float))
    click.echo(" | ".join(f"{k} {t[k]}" for k in ("attempted", "successful", "non_colliding", "still_grasping",
                                                   "fully_valid")))
    if "attempted_truly_colliding" in t:
        click.echo(f"  of the {t['attempted_truly_colliding']} attempted that truly collided: {t['rescued_truly_colliding']} "
                   f"rescued ({t['rates']['rescued_of_truly_colliding']:.1%})")


def _frames_source(data: str | None, graspnet_root: str | None, camera: str, split: str | None):  # noqa: ANN202
    """The frames a command works on: our views store (--data) or a GraspNet-1Billion split (--graspnet-root)."""
    from grasplab_evaluation.sources import GRASPNET_SPLITS, EmbeddedSource, GraspNetSource

    if (data is None) == (graspnet_root is None):
        raise click.UsageError("give exactly one of --data (our views store) or --graspnet-root (with --split)")
    if data is not None:
        return EmbeddedSource(data)
    if split not in GRASPNET_SPLITS:
        raise click.BadParameter(f"{split!r}: with --graspnet-root give one of {', '.join(GRASPNET_SPLITS)}",
                                 param_hint="'--split'")
    return GraspNetSource(graspnet_root, camera, split)


def _source_options(f):  # noqa: ANN001, ANN202 - the --data / --graspnet-root options
    f = click.option("--split", help="With --graspnet-root: seen | similar | novel | test | train.")(f)
    f = click.option("--camera", type=click.Choice(["realsense", "kinect"]), default="realsense", show_default=True,
                     help="With --graspnet-root.")(f)
    f = click.option("--graspnet-root", type=click.Path(exists=True, file_okay=False),
                     help="Or a GraspNet-1Billion root (its models/ and annotations).")(f)
    return click.option("--data", type=click.Path(exists=True), help="Our views store the predictions were made on.")(f)


@cli.command("label-predictions")
@_source_options
@click.option("--predictions", required=True, type=click.Path(exists=True, file_okay=False),
              help="Prediction folder (`models predict`: %06d.npz per view, or DUMP/scene_%04d/<camera>/%04d.npy).")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Labels .npz to write.")
@click.option("--opening", default=MAX_OPENING, show_default=True, type=click.FloatRange(0, MAX_OPENING, min_open=True),
              help="Opening of the Panda collision mesh, m (it approaches fully open).")
@click.option("--min-points", default=5, show_default=True, type=click.IntRange(min=1),
              help="Object surface samples between the pads for 'grasping'.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Processes (Dask) over scenes.")
@click.option("--allow-missing", is_flag=True, help="Frames without a prediction file have no rows instead of refusing.")
def label_predictions_cmd(data: str | None, graspnet_root: str | None, camera: str, split: str | None, predictions: str,
                          out: str, opening: float, min_points: int, workers: int, allow_missing: bool) -> None:
    """Ground truth for every predicted grasp against the full scene meshes: colliding (the Panda mesh),
    grasping (object between the pads) and the AP protocol's grasp test (force closure).

    \b
    evaluation label-predictions --data data/test-views.zarr --predictions preds/contact --out labels.npz
    evaluation label-predictions --graspnet-root /data/graspnet --camera kinect --split test --predictions dump/ --out labels.npz
    """
    from grasplab_evaluation.label_predictions import label_predictions

    src = _frames_source(data, graspnet_root, camera, split)
    s = label_predictions(src, predictions, out, opening=opening, min_points=min_points, workers=workers,
                          allow_missing=allow_missing)
    n = max(s["predictions"], 1)
    click.echo(f"{s['predictions']} predictions on {s['frames']} frames: {s['colliding']} colliding "
               f"({s['colliding'] / n:.1%}), {s['grasping']} grasping, {s['success']} pass the protocol's grasp test "
               f"-> {out}")
    if s["warning_count"]:
        click.echo(f"  {s['warning_count']} warnings (first: {s['warnings'][0]})")


@cli.command()
@_source_options
@click.option("--refined", required=True, type=click.Path(exists=True), help="`models refine` output.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Results .npz for `evaluation refine`.")
def recheck(data: str | None, graspnet_root: str | None, camera: str, split: str | None, refined: str, out: str) -> None:
    """Re-check refined proposals on the full scene meshes (not by the model that refined them).

    \b
    evaluation recheck --data data/col-views.zarr --refined runs/refined.npz --out runs/refined-checked.npz
    evaluation recheck --graspnet-root /data/graspnet --split test --refined refined.npz --out checked.npz
    """
    from grasplab_core.artefacts import check_artefact, read_artefact

    from grasplab_evaluation.label_predictions import recheck_frames
    from grasplab_evaluation.meshcheck import recheck as run

    check_artefact(refined, "refinements")
    per_frame = "frame" in read_artefact(refined, "refinements", ("frame",))
    if per_frame:  # refined predictions (models refine --labels): frames of a views store or a GraspNet root
        s = recheck_frames(_frames_source(data, graspnet_root, camera, split), refined, out)
    else:  # refined held-out COL samples: views of a views store
        if data is None:
            raise click.UsageError(f"--refined {refined} holds views of a COL store: give that store with --data")
        s = run(data, refined, out)
    click.echo(f"re-checked {s['proposals']} proposals ({s['attempted']} refined, {s['attempted_truly_colliding']} "
               f"of them truly colliding before) -> {out}")


def main() -> None:
    """Entry point: a result, or one line on stderr (exit 2 usage, 1 data; :mod:`grasplab_core.cli`)."""
    from grasplab_core.cli import run

    run(cli, "evaluation")
