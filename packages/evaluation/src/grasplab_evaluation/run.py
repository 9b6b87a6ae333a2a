"""Run the AP protocol over a source's frames (Dask processes over scenes) and write the report."""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.files import atomic_path, atomic_write_text
from grasplab_core.parallel import map_tasks
from grasplab_core.store import json_default

from grasplab_evaluation.ap import eval_frame, summarise
from grasplab_evaluation.protocol import DEVIATIONS, Protocol
from grasplab_evaluation.sources import load_rows


def eval_group(args: tuple[Any, str, list[str], Protocol, bool]) -> list[dict[str, Any]]:
    """:func:`eval_frames` of one ``(source, predictions, keys, protocol, details)`` group, one BLAS thread (a
    parallel worker's task; benchmarks call it in-process)."""
    from threadpoolctl import threadpool_limits

    # one BLAS thread: the products are small, extra threads only spin (and the results are the same)
    with threadpool_limits(1):
        return eval_frames(*args)


def eval_frames(source: Any, predictions: str, keys: list[str], proto: Protocol, details: bool
                ) -> list[dict[str, Any]]:
    """The AP protocol on the frames ``keys`` of ``source``: per frame its key, per-k precisions and (with
    ``details``) the per-grasp record."""
    out = []
    for key in keys:
        frame = source.frame(key, proto)
        rows, row_ids, warn = load_rows(source.prediction_path(predictions, key))
        t0 = time.perf_counter()
        r = eval_frame(rows, frame, proto, row_ids)
        f = {"key": key, "group": source.group_of(key), "precision": r.precision, "counts": r.counts,
             "warnings": warn + r.warnings, "seconds": time.perf_counter() - t0}
        if details:
            f["details"] = r.details | {"object_name": np.array([o.name for o in frame.objects] + [""])[r.details["object"]]}
        out.append(f)
    return out


def evaluate_ap(source: Any, predictions: str, proto: Protocol = Protocol(), workers: int = 1,
                details: str | Path | None = None) -> dict[str, Any]:
    """AP report of ``predictions`` on every frame of ``source``.

    With ``details``, the per-grasp record of every frame is also written there as CSV (see
    :func:`write_details`).
    """
    if not Path(predictions).is_dir():
        from grasplab_core.errors import InputError

        raise InputError(f"--predictions {predictions}: not a folder of per-frame prediction files")
    keys = source.keys()
    groups: dict[str, list[str]] = {}
    for k in keys:
        groups.setdefault(source.group_of(k), []).append(k)
    t0 = time.perf_counter()
    parts = map_tasks(eval_group, [(source, predictions, ks, proto, details is not None) for ks in groups.values()],
                      workers, desc="evaluate")
    wall = time.perf_counter() - t0
    frames = [f for p in parts for f in p]
    frames.sort(key=lambda f: f["key"])
    prec = np.stack([f["precision"] for f in frames]) if frames else np.zeros((0, proto.top_k, len(proto.frictions)))
    per_group = {}
    for g in groups:
        sel = [i for i, f in enumerate(frames) if f["group"] == g]
        per_group[g] = summarise(prec[sel], proto) | {"frames": len(sel)}
        per_group[g].pop("precision_at_k", None)
    warn = [w for f in frames for w in f["warnings"]]
    if details is not None:
        write_details(frames, details)
    return {
        "metric": "GraspNet-1Billion AP", **summarise(prec, proto),
        "per_scene": per_group,
        "protocol": proto.to_dict(), "protocol_digest": proto.digest(), "deviations": list(DEVIATIONS),
        "dataset": source.identity, "predictions": str(Path(predictions).resolve()),
        "warnings": warn[:200], "warning_count": len(warn),
        "timing": {"wall_seconds": wall, "frames": len(frames), "workers": workers,
                   "seconds_per_frame_one_core": float(np.mean([f["seconds"] for f in frames])) if frames else 0.0},
        "versions": _versions(),
    }


DETAIL_COLUMNS = ("frame", "row", "confidence", "width", "stage", "object", "object_name", "collision", "empty",
                  "collision_parts", "min_mu", "rank")


def parts_text(bits: int) -> str:
    """The evaluator's ``collision_parts`` bits as text: '+y finger', '-y finger', 'palm', joined by ';'."""
    from grasplab_evaluation.geometry import PART_MINUS_Y, PART_PALM, PART_PLUS_Y

    names = [n for b, n in ((PART_PLUS_Y, "+y finger"), (PART_MINUS_Y, "-y finger"), (PART_PALM, "palm")) if bits & b]
    return ";".join(names)


