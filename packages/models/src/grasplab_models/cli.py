"""``models``: command-line interface (heavy imports stay inside the commands)."""

from __future__ import annotations

import json
import sys

import click
from grasplab_core.errors import GrasplabError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="grasplab-models")
def cli() -> None:
    """Contact-GraspNet, Collision-GraspNet and the GraspNet baseline: learn from views stores."""


@cli.command()
@click.argument("store", type=click.Path(exists=True))
def info(store: str) -> None:
    """Open a store through the shared schema (version-checked) and print its kind and row counts.

    \b
    models info data/shards.zarr
    """
    from grasplab_core.store import open_store

    st = open_store(store)
    click.echo(json.dumps({"kind": st.kind, "schema_version": st.header["schema_version"],
                           "counts": {g: st.n(g) for g in st.root.group_keys()}}, indent=2))


@cli.command()
@click.option("--model", "model_name", type=click.Choice(["collision-graspnet", "contact-graspnet"]),
              default="collision-graspnet", show_default=True)
@click.option("--preset", default="cpu-small", show_default=True,
              help="cgn-baseline, the nine variants of Tables 5.4-5.6, cpu-small, cpu-small-fast.")
@click.option("--data", required=True, type=click.Path(exists=True), help="COL views store (datagen render).")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Run folder (resumes when present).")
@click.option("--steps", default=300, show_default=True, help="Optimiser steps (batches).")
@click.option("--seed", default=0, show_default=True)
@click.option("--max-test", default=4000, show_default=True, help="Held-out samples to test on.")
@click.option("--features", is_flag=True,
              help="Contact-GraspNet: also feed the store's point_features (curvature: the CRV model).")
def train(model_name: str, preset: str, data: str, out: str, steps: int, seed: int, max_test: int,
          features: bool) -> None:
    """Train Collision-GraspNet (COL shards) or Contact-GraspNet (any shards), then test on held-out scenes.

    \b
    models train --preset cpu-small --data data/col-views.zarr --out runs/cgn-small --steps 300
    models train --model contact-graspnet --preset cpu-small --data data/col-views.zarr --out runs/contact
    """
    if model_name == "contact-graspnet":
        from grasplab_models.contact_train import train_contact

        m = train_contact(data, out, preset=preset, steps=steps, seed=seed, features=features)
        if "rank" in m:  # a non-zero rank of a torchrun launch: rank 0 reports
            return
        click.echo(f"contact-graspnet {preset}: held-out loss {m['test_total']:.3f} (bce {m['test_bce']:.3f}, "
                   f"add-s {m['test_adds']:.4f}, width {m['test_width']:.3f}), positive centres recall "
                   f"{m['test_positive_recall']:.3f} precision {m['test_positive_precision']:.3f} "
                   f"({m['train_seconds_this_run']:.0f} s training)")
        return
    from grasplab_models.collision_train import train as run

    m = run(data, out, preset=preset, steps=steps, seed=seed, max_test=max_test)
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
@click.option("--max-test", default=4000, show_default=True)
@click.option("--collision-thresh", default=0.01, show_default=True, help="MFCM threshold (graspnet-baseline: 0.01).")
def filter_cmd(method: str, data: str, out: str, seed: int, max_test: int, collision_thresh: float) -> None:
    """Analytic collision check of the held-out COL samples (the same ones `models train` tests on).

    \b
    models filter --method mfcm --data data/col-views.zarr --out runs/mfcm.npz
    """
    from grasplab_models.collision_train import baseline_scores

    m = baseline_scores(method, data, out, seed=seed, max_test=max_test, collision_thresh=collision_thresh)
    click.echo(f"{method}: accuracy {m['accuracy']:.3f}  colliding P/R {m['precision_colliding']:.3f}/"
               f"{m['recall_colliding']:.3f}  valid P/R {m['precision_valid']:.3f}/{m['recall_valid']:.3f} "
               f"({m['proposals_per_second']:.0f} proposals/s) -> {out}")


