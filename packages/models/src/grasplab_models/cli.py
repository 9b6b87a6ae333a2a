"""``models``: command-line interface (heavy imports stay inside the commands)."""

from __future__ import annotations

import json

import click
from grasplab_core.cli import tool
from grasplab_core.gripper import MAX_OPENING

cli = tool("models", "grasplab-models", "Contact-GraspNet, Collision-GraspNet and the GraspNet baseline: learn from views stores.")


@cli.command()
@click.option("--model", "model_name", type=click.Choice(["collision-graspnet", "contact-graspnet", "graspnet"]),
              default="collision-graspnet", show_default=True)
@click.option("--preset", default="cpu-small", show_default=True,
              help="Collision-GraspNet: cgn-baseline, the nine variants of Tables 5.4-5.6, cpu-small, cpu-small-fast; "
              "Contact-GraspNet: thesis, cpu-small, cpu; GraspNet: released, thesis, cpu-small, cpu (the `cpu` training profile).")
@click.option("--data", type=click.Path(exists=True), help="Views store (datagen render; COL for Collision-GraspNet).")
@click.option("--graspnet-root", type=click.Path(exists=True, file_okay=False),
              help="GraspNet baseline only: train on a GraspNet-1Billion root with its own labels (scenes 0-99).")
@click.option("--camera", type=click.Choice(["realsense", "kinect"]), default="realsense", show_default=True)
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Run folder (resumes when present).")
@click.option("--steps", default=300, show_default=True, type=click.IntRange(min=1), help="Optimiser steps (batches).")
@click.option("--seed", default=0, show_default=True)
@click.option("--max-test", default=4000, show_default=True, type=click.IntRange(min=1), help="Held-out samples to test on.")
@click.option("--features", type=click.Choice(["curvature"]),
              help="Contact-GraspNet: also feed the store's point_features (curvature: the CRV model).")
@click.option("--snapshot-every", default=0, show_default=True, type=click.IntRange(min=0),
              help="Keep a checkpoint copy every N steps (OUT/snapshots/: learning curves, shipped checkpoints' checks).")
@click.option("--stop-after", type=click.IntRange(min=1),
              help="Stop after N of the --steps schedule (its first N steps, bit for bit; a later run resumes it).")
def train(model_name: str, preset: str, data: str | None, graspnet_root: str | None, camera: str, out: str,
          steps: int, seed: int, max_test: int, features: str | None, snapshot_every: int,
          stop_after: int | None) -> None:
    """Train Collision-GraspNet (COL shards) or Contact-GraspNet (any shards), then test on held-out scenes.

    \b
    models train --preset cpu-small --data data/col-views.zarr --out runs/cgn-small --steps 300
    models train --model contact-graspnet --preset cpu-small --data data/col-views.zarr --out runs/contact
    """
    import os

    from grasplab_core.lock import output_lock

    if os.environ.get("RANK", "0") != "0":  # the other ranks of a torchrun launch: rank 0 holds the lock
        return _train(model_name, preset, data, graspnet_root, camera, out, steps, seed, max_test, features,
                      snapshot_every, stop_after)
    with output_lock(out):  # one writer per run folder
        _train(model_name, preset, data, graspnet_root, camera, out, steps, seed, max_test, features, snapshot_every,
               stop_after)


