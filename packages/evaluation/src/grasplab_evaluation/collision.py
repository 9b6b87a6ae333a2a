"""Collision-classifier and refinement metrics (thesis Table 5.8, Fig. 5.5-5.6, Table 5.9).

Convention: label 1 = colliding, 0 = valid (the COL labels); a classifier gives a score, higher =
more likely colliding. Every metric is reported for both readings ("colliding" as the positive
class, as a safety filter sees it and as the thesis' Fig. 5.5 and its precision at recall 0.75
read it; "valid" as the positive class, the thesis' Fig. 5.6), with per-scene bootstrap
confidence intervals.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def pr_curve(label: np.ndarray, score: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Precision, recall and thresholds for positives ``label == 1`` ranked by ``score`` (descending)."""
    order = np.argsort(-score, kind="stable")
    s, y = score[order], label[order].astype(bool)
    tp = np.cumsum(y)
    fp = np.cumsum(~y)
    last = np.r_[np.flatnonzero(np.diff(s)), len(s) - 1]  # one point per distinct threshold
    tp, fp, thr = tp[last], fp[last], s[last]
    precision = tp / np.maximum(tp + fp, 1)
    recall = tp / max(int(y.sum()), 1)
    return precision, recall, thr


def average_precision(label: np.ndarray, score: np.ndarray) -> float:
    """Step-wise area under the PR curve (scikit-learn's definition)."""
    p, r, _ = pr_curve(label, score)
    return float(np.sum(np.diff(np.r_[0.0, r]) * p))


