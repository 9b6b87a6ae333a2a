"""Learning curves in AP: every snapshot of a training run predicted and scored on a test store.

For each ``NAME=RUN`` (a run folder trained with ``models train --snapshot-every N``) and each
snapshot ``RUN/snapshots/step_%06d.pt`` (and the final checkpoint), predictions on ``--data`` (optionally
filtered: ``--collision mfcm``), the AP with its per-view CI (:mod:`learning_eval`), the training CPU
seconds at that step (the run's ``log.jsonl``) and the training views and scenes seen so far (step x
batch; scenes = views / views per scene of the training store). Writes a report and a figure (AP
against steps and against scenes seen).

Usage: python benchmarks/learning_curves.py OUT.json FIG.png --data TEST.zarr --split novel
       NAME=RUN [NAME=RUN ...] [--collision mfcm] [--every K] [--s-low 0]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))


def predict(ckpt: Path, data: str, out: Path, collision: str | None, s_low: float = 0.19) -> None:
    from grasplab_models.checkpoints import read_checkpoint
    from grasplab_models.predict import MODELS, predict_views

    kind = read_checkpoint(ckpt)["model_type"]
    if kind in MODELS:
        predict_views(ckpt, data, out, progress=False, collision=collision, s_low=s_low)
    else:
        raise SystemExit(f"{ckpt}: a {kind} checkpoint; learning curves are for the grasp generators")


def curve(run: Path, data: str, collision: str | None, every: int, s_low: float = 0.19) -> list[dict]:
    from grasplab_core.reader import ViewReader
    from learning_eval import evaluate_predictions

    log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines() if x.strip()]
    cpu = {r["step"]: r.get("cpu_seconds") for r in log}
    cfg = json.loads((run / "config.json").read_text())
    batch = int(cfg["config"]["batch"])
    tr = ViewReader(cfg["data"])
    views_per_scene = len(tr) / max(len(set(tr.scene_index.tolist())), 1)
    snaps = sorted((run / "snapshots").glob("step_*.pt")) if (run / "snapshots").is_dir() else []
    snaps = snaps[::every]
    if (run / "checkpoint.pt").exists():
        snaps.append(run / "checkpoint.pt")
    rows, done = [], set()
    for ck in snaps:
        from grasplab_models.checkpoints import read_checkpoint

        step = int(read_checkpoint(ck)["step"])
        if step in done:
            continue
        done.add(step)
        with tempfile.TemporaryDirectory() as tmp:
            predict(ck, data, Path(tmp) / "p", collision, s_low)
            res = evaluate_predictions(Path(tmp) / "p", data)
        rows.append({"step": step, "cpu_seconds": cpu.get(step), "views_seen": step * batch,
                     "scenes_seen": step * batch / views_per_scene, "AP": res["AP"], "AP_ci95": res["AP_ci95"],
                     "support_share_of_top50": res["support_share_of_top50"], "views": res["views"],
                     "scenes": res["scenes"]})
        print(f"{run.name} step {step}: AP {res['AP']:.2f} ({res['AP_ci95'][0]:.2f}-{res['AP_ci95'][1]:.2f})", flush=True)
    return rows


def plot(curves: dict[str, list[dict]], png: str, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, rows in curves.items():
        for a, key in zip(ax, ("step", "scenes_seen"), strict=True):
            x = [r[key] for r in rows]
            y = [r["AP"] for r in rows]
            a.plot(x, y, marker="o", label=name)
            a.fill_between(x, [r["AP_ci95"][0] for r in rows], [r["AP_ci95"][1] for r in rows], alpha=0.15)
    ax[0].set_xlabel("optimiser step")
    ax[1].set_xlabel("training scenes seen (views / views per scene)")
    for a in ax:
        a.set_ylabel("AP")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: list[str]) -> None:
    from _report import write_report

    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("fig")
    p.add_argument("runs", nargs="+")
    p.add_argument("--data", required=True)
    p.add_argument("--split", required=True)
    p.add_argument("--collision")
    p.add_argument("--every", type=int, default=1)
    p.add_argument("--s-low", type=float, default=0.19, help="Contact-GraspNet's top-up threshold (0: every centre)")
    a = p.parse_args(argv)
    curves = {}
    for spec in a.runs:
        name, run = spec.split("=", 1)
        curves[name] = curve(Path(run), a.data, a.collision, a.every, a.s_low)
    plot(curves, a.fig, f"AP on {Path(a.data).name} ({a.split}){' + ' + a.collision if a.collision else ''}")
    write_report(a.out, {"what": "learning curves in AP (per-view 95 % CI)", "data": a.data, "split": a.split,
                         "collision": a.collision, "s_low": a.s_low, "figure": a.fig,
                         "runs": {n: {"run": r.split('=', 1)[1], "points": curves[n]}
                                  for n, r in zip(curves, a.runs, strict=True)}},
                 ["python", "benchmarks/learning_curves.py", *argv])


if __name__ == "__main__":
    main(sys.argv[1:])