def _train(model_name: str, preset: str, data: str | None, graspnet_root: str | None, camera: str, out: str,
           steps: int, seed: int, max_test: int, features: str | None, snapshot_every: int = 0,
           stop_after: int | None = None) -> None:
    if model_name == "graspnet":
        from grasplab_models.graspnet.train import train_graspnet

        m = train_graspnet(data, out, preset=preset, steps=steps, seed=seed, graspnet_root=graspnet_root, camera=camera,
                           snapshot_every=snapshot_every, stop_after=stop_after)
        if "rank" in m:
            return
        click.echo(f"graspnet {preset}: held-out loss {m['test_total']:.3f} (objectness {m['test_objectness']:.3f}, "
                   f"view {m['test_view']:.4f}, angle {m['test_angle']:.3f}), objectness accuracy "
                   f"{m['test_objectness_accuracy']:.3f} ({m['train_seconds_this_run']:.0f} s training)")
        return
    if data is None or graspnet_root is not None:
        raise click.UsageError(f"--model {model_name} trains on a views store: give --data (--graspnet-root is for "
                               "--model graspnet)")
    if model_name == "contact-graspnet":
        from grasplab_models.contact.train import train_contact

        m = train_contact(data, out, preset=preset, steps=steps, seed=seed, features=features is not None,
                          snapshot_every=snapshot_every, stop_after=stop_after)
        if "rank" in m:  # a non-zero rank of a torchrun launch: rank 0 reports
            return
        click.echo(f"contact-graspnet {preset}: held-out loss {m['test_total']:.3f} (bce {m['test_bce']:.3f}, "
                   f"add-s {m['test_adds']:.4f}, width {m['test_width']:.3f}), positive centres recall "
                   f"{m['test_positive_recall']:.3f} precision {m['test_positive_precision']:.3f} "
                   f"({m['train_seconds_this_run']:.0f} s training)")
        return
    from grasplab_models.collision.train import train as run

    m = run(data, out, preset=preset, steps=steps, seed=seed, max_test=max_test, snapshot_every=snapshot_every,
            stop_after=stop_after)
    if "rank" in m:
        return
    click.echo(f"{preset}: test accuracy {m['accuracy']:.3f}  colliding P/R {m['precision_colliding']:.3f}/"
               f"{m['recall_colliding']:.3f}  valid P/R {m['precision_valid']:.3f}/{m['recall_valid']:.3f} "
               f"on {m['test_samples']} samples ({m['proposals_per_second']:.0f} proposals/s)")
    click.echo(f"  run: {out} (checkpoint.pt, metrics.json, test.npz, curves.png)")


@cli.command("filter")
@click.option("--method", type=click.Choice(["mfcm", "occlusion-aware"]), required=True)
@click.option("--data", required=True, type=click.Path(exists=True), help="COL views store.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Results .npz (label, score, scene).")
@click.option("--seed", default=0, show_default=True, help="The seed of the training run to compare with.")
@click.option("--max-test", default=4000, show_default=True, type=click.IntRange(min=1))
@click.option("--collision-thresh", default=0.01, show_default=True, type=click.FloatRange(min=0, min_open=True), help="MFCM threshold (graspnet-baseline: 0.01).")
def filter_cmd(method: str, data: str, out: str, seed: int, max_test: int, collision_thresh: float) -> None:
    """Analytic collision check of the held-out COL samples (the same ones `models train` tests on).

    \b
    models filter --method mfcm --data data/col-views.zarr --out runs/mfcm.npz
    """
    from grasplab_models.collision.train import baseline_scores

    m = baseline_scores(method, data, out, seed=seed, max_test=max_test, collision_thresh=collision_thresh)
    click.echo(f"{method}: accuracy {m['accuracy']:.3f}  colliding P/R {m['precision_colliding']:.3f}/"
               f"{m['recall_colliding']:.3f}  valid P/R {m['precision_valid']:.3f}/{m['recall_valid']:.3f} "
               f"({m['proposals_per_second']:.0f} proposals/s) -> {out}")


def _frames(data: str | None, graspnet_root: str | None, camera: str, split: str | None, points: int, seed: int):  # noqa: ANN202
    """The frames predictions were made on: a views store (--data) or a GraspNet-1Billion split."""
    from grasplab_models.on_predictions import RootFrames, ViewFrames

    if (data is None) == (graspnet_root is None):
        raise click.UsageError("give the frames the predictions were made on: --data (a views store) or "
                               "--graspnet-root with --split")
    if data is not None:
        return ViewFrames(data)
    from grasplab_core.graspnet import SPLITS

    if split not in SPLITS:
        raise click.BadParameter(f"{split!r}: with --graspnet-root give one of {', '.join(SPLITS)}", param_hint="'--split'")
    return RootFrames(graspnet_root, camera, split, points=points, seed=seed)


def _prediction_options(f):  # noqa: ANN001, ANN202 - the options naming labelled predictions and their frames
    f = click.option("--points", default=20000, show_default=True, type=click.IntRange(min=1),
                     help="With --graspnet-root: points sampled from each depth image (as `models predict`).")(f)
    f = click.option("--split", help="With --graspnet-root: seen | similar | novel | test | train.")(f)
    f = click.option("--camera", type=click.Choice(["realsense", "kinect"]), default="realsense", show_default=True,
                     help="With --graspnet-root.")(f)
    f = click.option("--graspnet-root", type=click.Path(exists=True, file_okay=False),
                     help="Or the GraspNet-1Billion root the predictions were made on.")(f)
    f = click.option("--predictions", type=click.Path(exists=True, file_okay=False),
                     help="The prediction folder (`models predict`) the labels belong to.")(f)
    return click.option("--labels", type=click.Path(exists=True, dir_okay=False),
                        help="Predictions labelled on the full meshes (`evaluation label-predictions`).")(f)