def auroc(label: np.ndarray, score: np.ndarray) -> float:
    """Area under the ROC curve by the rank statistic (ties count half)."""
    from scipy.stats import rankdata

    y = label.astype(bool)
    n1, n0 = int(y.sum()), int((~y).sum())
    if n1 == 0 or n0 == 0:
        return float("nan")
    ranks = rankdata(score)
    return float((ranks[y].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def precision_at_recall(label: np.ndarray, score: np.ndarray, recall: float) -> float:
    """Best precision among thresholds reaching at least ``recall``."""
    p, r, _ = pr_curve(label, score)
    ok = r >= recall - 1e-12
    return float(p[ok].max()) if ok.any() else 0.0


def recall_at_precision(label: np.ndarray, score: np.ndarray, precision: float) -> float:
    """Best recall among thresholds reaching at least ``precision``."""
    p, r, _ = pr_curve(label, score)
    ok = p >= precision - 1e-12
    return float(r[ok].max()) if ok.any() else 0.0


def decision_metrics(label: np.ndarray, score: np.ndarray, threshold: float) -> dict[str, Any]:
    """The numbers of one decision threshold (Table 5.8's row and the thesis' weighted figures).

    ``weighted_accuracy`` is the mean of the two classes' recalls (balanced accuracy) and
    ``weighted_f1`` the support-weighted mean of their F1 scores: with these definitions the
    thesis' CGN-larger figures (0.708 / 0.694 at 0.046, 0.703 / 0.741 at 0.5, §5.3.2.3) follow
    from its precision, recall and Table 5.8's supports.
    """
    pred = np.asarray(score) >= threshold
    y = np.asarray(label).astype(bool)
    tp, fp = int((pred & y).sum()), int((pred & ~y).sum())
    fn, tn = int((~pred & y).sum()), int((~pred & ~y).sum())
    out: dict[str, Any] = {"confusion": {"tp_colliding": tp, "fp_colliding": fp, "fn_colliding": fn, "tn_colliding": tn},
                           "accuracy": (tp + tn) / max(len(y), 1), "threshold": threshold}
    out["colliding"] = {"precision": tp / max(tp + fp, 1), "recall": tp / max(tp + fn, 1), "support": tp + fn}
    out["valid"] = {"precision": tn / max(tn + fn, 1), "recall": tn / max(tn + fp, 1), "support": tn + fp}
    f1 = {}
    for cls in ("colliding", "valid"):
        c = out[cls]
        f1[cls] = c["f1"] = 2 * c["precision"] * c["recall"] / (c["precision"] + c["recall"]) \
            if c["precision"] + c["recall"] else 0.0
    out["weighted_accuracy"] = 0.5 * (out["colliding"]["recall"] + out["valid"]["recall"])
    out["weighted_f1"] = (f1["colliding"] * (tp + fn) + f1["valid"] * (tn + fp)) / max(len(y), 1)
    return out


def _point_metrics(label: np.ndarray, score: np.ndarray, threshold: float) -> dict[str, Any]:
    out = decision_metrics(label, score, threshold)
    out.pop("threshold")
    y = np.asarray(label).astype(bool)
    for cls, (lab, sc) in {"colliding": (y, score), "valid": (~y, -score)}.items():
        out[cls].update({
            "average_precision": average_precision(lab, sc),
            **{f"precision_at_recall_{r}": precision_at_recall(lab, sc, r) for r in (0.75, 0.9, 0.95)},
            **{f"recall_at_precision_{p}": recall_at_precision(lab, sc, p) for p in (0.75, 0.9, 0.95)},
        })
    out["auroc"] = auroc(y, score)
    return out


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, float]:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = float(v)
    return out


def collision_metrics(label: np.ndarray, score: np.ndarray, scene: np.ndarray | None = None,
                      threshold: float = 0.5, bootstrap: int = 200, seed: int = 0,
                      also: tuple[float, ...] = ()) -> dict[str, Any]:
    """Every number of the collision experiment, with 95 % per-scene bootstrap intervals.

    Args:
        label: (n,) 1 colliding / 0 valid (ground truth on the full meshes).
        score: (n,) classifier score, higher = colliding (a hard 0/1 decision works too).
        scene: (n,) scene id of each sample (the bootstrap resamples scenes); None = one scene.
        threshold: decision threshold for the confusion matrix.
        bootstrap: resamples.
        also: further thresholds, reported under ``at_threshold`` (:func:`decision_metrics` each).
    """
    label = np.asarray(label).astype(np.int64)
    score = np.asarray(score, np.float64)
    scene = np.zeros(len(label), np.int64) if scene is None else np.asarray(scene)
    out = _point_metrics(label, score, threshold)
    out.update(samples=len(label), colliding_share=float(label.mean()) if len(label) else 0.0, threshold=threshold)
    out["colliding"]["recall_at_precision_0.527"] = recall_at_precision(label, score, 0.527)  # Fig. 5.5: MFCM's precision
    if also:
        out["at_threshold"] = {f"{t:g}": decision_metrics(label, score, t) for t in also}
    scenes = np.unique(scene)
    if bootstrap and len(scenes) > 1:
        rng = np.random.default_rng(seed)
        groups = [np.flatnonzero(scene == s) for s in scenes]
        flat = []
        for _ in range(bootstrap):
            idx = np.concatenate([groups[i] for i in rng.integers(0, len(groups), len(groups))])
            flat.append(_flatten(_point_metrics(label[idx], score[idx], threshold)))
        keys = flat[0].keys()
        out["ci95"] = {k: [float(np.nanpercentile([f[k] for f in flat], 2.5)),
                           float(np.nanpercentile([f[k] for f in flat], 97.5))] for k in keys}
    return out


def refinement_table(attempted: np.ndarray, accepted: np.ndarray, collision_free: np.ndarray,
                     grasping: np.ndarray, original_colliding: np.ndarray | None = None) -> dict[str, Any]:
    """The refinement table (thesis Table 5.9) from per-proposal booleans.

    Args:
        attempted: (n,) the proposal was colliding and refinement was tried.
        accepted: (n,) the refiner returned a pose it classified valid.
        collision_free: (n,) that pose is collision-free on the full meshes (independent re-check).
        grasping: (n,) that pose still has the object between the fingers.
        original_colliding: (n,) the proposal collided before refinement (full meshes); adds the
            rescue rate among the attempted proposals that truly collided.
    """
    a = np.asarray(attempted, bool)
    ok = np.asarray(accepted, bool) & a
    free = np.asarray(collision_free, bool) & ok
    grasp = np.asarray(grasping, bool) & ok
    full = free & grasp
    n = max(int(a.sum()), 1)
    out = {"attempted": int(a.sum()), "successful": int(ok.sum()), "non_colliding": int(free.sum()),
           "still_grasping": int(grasp.sum()), "fully_valid": int(full.sum()),
           "rates": {"successful": ok.sum() / n, "non_colliding": free.sum() / n, "still_grasping": grasp.sum() / n,
                     "fully_valid": full.sum() / n}}
    if original_colliding is not None:
        tc = a & np.asarray(original_colliding, bool)
        out["attempted_truly_colliding"] = int(tc.sum())
        out["rescued_truly_colliding"] = int((full & tc).sum())
        out["rates"]["rescued_of_truly_colliding"] = (full & tc).sum() / max(int(tc.sum()), 1)
    return out


def plot_pr(curves: dict[str, tuple[np.ndarray, np.ndarray]], path: str, title: str,
            points: dict[str, tuple[float, float]] | None = None) -> None:
    """PR curves (precision, recall) of several methods into one PNG, and operating points
    ``name -> (precision, recall)`` (a method's decision, as the thesis draws MFCM)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for name, (p, r) in curves.items():
        ax.plot(r, p, label=name)
    for name, (p, r) in (points or {}).items():
        ax.plot([r], [p], marker="o", linestyle="none", label=name)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