def write_details(frames: list[dict[str, Any]], path: str | Path) -> Path:
    """The per-grasp record of every frame as CSV, one line per predicted row (atomically).

    Columns: ``frame`` (the frame key), ``row`` (row number in the prediction file; rows dropped
    for NaN or a bad rotation are absent), ``confidence``, ``width`` (after the clip), ``stage``
    (suppressed by NMS / over_object_cap / below_top_k / evaluated), ``object`` (index in the
    frame's annotation order, -1 if suppressed), ``object_name``, ``collision`` and ``empty`` (0/1,
    evaluated rows only), ``collision_parts`` (which parts of the protocol's gripper hold a scene
    point: '+y finger', '-y finger' and 'palm' joined by ';', the y axis being the rows' closing axis;
    empty when none or not evaluated), ``min_mu`` (smallest passing friction, -1 failure, empty unless
    evaluated) and ``rank`` (position among the evaluated grasps by confidence, from 0; -1
    otherwise). Lines are in frame order, then file row order.
    """
    import csv

    from grasplab_evaluation.ap import STAGES

    path = Path(path)
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(DETAIL_COLUMNS)
        for f in frames:
            d = f["details"]
            ev = d["stage"] == 3
            mu = np.where(ev, d["min_mu"], 0.0)
            for i in np.argsort(d["row"], kind="stable"):
                w.writerow([f["key"], int(d["row"][i]), repr(float(d["confidence"][i])), repr(float(d["width"][i])),
                            STAGES[d["stage"][i]], int(d["object"][i]), d["object_name"][i],
                            int(d["collision"][i]) if ev[i] else "", int(d["empty"][i]) if ev[i] else "",
                            parts_text(int(d["collision_parts"][i])) if ev[i] else "",
                            f"{mu[i]:g}" if ev[i] else "", int(d["rank"][i])])
    return path


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    from grasplab_core.version import SCHEMA_VERSION

    out = {"schema": SCHEMA_VERSION, "python": platform.python_version()}
    for p in ("grasplab-core", "grasplab-evaluation", "numpy", "scipy", "open3d", "trimesh"):
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = "not installed"
    return out


def write_report(report: dict[str, Any], out: str | Path, title: str) -> Path:
    """``report.json``, ``report.md`` and ``precision_at_k.png`` into ``out`` (atomically each)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "report.json", json.dumps(report, indent=2, default=json_default))
    lines = [f"# {title}", "", f"dataset: `{json.dumps(report['dataset'], default=json_default)[:300]}`", "",
             f"protocol digest `{report['protocol_digest']}`, {report['frames']} frames", "",
             "| AP | " + " | ".join(f"AP{m}" for m in report["AP_mu"]) + " |",
             "|---|" + "---|" * len(report["AP_mu"]),
             f"| {report['AP']:.2f} | " + " | ".join(f"{v:.2f}" for v in report["AP_mu"].values()) + " |", "",
             "## Per scene", "", "| scene | frames | AP | AP0.8 | AP0.4 |", "|---|---|---|---|---|"]
    for g, s in report["per_scene"].items():
        lines.append(f"| {g} | {s['frames']} | {s['AP']:.2f} | {s['AP_mu'].get('0.8', 0):.2f} | {s['AP_mu'].get('0.4', 0):.2f} |")
    lines += ["", "## Deliberate deviations from graspnetAPI 1.2.11", ""] + [f"- {d}" for d in report["deviations"]]
    if report["warning_count"]:
        lines += ["", f"## Warnings ({report['warning_count']})", ""] + [f"- {w}" for w in report["warnings"][:50]]
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")
    if report.get("precision_at_k"):
        _plot_pk(np.asarray(report["precision_at_k"]), list(report["AP_mu"]), out / "precision_at_k.png", title)
    return out


def _plot_pk(pk: np.ndarray, mus: list[str], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    k = np.arange(1, len(pk) + 1)
    for j, m in enumerate(mus):
        ax.plot(k, pk[:, j], label=f"mu = {m}")
    ax.set_xlabel("k (top-k grasps)")
    ax.set_ylabel("precision@k (%)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