@cli.command("classify-predictions")
@click.option("--method", required=True,
              help="'mfcm', 'occlusion-aware' or a Collision-GraspNet run folder (the thesis: each preset vs MFCM).")
@click.option("--data", type=click.Path(exists=True), help="The views store the predictions were made on.")
@_prediction_options
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Results .npz (label, score, scene, frame, row).")
@click.option("--max-samples", type=click.IntRange(min=1), help="Score a seeded subset of this size (the same for every method).")
@click.option("--collision-thresh", default=0.01, show_default=True, type=click.FloatRange(min=0, min_open=True),
              help="MFCM / occlusion-aware threshold (graspnet-baseline: 0.01).")
@click.option("--seed", default=0, show_default=True)
def classify_predictions_cmd(method: str, data: str | None, labels: str | None, predictions: str | None,
                             graspnet_root: str | None, camera: str, split: str | None, points: int, out: str,
                             max_samples: int | None, collision_thresh: float, seed: int) -> None:
    """Collision verdicts on labelled predictions (thesis §5.3.2, Table 5.8, Fig. 5.5-5.6): what
    `evaluation collision` compares.

    \b
    models classify-predictions --method runs/cgn-larger --data data/test-views.zarr --predictions preds/ --labels labels.npz --out scores/cgn-larger.npz
    models classify-predictions --method mfcm --graspnet-root /data/graspnet --split test --predictions dump/ --labels labels.npz --out scores/mfcm.npz
    """
    from grasplab_models.on_predictions import classify_predictions

    if labels is None or predictions is None:
        raise click.UsageError("give --labels (evaluation label-predictions) and --predictions (their folder)")
    if method not in ("mfcm", "occlusion-aware"):
        from pathlib import Path

        from grasplab_models.checkpoints import read_checkpoint

        if not Path(method).exists():
            raise click.BadParameter(f"{method!r}: 'mfcm', 'occlusion-aware' or a Collision-GraspNet run folder",
                                     param_hint="'--method'")
        read_checkpoint(method, "collision-graspnet", "`models classify-predictions --method`")
    frames = _frames(data, graspnet_root, camera, split, points, seed)
    m = classify_predictions(method, frames, predictions, labels, out, max_samples=max_samples, seed=seed,
                             collision_thresh=collision_thresh)
    click.echo(f"{m['preset']}: {m['samples']} predictions ({m['colliding']} colliding on the meshes), accuracy "
               f"{m['accuracy']:.3f} at its decision ({m['proposals_per_second']:.0f} proposals/s) -> {out}")


@cli.command()
@click.option("--checkpoint", required=True, type=click.Path(exists=True), help="Run folder or checkpoint.pt.")
@click.option("--data", type=click.Path(exists=True),
              help="COL views store (its held-out samples), or with --labels the views store the predictions were made on.")
@_prediction_options
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Refined proposals .npz.")
@click.option("--tries", default=100, show_default=True, type=click.IntRange(min=1))
@click.option("--search", type=click.Choice(["random", "greedy"]), default="random", show_default=True,
              help="random: the thesis' independent tries; greedy: rounds around the best try so far.")
@click.option("--threshold", default=0.5, show_default=True, type=click.FloatRange(0, 1),
              help="A proposal is classified colliding (and refined) when its probability is at least this (thesis: 0.5).")
@click.option("--accept", default=0.5, show_default=True, type=click.FloatRange(0, 1),
              help="A try is accepted when its collision probability is below this (the thesis: 0.5).")
@click.option("--pivot", type=click.Choice(["centre", "hand"]), default="centre", show_default=True,
              help="Rotate about the point between the pads (centre) or the hand base (hand: the thesis' R P, t + d).")
@click.option("--min-points", default=5, show_default=True, type=click.IntRange(min=1),
              help="Observed points between the Panda pads (0.08 m) a try needs.")