@cli.command()
@click.option("--checkpoint", required=True, type=click.Path(exists=True), help="Run folder or checkpoint.pt.")
@click.option("--data", required=True, type=click.Path(exists=True), help="COL views store.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Refined proposals .npz.")
@click.option("--tries", default=100, show_default=True)
@click.option("--search", type=click.Choice(["random", "greedy"]), default="random", show_default=True,
              help="random: the thesis' independent tries; greedy: rounds around the best try so far.")
@click.option("--accept", default=0.5, show_default=True,
              help="A try is accepted when its collision probability is below this (the thesis: 0.5).")
@click.option("--seed", default=0, show_default=True)
@click.option("--max-test", default=4000, show_default=True)
def refine(checkpoint: str, data: str, out: str, tries: int, search: str, accept: float, seed: int,
           max_test: int) -> None:
    """Refine the held-out proposals the model classifies as colliding (all tries batched).

    \b
    models refine --checkpoint runs/cgn-small --data data/col-views.zarr --tries 100 --out runs/refined.npz
    """
    import time

    import numpy as np
    from grasplab_core.reader import ViewReader

    from grasplab_models.collision_net import classify
    from grasplab_models.collision_train import col_samples, load_checkpoint, read_rows, test_subset
    from grasplab_models.refine import refine as run_random
    from grasplab_models.refine import refine_greedy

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
        colliding = classify(model, pts, poses) >= 0.5
        res = run(model, pts, poses[colliding], tries=tries, threshold=accept, seed=seed + int(v)) \
            if colliding.any() else None
        refined = poses.copy()
        acc = np.zeros(len(m), bool)
        ntries = np.zeros(len(m), np.int64)
        if res is not None:
            refined[colliding], acc[colliding], ntries[colliding] = res["pose"], res["accepted"], res["tries"]
        for k, val in (("view", sub.view[m]), ("grasp", sub.grasp[m]), ("label", sub.label[m]), ("original", poses),
                       ("pose", refined), ("attempted", colliding), ("accepted", acc), ("tries", ntries)):
            rows[k].append(val)
    cat = {k: np.concatenate(v) for k, v in rows.items()}
    np.savez(out, **cat)
    att = int(cat["attempted"].sum())
    click.echo(f"refined {int(cat['accepted'].sum())} of {att} proposals classified colliding "
               f"({time.perf_counter() - t0:.1f} s) -> {out}; re-check them with `evaluation recheck`")


@cli.command()
@click.option("--checkpoint", required=True, type=click.Path(exists=True), help="Contact-GraspNet run folder.")
@click.option("--data", required=True, type=click.Path(exists=True), help="Views store to predict on.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Prediction folder (%06d.npz per view).")
@click.option("--grasps", "n_grasps", default=200, show_default=True, help="Grasps per view.")
@click.option("--s-high", default=0.23, show_default=True, help="Score threshold for FPS coverage (thesis best: 0.18).")
@click.option("--s-low", default=0.19, show_default=True, help="Score threshold for the top-up (thesis best: 0.15).")
@click.option("--collision", help="Drop grasps called colliding by 'mfcm' or by a Collision-GraspNet run folder.")
def predict(checkpoint: str, data: str, out: str, n_grasps: int, s_high: float, s_low: float,
            collision: str | None) -> None:
    """Contact-GraspNet grasps for every view of a store, in the format `evaluation ap` reads.

    \b
    models predict --checkpoint runs/contact --data data/novel-views.zarr --out preds/contact
    """
    from grasplab_models.contact_train import predict_views

    s = predict_views(checkpoint, data, out, n_grasps=n_grasps, s_high=s_high, s_low=s_low, collision=collision)
    click.echo(f"{s['grasps']} grasps on {s['views']} views ({s['seconds_per_view']:.2f} s per view) -> {out}")
    if collision:
        click.echo(f"  {collision} dropped {s['dropped_as_colliding']} as colliding "
                   f"({s['filter_seconds_per_view']:.2f} s per view)")


def main() -> None:
    """Entry point: errors raised on purpose print one line and exit 2."""
    try:
        cli(standalone_mode=False)
    except click.exceptions.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except GrasplabError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
