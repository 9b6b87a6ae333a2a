"""AP with per-view confidence intervals, where the predicted grasps land, and score calibration.

The library part of the learning reports (issue 23): :func:`evaluate_predictions` scores one prediction
folder on our views store with the evaluation package's own per-frame AP (its mean over frames is the
``evaluation ap`` figure, AP being linear in the frames' precisions), and adds

* the 95 % confidence interval of the mean over views (Student t over the per-view APs);
* where the grasps land: the share of predicted grasp points (the grasp point between the finger pads)
  whose nearest observed point lies on the support (instance 0) rather than on an object, over all
  predictions and over the 50 best-scored (what AP looks at);
* why the evaluated grasps (the protocol's top 10 per object after NMS) fail: the shares that
  collide with the scene and that hold no object points between the fingers;
* score calibration: the evaluated grasps binned by predicted score, with the share that succeed
  (not colliding, not empty, force closure for some friction of the protocol);
* the poses of the evaluated grasps (:func:`pose_diagnosis`): how far each lies from the nearest
  labelled positive grasp of its view (ADD-S, Contact-GraspNet's control-point distance, eq. 4.14, at
  the full opening), how far its approach turns from that grasp's, the share that approach from
  above, and which gripper parts the colliding ones collide with (one finger, both, the palm; a
  finger alone by side: the rows' -y finger is the one at a Contact-GraspNet grasp's predicted
  contact, +y the far one).

Usage (a JSON spec of rows): python benchmarks/learning_eval.py OUT.json SPEC.json [--figure PNG SPLIT]
(the figure: the evaluated grasps of SPLIT's rows by outcome, :func:`outcomes`)
SPEC: {"what": ..., "rows": [{"name": ..., "predictions": DIR, "data": VIEWS.zarr, "split": ..., ...}]}
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

SCORE_BINS = (0.0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0001)


def mean_ci(x: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """``(mean, lo, hi)``: the Student-t confidence interval of the mean of ``x``."""
    from scipy import stats

    x = np.asarray(x, np.float64)
    m = float(x.mean()) if len(x) else 0.0
    if len(x) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.5 + level / 2, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return m, m - h, m + h


def grasp_points(f: Any) -> np.ndarray:
    """(G, 3) the point between the finger pads of each predicted grasp, camera frame."""
    from grasplab_core.gripper import PAD_DEPTH

    pose = np.asarray(f["cam_from_grasp"], np.float64)
    return pose[:, :3, 3] + PAD_DEPTH * pose[:, :3, 2] if len(pose) else np.zeros((0, 3))


def finger_count(parts: np.ndarray) -> np.ndarray:
    """(n,) how many of the two fingers hold a point, from the evaluator's ``collision_parts`` bits."""
    from grasplab_evaluation.geometry import PART_MINUS_Y, PART_PLUS_Y

    return ((parts & PART_PLUS_Y) > 0).astype(int) + ((parts & PART_MINUS_Y) > 0)


ADDS_THRESHOLDS = (0.02, 0.04)  # m: the shares of evaluated grasps whose ADD-S lies below these
ABOVE_DEG = 45.0  # a grasp approaches from above when its approach is within this of the world's -z