@click.option("--scene", "scenes", type=int, multiple=True, help="With --labels: refine only these scenes' predictions.")
@click.option("--seed", default=0, show_default=True)
@click.option("--max-test", default=4000, show_default=True, type=click.IntRange(min=1),
              help="COL samples: the held-out samples to refine; with --labels: at most this many predictions.")
def refine(checkpoint: str, data: str | None, labels: str | None, predictions: str | None, graspnet_root: str | None,
           camera: str, split: str | None, points: int, out: str, tries: int, search: str, threshold: float,
           accept: float, pivot: str, min_points: int, scenes: tuple[int, ...], seed: int, max_test: int) -> None:
    """Refine the proposals the model classifies as colliding (all tries batched): the held-out COL
    samples, or labelled predictions (--labels, thesis §5.3.3).

    \b
    models refine --checkpoint runs/cgn-small --data data/col-views.zarr --tries 100 --out runs/refined.npz
    models refine --checkpoint runs/cgn-larger --data data/test-views.zarr --predictions preds/ --labels labels.npz --out refined.npz
    """
    import time

    import numpy as np

    from grasplab_models.checkpoints import read_checkpoint

    read_checkpoint(checkpoint, "collision-graspnet", "`models refine`")
    if labels is not None or predictions is not None or graspnet_root is not None:
        if labels is None or predictions is None:
            raise click.UsageError("refining predictions needs --labels (evaluation label-predictions) and --predictions")
        from grasplab_models.on_predictions import refine_predictions

        frames = _frames(data, graspnet_root, camera, split, points, seed)
        s = refine_predictions(checkpoint, frames, predictions, labels, out, threshold=threshold, tries=tries,
                               search=search, accept=accept, max_samples=max_test, scenes=list(scenes) or None,
                               seed=seed, pivot=pivot, min_points=min_points)
        click.echo(f"refined {s['accepted']} of {s['attempted']} predictions classified colliding (of {s['proposals']}; "
                   f"{s['seconds']:.1f} s) -> {out}; re-check them with `evaluation recheck`")
        return
    if data is None:
        raise click.UsageError("give --data (a COL views store), or --labels and --predictions")
    if scenes:
        raise click.UsageError("--scene goes with --labels")
    from grasplab_core.reader import ViewReader

    from grasplab_models.collision.net import classify
    from grasplab_models.collision.refine import refine as run_random
    from grasplab_models.collision.refine import refine_greedy
    from grasplab_models.collision.train import col_samples, load_checkpoint, read_rows, test_subset

    run = refine_greedy if search == "greedy" else run_random
    model = load_checkpoint(checkpoint)
    r = ViewReader(data)
    _, test_s = col_samples(r)
    sub = test_subset(test_s, max_test, seed)
    poses_arr = r.store["view_grasps"]["cam_from_grasp"]
    rows = {k: [] for k in ("view", "grasp", "label", "original", "pose", "attempted", "accepted", "tries")}
    t0 = time.perf_counter()
    for v in np.unique(sub.view):
        m = np.flatnonzero(sub.view == v)
        pts = np.asarray(r.store["views"]["points"][int(v)])
        poses = read_rows(poses_arr, sub.grasp[m]).astype(np.float64)
        colliding = classify(model, pts, poses) >= threshold
        res = run(model, pts, poses[colliding], tries=tries, threshold=accept, seed=seed + int(v), pivot=pivot,
                  min_points=min_points) if colliding.any() else None
        refined = poses.copy()
        acc = np.zeros(len(m), bool)
        ntries = np.zeros(len(m), np.int64)
        if res is not None:
            refined[colliding], acc[colliding], ntries[colliding] = res["pose"], res["accepted"], res["tries"]
        for k, val in (("view", sub.view[m]), ("grasp", sub.grasp[m]), ("label", sub.label[m]), ("original", poses),
                       ("pose", refined), ("attempted", colliding), ("accepted", acc), ("tries", ntries)):
            rows[k].append(val)
    cat = {k: np.concatenate(v) for k, v in rows.items()}
    from pathlib import Path

    run_dir = Path(checkpoint) if Path(checkpoint).is_dir() else Path(checkpoint).parent
    run_cfg = json.loads((run_dir / "config.json").read_text()) if (run_dir / "config.json").exists() else {}
    from grasplab_core.artefacts import write_artefact

    write_artefact(out, "refinements", cat, search=search, accept=accept, max_tries=tries,
                   checkpoint=str(Path(checkpoint).resolve()), preset=str(run_cfg.get("preset")),
                   steps=int(run_cfg.get("steps") or -1), threshold=threshold, pivot=pivot,
                   min_points=min_points)  # how this file was made
    att = int(cat["attempted"].sum())
    click.echo(f"refined {int(cat['accepted'].sum())} of {att} proposals classified colliding "
               f"({time.perf_counter() - t0:.1f} s) -> {out}; re-check them with `evaluation recheck`")


def _depth_options(f):  # noqa: ANN001, ANN202 - shared click options for a real depth image
    f = click.option("--depth-scale", type=click.FloatRange(min=0, min_open=True), help="Stored depth units per metre (default: 1 for float .npy, "
                     "1000 for 16-bit .png).")(f)
    f = click.option("--segmap", type=click.Path(exists=True, dir_okay=False), help="Segmentation (.npy/.png), 0 = none.")(f)
    f = click.option("--K", "K", type=click.Path(exists=True, dir_okay=False),
                     help="Intrinsics: 3x3 .txt/.npy or .json with fx, fy, cx, cy.")(f)
    return click.option("--depth", type=click.Path(exists=True, dir_okay=False),
                        help="A depth image (.npy metres or 16-bit .png millimetres) instead of --data.")(f)


def _opening(value: str) -> float | str:
    """--opening: an opening in m, 'predicted' or 'contact'."""
    if value in ("predicted", "contact"):
        return value
    try:
        w = float(value)
    except ValueError:
        raise click.BadParameter(f"{value!r}: an opening in m, 'predicted' or 'contact'", param_hint="'--opening'") from None
    if not 0 < w <= 0.1:
        raise click.BadParameter(f"{w}: an opening in (0, 0.1] m", param_hint="'--opening'")
    return w


@cli.command()
@click.option("--checkpoint", required=True, type=click.Path(exists=True),
              help="Contact-GraspNet (plain or CRV) or GraspNet run folder.")
@click.option("--data", type=click.Path(exists=True), help="Views store to predict on (every view).")
@click.option("--graspnet-root", type=click.Path(exists=True, file_okay=False),
              help="Or a GraspNet-1Billion root: every frame of --split, dumped as DUMP/scene_%04d/<camera>/%04d.npy.")
@click.option("--camera", type=click.Choice(["realsense", "kinect"]), default="realsense", show_default=True,
              help="With --graspnet-root: which camera's frames.")
@click.option("--scene", "scenes", type=int, multiple=True, help="With --graspnet-root: only these scenes (repeatable).")
@click.option("--restart", is_flag=True, help="With --graspnet-root: replace an earlier run's dump instead of resuming.")
@_depth_options
@click.option("--crv", type=click.Path(exists=True, dir_okay=False),
              help="With --depth and a CRV checkpoint: the curvature image (RGB .png) aligned with the depth.")
@click.option("--local-regions", is_flag=True, help="Depth image: predict per segment in a cube around it (needs --segmap).")
@click.option("--out", required=True, type=click.Path(),
              help="--data: prediction folder (%06d.npz per view); --graspnet-root: the dump folder; --depth: one grasps .npz.")
@click.option("--grasps", "n_grasps", default=2048, show_default=True, type=click.IntRange(min=1),
              help="Contact-GraspNet: fill up to this many grasps per view (per segment with regions; thesis: 2048).")
@click.option("--s-high", default=0.23, show_default=True, type=click.FloatRange(0, 1), help="Score threshold for FPS coverage (thesis best: 0.18).")
@click.option("--s-low", default=0.19, show_default=True, type=click.FloatRange(0, 1), help="Score threshold for the top-up (thesis best: 0.15).")
@click.option("--collision", help="Drop grasps called colliding by 'mfcm' or by a Collision-GraspNet run folder.")
@click.option("--split", help="--data: refuse a store rendered from scenes of another split (seen | similar | novel); "
              "--graspnet-root: the split to predict (seen | similar | novel | test | train).")
@click.option("--opening", default=str(MAX_OPENING), show_default=True,
              help="The gripper opening written: in m (the Panda approaches open), 'predicted' (Contact-GraspNet: "
                   "the reference's min(w + 0.005, 0.08) of the predicted contact width; GraspNet with --data: the "
                   "release's 1.2 x its width head) or 'contact' (the predicted contact width itself; it is also "
                   "written as contact_width). On a GraspNet-1Billion root GraspNet keeps the release's widths.")