def nearest_positive(cam_from_grasp: np.ndarray, positives: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ADD-S of grasps to the nearest of a set of ground-truth grasps, and the approach angle to it.

    Args:
        cam_from_grasp: (P, 4, 4) grasps (grasp frame: x the closing axis, z the approach), m.
        positives: (G, 4, 4) ground-truth grasps in the same frame, G >= 1.

    Returns:
        adds (P,) m: ``min_u ||X_i - X_u||`` over the ground truth and its finger-swapped twins, with
        ``X`` the (5, 3) control points of :data:`grasplab_core.gripper.CONTROL_POINTS` (the full
        opening) and the Frobenius norm (eq. 4.14); approach_deg (P,): the angle between each grasp's
        approach and that of its nearest ground-truth grasp, degrees.
    """
    from grasplab_core.gripper import CONTROL_POINTS, CONTROL_POINTS_SYMMETRIC
    from scipy.spatial.distance import cdist

    def cps(pose: np.ndarray, cp: np.ndarray) -> np.ndarray:
        return (np.einsum("pij,kj->pki", pose[:, :3, :3], cp) + pose[:, None, :3, 3]).reshape(len(pose), 15)

    p = cps(cam_from_grasp, CONTROL_POINTS)
    g = np.concatenate([cps(positives, CONTROL_POINTS), cps(positives, CONTROL_POINTS_SYMMETRIC)])
    d = cdist(p, g)
    j = d.argmin(1)
    cos = np.einsum("pi,pi->p", cam_from_grasp[:, :3, 2], positives[j % len(positives), :3, 2])
    return d[np.arange(len(p)), j], np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def pose_diagnosis(poses: list[np.ndarray], positives: list[np.ndarray], world_from_cam: list[np.ndarray],
                   colliding: list[np.ndarray], parts: list[np.ndarray],
                   contact_distance: list[np.ndarray] | None = None, chance: list[float] | None = None
                   ) -> dict[str, Any]:
    """The poses of the evaluated grasps of several views (see the module doc).

    Args (one entry per view): poses (P, 4, 4) the evaluated grasps, camera frame; positives (G, 4, 4)
    the view's labelled positive grasps (those its points are mapped to), camera frame; world_from_cam
    (4, 4); colliding (P,) bool; parts (P,) uint8 the evaluator's ``collision_parts`` bits;
    contact_distance (P,) m, for models that predict a contact point (Contact-GraspNet): its distance
    to the nearest positive-labelled point of the view; chance: the share of the view's object points
    within the mapping radius of a positive point (what a contact drawn at random on the objects
    scores), averaged over the views.
    """
    from grasplab_core.gripper import PAD_DEPTH
    from grasplab_evaluation.geometry import PART_MINUS_Y, PART_PALM, PART_PLUS_Y
    from scipy.spatial import cKDTree

    def share(m: np.ndarray) -> float | None:
        return float(m.mean()) if len(m) else None

    adds, ang, centre = [], [], []
    for pose, gt in zip(poses, positives, strict=True):
        if len(pose) and len(gt):
            a, b = nearest_positive(pose, gt)
            adds.append(a)
            ang.append(b)
            gp = gt[:, :3, 3] + PAD_DEPTH * gt[:, :3, 2]  # the points between the pads
            centre.append(cKDTree(gp).query(pose[:, :3, 3] + PAD_DEPTH * pose[:, :3, 2])[0])
    above = np.concatenate([(pose[:, :3, 2] @ wc[:3, :3].T)[:, 2] < -np.cos(np.radians(ABOVE_DEG))
                            for pose, wc in zip(poses, world_from_cam, strict=True)]) if poses else np.zeros(0, bool)
    col = np.concatenate(colliding) if colliding else np.zeros(0, bool)
    prt = np.concatenate(parts) if parts else np.zeros(0, np.uint8)
    adds_a = np.concatenate(adds) if adds else np.zeros(0)
    ang_a = np.concatenate(ang) if ang else np.zeros(0)
    fingers = finger_count(prt)
    c = prt[col]

    cen_a = np.concatenate(centre) if centre else np.zeros(0)
    cd = np.concatenate(contact_distance) if contact_distance else None
    return {"evaluated_grasps": int(len(col)),
            "with_positives_in_view": int(len(adds_a)),
            "adds_to_nearest_positive_median_m": float(np.median(adds_a)) if len(adds_a) else None,
            "pad_centre_to_nearest_positive_pad_centre_median_m": float(np.median(cen_a)) if len(cen_a) else None,
            "share_pad_centre_within_0.01_m": share(cen_a < 0.01),
            **({"contact_to_nearest_positive_point_median_m": float(np.median(cd)) if len(cd) else None,
                "share_contact_within_0.005_m (the mapping radius)": share(cd < 0.005),
                "chance_share_of_object_points_within_0.005_m": float(np.mean(chance)) if chance else None}
               if cd is not None else {}),
            **{f"share_adds_below_{t:g}_m": share(adds_a < t) for t in ADDS_THRESHOLDS},
            "approach_deg_to_nearest_positive_median": float(np.median(ang_a)) if len(ang_a) else None,
            f"from_above_share (approach within {ABOVE_DEG:g} deg of world -z)": share(above),
            "colliding_share_from_above": share(col[above]), "colliding_share_otherwise": share(col[~above]),
            "colliding": int(col.sum()),
            "of_colliding_one_finger_only": share(fingers[col] == 1) if col.any() else None,
            # Contact-GraspNet's grasps: -y is the finger at the predicted contact, +y the far one
            "of_colliding_plus_y_finger_only": share(c == PART_PLUS_Y) if col.any() else None,
            "of_colliding_minus_y_finger_only": share(c == PART_MINUS_Y) if col.any() else None,
            "of_colliding_one_finger_only_without_palm": share((fingers[col] == 1) & ((c & PART_PALM) == 0)) if col.any() else None,
            "of_colliding_both_fingers": share(fingers[col] == 2) if col.any() else None,
            "of_colliding_palm": share((c & PART_PALM) > 0) if col.any() else None}


OUTCOMES = ("success", "no force closure", "empty", "palm", "both fingers", "one finger")


def outcomes(colliding: np.ndarray, empty: np.ndarray, success: np.ndarray, parts: np.ndarray) -> dict[str, float]:
    """Shares of evaluated grasps by why they fail (:data:`OUTCOMES`, each grasp in exactly one; they sum to 1).

    A colliding grasp counts as ``palm`` when the palm holds a point, else by its fingers; ``empty`` is a
    grasp that does not collide and holds too few points; ``no force closure`` neither collides nor is
    empty and passes at no friction of the protocol; ``success`` is counted only where the grasp
    neither collides nor is empty. With no evaluated grasps every share is 0.
    """
    from grasplab_evaluation.geometry import PART_PALM

    n = max(len(colliding), 1)
    fingers = finger_count(parts)
    palm = colliding & ((parts & PART_PALM) > 0)
    free = ~colliding & ~empty
    success = success & free
    return {"success": float(success.sum() / n), "no force closure": float((free & ~success).sum() / n),
            "empty": float((~colliding & empty).sum() / n), "palm": float(palm.sum() / n),
            "both fingers": float((colliding & ~palm & (fingers == 2)).sum() / n),
            "one finger": float((colliding & ~palm & (fingers == 1)).sum() / n)}


def plot_outcomes(report: dict[str, Any], split: str, path: str | Path) -> None:
    """A stacked bar per row of ``split``: the shares of its evaluated grasps by :data:`OUTCOMES`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in report["rows"] if r["split"] == split]
    fig, ax = plt.subplots(figsize=(9, 0.55 * len(rows) + 1.6))
    colours = ["#2a9d8f", "#8ab17d", "#e9c46a", "#6d597a", "#e76f51", "#f4a261"]
    for i, r in enumerate(rows):
        left = 0.0
        for k, c in zip(OUTCOMES, colours, strict=True):
            w = r["outcomes"][k]
            ax.barh(i, w, left=left, color=c, label=k if i == 0 else None)
            left += w
        ax.text(1.01, i, f"AP {r['AP']:.2f}", va="center", fontsize=8)
    ax.set_yticks(range(len(rows)), [r["name"] for r in rows], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel(f"share of the evaluated grasps (the protocol's top 10 per object), {split} split; colliding: by part")
    ax.legend(ncol=6, fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120, bbox_inches="tight")  # long row names and the legend stay inside the picture
    plt.close(fig)


def evaluate_predictions(predictions: str | Path, data: str | Path, top: int = 50) -> dict[str, Any]:
    """Per-view AP, its CI, landing shares and calibration of one prediction folder (see module doc)."""
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.reader import ViewReader
    from grasplab_evaluation.protocol import Protocol
    from grasplab_evaluation.run import eval_frames
    from grasplab_evaluation.sources import EmbeddedSource
    from scipy.spatial import cKDTree

    src, proto = EmbeddedSource(str(data)), Protocol()
    frames = eval_frames(src, str(predictions), src.keys(), proto, True)
    ap = np.array([100 * float(np.mean(f["precision"])) for f in frames])
    r = ViewReader(data)
    on_support_all, on_support_top, n_grasps = [], [], []
    conf, ok, col, emp = [], [], [], []
    p_pose, p_pos, p_wc, p_part, p_cd, p_chance = [], [], [], [], [], []
    for f in frames:
        v = r[int(f["key"])]
        z = read_artefact(src.prediction_path(str(predictions), f["key"]), "grasps")
        d = f["details"]
        ev = np.asarray(d["rank"]) >= 0  # the evaluated grasps
        ev_rows = np.asarray(d["row"])[ev]
        pg = np.asarray(v["point_grasp"])
        p_pose.append(np.asarray(z["cam_from_grasp"], np.float64)[ev_rows] if len(ev_rows) else np.zeros((0, 4, 4)))
        p_pos.append(np.asarray(v["grasps"]["cam_from_grasp"], np.float64)[np.unique(pg[pg >= 0])])
        p_wc.append(np.asarray(v["world_from_cam"], np.float64))
        p_part.append(np.asarray(d["collision_parts"])[ev])
        if "contact" in z:
            pos_pts = np.asarray(v["points"])[pg >= 0]
            obj_pts = np.asarray(v["points"])[np.asarray(v["point_instance"]) > 0]
            tree = cKDTree(pos_pts) if len(pos_pts) else None
            p_cd.append(tree.query(np.asarray(z["contact"])[ev_rows])[0] if tree else np.full(len(ev_rows), np.inf))
            p_chance.append(float((tree.query(obj_pts)[0] < 0.005).mean()) if tree and len(obj_pts) else 0.0)
        g = grasp_points(z)
        n_grasps.append(len(g))
        if len(g):
            _, j = cKDTree(v["points"]).query(g)
            sup = v["point_instance"][j] == 0
            order = np.argsort(-np.asarray(z["score"]), kind="stable")[:top]
            on_support_all.append(float(sup.mean()))
            on_support_top.append(float(sup[order].mean()))
        conf.append(np.asarray(d["confidence"])[ev])
        col.append((np.asarray(d["collision"]) == 1)[ev])
        emp.append((np.asarray(d["empty"]) == 1)[ev])
        ok.append(((np.asarray(d["collision"]) == 0) & (np.asarray(d["empty"]) == 0) & (np.asarray(d["min_mu"]) > 0))[ev])
    conf_a, ok_a = (np.concatenate(conf), np.concatenate(ok)) if conf else (np.zeros(0), np.zeros(0, bool))
    bins = []
    for lo, hi in zip(SCORE_BINS[:-1], SCORE_BINS[1:], strict=True):
        m = (conf_a >= lo) & (conf_a < hi)
        bins.append({"score_from": lo, "score_to": min(hi, 1.0), "grasps": int(m.sum()),
                     "success_share": float(ok_a[m].mean()) if m.any() else None})
    m, lo, hi = mean_ci(ap)
    scenes = sorted({src.group_of(f["key"]) for f in frames})
    return {"AP": m, "AP_ci95": [lo, hi], "AP_per_view": ap.tolist(), "views": len(frames), "scenes": len(scenes),
            "grasps_per_view": float(np.mean(n_grasps)) if n_grasps else 0.0,
            "support_share_of_grasps": float(np.mean(on_support_all)) if on_support_all else None,
            f"support_share_of_top{top}": float(np.mean(on_support_top)) if on_support_top else None,
            "evaluated_grasps": int(len(conf_a)), "evaluated_success_share": float(ok_a.mean()) if len(ok_a) else None,
            "evaluated_colliding_share": float(np.concatenate(col).mean()) if len(conf_a) else None,
            "evaluated_empty_share": float(np.concatenate(emp).mean()) if len(conf_a) else None,
            "calibration": bins,
            "outcomes": outcomes(*(np.concatenate(x) if x else np.zeros(0, bool) for x in (col, emp, ok)),
                                 np.concatenate(p_part) if p_part else np.zeros(0, np.uint8)),
            "pose": pose_diagnosis(p_pose, p_pos, p_wc, col, p_part, *((p_cd, p_chance) if len(p_cd) == len(frames) else ()))}


def main(argv: list[str]) -> None:
    from _report import write_report

    figure = None
    if "--figure" in argv:  # --figure PNG SPLIT: the outcomes of SPLIT's rows as stacked bars
        i = argv.index("--figure")
        figure, argv = argv[i + 1:i + 3], argv[:i] + argv[i + 3:]
    out, spec = argv[0], json.loads(Path(argv[1]).read_text())
    rows = []
    for row in spec["rows"]:
        res = evaluate_predictions(row["predictions"], row["data"])
        rows.append({**row, **res})
        print(f"{row['name']} [{row.get('split')}]: AP {res['AP']:.2f} (95% CI {res['AP_ci95'][0]:.2f}-"
              f"{res['AP_ci95'][1]:.2f}) over {res['views']} views of {res['scenes']} scenes")
    rep = {**{k: v for k, v in spec.items() if k != "rows"}, "rows": rows}
    if figure:
        plot_outcomes(rep, figure[1], figure[0])
        rep["figure"] = figure[0]
    write_report(out, rep, ["python", "benchmarks/learning_eval.py", *argv, *(["--figure", *figure] if figure else [])])


if __name__ == "__main__":
    main(sys.argv[1:])