@click.option("--points", default=20000, show_default=True, type=click.IntRange(min=1),
              help="--depth / --graspnet-root: points sampled from each depth image.")
@click.option("--seed", default=0, show_default=True)
def predict(checkpoint: str, data: str | None, graspnet_root: str | None, camera: str, scenes: tuple[int, ...],
            restart: bool, depth: str | None, K: str | None, segmap: str | None, depth_scale: float | None,
            crv: str | None, local_regions: bool, out: str, n_grasps: int, s_high: float, s_low: float,
            collision: str | None, split: str | None, opening: str, points: int, seed: int) -> None:
    """Grasps for every view of a store or every frame of a GraspNet-1Billion split (what `evaluation ap`
    reads), or for one depth image.

    \b
    models predict --checkpoint runs/contact --data data/novel-views.zarr --out preds/contact
    models predict --checkpoint runs/contact-crv --graspnet-root /data/graspnet --camera kinect --split test --out dump/
    models predict --checkpoint runs/contact --depth depth.npy --K K.txt --segmap seg.png --local-regions --out g.npz
    """
    opening_w = _opening(opening)
    if sum(x is not None for x in (data, depth, graspnet_root)) != 1:
        raise click.UsageError("give either --data (a views store), --graspnet-root (with --split) or --depth with --K "
                               "(a depth image)")
    if (scenes or restart) and graspnet_root is None:
        raise click.UsageError("--scene and --restart go with --graspnet-root")
    if crv is not None and depth is None:
        raise click.UsageError("--crv goes with --depth (a views store carries its curvature channels, a GraspNet "
                               "root its crv/ images)")
    if collision not in (None, "mfcm"):
        from grasplab_models.checkpoints import read_checkpoint

        read_checkpoint(collision, "collision-graspnet", "`models predict --collision`")
    if depth is not None:
        return _predict_depth(checkpoint, depth, K, segmap, depth_scale, crv, local_regions, out, n_grasps, s_high,
                              s_low, collision, opening_w, points, seed)
    if graspnet_root is not None:
        from grasplab_core.graspnet import SPLITS

        if split not in SPLITS:
            raise click.BadParameter(f"{split!r}: with --graspnet-root give one of {', '.join(SPLITS)}",
                                     param_hint="'--split'")
        return _predict_root(checkpoint, graspnet_root, camera, split, list(scenes) or None, restart, out, n_grasps,
                             s_high, s_low, collision, opening_w, local_regions, points, seed)
    if split is not None:
        if split not in ("seen", "similar", "novel"):
            raise click.BadParameter(f"{split!r}: with --data give one of seen, similar, novel", param_hint="'--split'")
        from grasplab_core.errors import StoreError
        from grasplab_core.store import read_header

        found = None
        try:
            scenes_store = read_header(data).get("scenes_store")
            found = (read_header(scenes_store).get("config") or {}).get("split") if scenes_store else None
        except StoreError:
            pass  # the scenes store moved: nothing to check against
        if found is not None and found != split:
            raise click.UsageError(f"--split {split}: {data} was rendered from '{found}' scenes")
    from grasplab_core.lock import output_lock

    from grasplab_models.checkpoints import read_checkpoint
    from grasplab_models.predict import MODELS

    read_checkpoint(checkpoint, MODELS, "`models predict --data`")  # before the lock: a wrong file says so first
    with output_lock(out):  # one writer per prediction folder
        _predict_views(checkpoint, data, out, n_grasps, s_high, s_low, collision, opening_w)


def _predict_depth(checkpoint: str, depth: str, K: str | None, segmap: str | None, depth_scale: float | None,
                   crv: str | None, local_regions: bool, out: str, n_grasps: int, s_high: float, s_low: float,
                   collision: str | None, opening: float | str, points: int, seed: int) -> None:
    import time

    from grasplab_core.observation import load_observation

    from grasplab_models.checkpoints import read_checkpoint
    from grasplab_models.contact.train import load_contact
    from grasplab_models.observe import predict_observation, read_feature_image
    from grasplab_models.predict import save_grasps

    if K is None:
        raise click.UsageError("--depth needs --K (the camera intrinsics)")
    read_checkpoint(checkpoint, "contact-graspnet", "`models predict --depth`")
    obs = load_observation(depth, K, segmap, depth_scale)
    feats = read_feature_image(crv, obs.depth.shape) if crv is not None else None
    t = time.perf_counter()
    g = predict_observation(load_contact(checkpoint), obs, n_grasps=n_grasps, local_regions=local_regions,
                            s_high=s_high, s_low=s_low, collision=collision, seed=seed, points=points,
                            opening=opening, features=feats)
    secs = time.perf_counter() - t
    save_grasps(out, g)
    click.echo(f"{len(g['score'])} grasps in {secs:.2f} s -> {out} (cam_from_grasp, opening, score, contact, "
               f"segment); picture: models show --grasps {out} --depth {depth} --K {K} --out grasps.png")


def _predict_root(checkpoint: str, root: str, camera: str, split: str, scenes: list[int] | None, restart: bool,
                  out: str, n_grasps: int, s_high: float, s_low: float, collision: str | None, opening: float | str,
                  local_regions: bool, points: int, seed: int) -> None:
    from grasplab_core.cli import writable_folder
    from grasplab_core.lock import output_lock

    from grasplab_models.predict_root import predict_graspnet_root

    writable_folder(out, "--out")
    with output_lock(out):  # one writer per dump
        s = predict_graspnet_root(checkpoint, root, camera, split, out, n_grasps=n_grasps, s_high=s_high, s_low=s_low,
                                  collision=collision, opening=opening, local_regions=local_regions, points=points,
                                  seed=seed, scenes=scenes, restart=restart)
    click.echo(f"{s['model']} on GraspNet-1Billion {split} ({camera}): {s['n_frames']} frames ({s['predicted_now']} "
               f"predicted now, {s['resumed']} already there; {s['grasps_now']} grasps, {s['seconds_per_frame']:.2f} s "
               f"per frame) -> {out}/scene_XXXX/{camera}/NNNN.npy")
    click.echo(f"  score it: evaluation ap --graspnet-root {root} --camera {camera} --split {split} --predictions {out} "
               "--out REPORT")


def _predict_views(checkpoint: str, data: str, out: str, n_grasps: int, s_high: float, s_low: float,
                   collision: str | None, opening: float | str) -> None:
    from grasplab_models.predict import predict_views

    s = predict_views(checkpoint, data, out, n_grasps=n_grasps, s_high=s_high, s_low=s_low, collision=collision,
                      opening=opening)
    click.echo(f"{s['grasps']} grasps on {s['views']} views ({s['seconds_per_view']:.2f} s per view) -> {out}")
    if collision:
        click.echo(f"  {collision} dropped {s['dropped_as_colliding']} as colliding "
                   f"({s['filter_seconds_per_view']:.2f} s per view)")


@cli.command()
@click.option("--grasps", "grasps_path", required=True, type=click.Path(exists=True, dir_okay=False),
              help="A grasps .npz (models predict --depth, or one file of a prediction folder).")
@click.option("--depth", type=click.Path(exists=True, dir_okay=False), help="The depth image, drawn underneath.")
@click.option("--K", "K", type=click.Path(exists=True, dir_okay=False), help="Intrinsics of the depth image.")
@click.option("--data", type=click.Path(exists=True), help="Or: the views store the grasps belong to.")
@click.option("--view", default=0, show_default=True, type=click.IntRange(min=0), help="With --data: which view.")
@click.option("--depth-scale", type=click.FloatRange(min=0, min_open=True), help="As in predict.")
@click.option("--max-grasps", default=100, show_default=True, type=click.IntRange(min=1), help="Draw the best N.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="PNG to write.")
def show(grasps_path: str, depth: str | None, K: str | None, data: str | None, view: int, depth_scale: float | None,
         max_grasps: int, out: str) -> None:
    """Picture from the camera: the depth in grey, the grippers coloured by score.

    \b
    models show --grasps g.npz --depth depth.npy --K K.txt --out grasps.png
    models show --grasps preds/contact/000003.npz --data data/novel-views.zarr --view 3 --out v3.png
    """
    from grasplab_core.artefacts import read_artefact

    from grasplab_models.observe import plot_grasps

    g = read_artefact(grasps_path, "grasps").arrays
    if data is not None:
        item = _view(data, view, images=True)
        d, intr = item["depth"], item["intrinsics"]
    elif depth is not None and K is not None:
        from grasplab_core.observation import load_observation

        obs = load_observation(depth, K, None, depth_scale)
        d, intr = obs.depth, obs.K
    else:
        raise click.UsageError("give --depth with --K, or --data with --view")
    plot_grasps(g, intr, out, d.shape, depth=d, max_grasps=max_grasps)
    click.echo(f"wrote {out}")


def _view(data: str, view: int, images: bool = False) -> dict:
    """View ``view`` of a views store (``--view`` out of range is a usage error naming the range)."""
    from grasplab_core.errors import OptionError
    from grasplab_core.reader import ViewReader

    r = ViewReader(data, images=images)
    if view >= len(r):
        raise OptionError(f"--view {view}: {data} has views 0-{len(r) - 1}")
    return r[view]


def _proposals(path: str) -> tuple[object, object]:
    """(cam_from_grasp (P, 4, 4), opening (P,) m) from a grasps .npz or a GraspNet (P, 17) .npy (its width column)."""
    from pathlib import Path

    from grasplab_core.artefacts import read_artefact
    from grasplab_core.grasps import graspnet_to_pose

    if Path(path).suffix == ".npy":
        pose, width, _ = graspnet_to_pose(read_artefact(path, "graspnet_rows")[""])
        return pose, width
    import numpy as np

    z = read_artefact(path, "grasps", ("cam_from_grasp", "opening"), require=("cam_from_grasp",))  # else MAX_OPENING
    pose = z["cam_from_grasp"]
    return pose, z["opening"] if "opening" in z else np.full(len(pose), MAX_OPENING)


@cli.command()
@click.option("--checkpoint", required=True, type=click.Path(exists=True), help="Collision-GraspNet run folder.")
@click.option("--grasps", "grasps_path", required=True, type=click.Path(exists=True, dir_okay=False),
              help="Proposals: a grasps .npz (cam_from_grasp) or GraspNet rows (P, 17) .npy, camera frame.")
@click.option("--data", type=click.Path(exists=True), help="The scene: a views store ...")
@click.option("--view", default=0, show_default=True, type=click.IntRange(min=0), help="... and its view.")
@_depth_options
@click.option("--threshold", default=0.5, show_default=True, type=click.FloatRange(0, 1), help="Colliding when the probability is at least this.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Labelled .npz (score, colliding).")
def classify(checkpoint: str, grasps_path: str, data: str | None, view: int, depth: str | None, K: str | None,
             segmap: str | None, depth_scale: float | None, threshold: float, out: str) -> None:
    """Collision probabilities of proposals against a view of a store or a real depth image.

    \b
    models classify --checkpoint runs/cgn-fast --data data/col-views.zarr --view 0 --grasps g.npz --out labelled.npz
    models classify --checkpoint runs/cgn-fast --depth depth.npy --K K.txt --grasps g.npz --out labelled.npz
    """
    import time

    import numpy as np

    from grasplab_models.checkpoints import read_checkpoint
    from grasplab_models.collision.net import classify as run
    from grasplab_models.collision.train import load_checkpoint
    from grasplab_models.predict import save_grasps

    read_checkpoint(checkpoint, "collision-graspnet", "`models classify`")
    pose, opening = _proposals(grasps_path)
    if data is not None:
        pts = _view(data, view)["points"]
    elif depth is not None and K is not None:
        from grasplab_core.observation import load_observation

        pts, _ = load_observation(depth, K, segmap, depth_scale).points(20000)
    else:
        raise click.UsageError("give the scene: --data with --view, or --depth with --K")
    t = time.perf_counter()
    score = run(load_checkpoint(checkpoint), pts, pose)
    secs = time.perf_counter() - t
    col = score >= threshold
    save_grasps(out, {"cam_from_grasp": np.asarray(pose), "opening": np.asarray(opening), "score": score,
                      "colliding": col})
    click.echo(f"{int(col.sum())} of {len(col)} proposals colliding at p >= {threshold} "
               f"({len(col) / max(secs, 1e-9):.0f} proposals/s) -> {out}")


def main() -> None:
    """Entry point: a result, or one line on stderr (exit 2 usage, 1 data; :mod:`grasplab_core.cli`)."""
    from grasplab_core.cli import run

    run(cli, "models")


if __name__ == "__main__":
    main()
