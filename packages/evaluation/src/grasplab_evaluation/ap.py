"""One frame of the GraspNet-1Billion AP protocol, and the AP arithmetic over frames.

A *frame* is one camera view of a scene with full knowledge of it: per object its model points
(voxelised) and its mesh pose in the camera frame, and the table grid (:class:`Frame`). See
:mod:`grasplab_evaluation.protocol` for the steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grasplab_evaluation.geometry import (
    ForceClosure,
    SdfBank,
    SdfForceClosure,
    collision_and_empty,
    grasp_nms,
    min_friction,
)
from grasplab_evaluation.protocol import Protocol


@dataclass
class FrameObject:
    """One object of a frame.

    Attributes:
        name: object name or id.
        model_points: (M, 3) voxelised model points, camera frame.
        cam_from_object: (4, 4) object pose in the camera frame (float32 for GraspNet-1Billion
            annotations, as graspnetAPI holds them).
        closure: force-closure tester on the object's SDF or mesh (object frame).
    """

    name: str
    model_points: np.ndarray
    cam_from_object: np.ndarray
    closure: ForceClosure | SdfForceClosure


@dataclass
class Frame:
    """Ground truth of one view: objects and the table points (camera frame).

    Attributes:
        key: frame key.
        objects: the objects, in annotation order.
        table: (m, 3) table grid points, camera frame (at least those within any object's crop).
        table_near: optionally, per object, the rows of ``table`` that can lie in its crop box (a
            superset); the collision check then looks only at those.
    """

    key: str
    objects: list[FrameObject]
    table: np.ndarray
    table_near: list[np.ndarray] | None = None


STAGES = ("suppressed", "over_object_cap", "below_top_k", "evaluated")
"""What became of a predicted grasp, in protocol order: NMS removed it; it was not among its
object's ``per_object`` best; it scored below the ``top_k``-th kept grasp; it was checked."""


@dataclass
class FrameResult:
    """What the protocol made of one frame's predictions.

    Attributes:
        precision: (top_k, n_mu) P(k, mu).
        scores: (n,) min friction of the evaluated grasps in confidence order (-1 failure).
        collided: (n,) bool collision-or-empty of those grasps.
        counts: grasps predicted, after NMS, after the per-object and top-k cuts.
        warnings: problems with the predictions.
        details: the per-grasp record, one entry per predicted row (see :func:`eval_frame`).
    """

    precision: np.ndarray
    scores: np.ndarray
    collided: np.ndarray
    counts: dict[str, int] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    details: dict[str, np.ndarray] = field(default_factory=dict)


def precision_at_k(scores: np.ndarray, proto: Protocol) -> np.ndarray:
    """(top_k, n_mu) P(k, mu) = #{j <= min(k, n): 0 < s_j <= mu} / k (scores in confidence order)."""
    mus = np.asarray(proto.frictions)
    s = np.asarray(scores)[: proto.top_k]
    ok = (s[:, None] > 0) & (s[:, None] <= mus[None] + 1e-9)
    cum = np.zeros((proto.top_k, len(mus)))
    if len(s):
        c = np.cumsum(ok, axis=0)
        cum[: len(s)] = c
        cum[len(s):] = c[-1]
    return cum / np.arange(1, proto.top_k + 1)[:, None]


def _empty_details(rows: np.ndarray, row_ids: np.ndarray) -> dict[str, np.ndarray]:
    n = len(rows)
    return {"row": np.asarray(row_ids, np.int64), "confidence": rows[:, 0].copy(), "width": rows[:, 1].copy(),
            "stage": np.zeros(n, np.int8), "object": np.full(n, -1, np.int32), "collision": np.zeros(n, bool),
            "empty": np.zeros(n, bool), "collision_parts": np.zeros(n, np.uint8), "min_mu": np.full(n, np.nan),
            "rank": np.full(n, -1, np.int32)}


def eval_frame(rows: np.ndarray, frame: Frame, proto: Protocol = Protocol(),
               row_ids: np.ndarray | None = None) -> FrameResult:
    """Score one frame's predicted grasp rows (n, 17), camera frame, by the AP protocol.

    Args:
        rows: (n, 17) GraspNet rows (any float dtype: the width clip happens in it, as graspnetAPI
            clips the array it loaded, then everything is float64).
        frame: the ground truth of the view.
        proto: constants.
        row_ids: (n,) row numbers of ``rows`` in the prediction file (default 0..n-1).

    Returns:
        A :class:`FrameResult` whose ``details`` hold, per predicted row: ``row``, ``confidence``,
        ``width`` (clipped), ``stage`` (index into :data:`STAGES`), ``object`` (index into
        ``frame.objects``, -1 when NMS removed it), ``collision`` (a point in a finger or the palm),
        ``collision_parts`` (which: the bits of :data:`~grasplab_evaluation.geometry.PART_PLUS_Y`,
        ``PART_MINUS_Y`` and ``PART_PALM``; 0 unless evaluated),
        ``empty`` (fewer than ``empty_points`` points between the fingers), ``min_mu`` (smallest
        passing friction, -1 failure, NaN unless evaluated) and ``rank`` (0-based position in the
        confidence order of the evaluated grasps, -1 otherwise).
    """
    n_mu = len(proto.frictions)
    rows = np.array(rows)  # a copy, in the file's dtype
    rows[:, 1] = np.clip(rows[:, 1], 0.0, proto.max_width)
    rows = rows.astype(np.float64)
    det = _empty_details(rows, np.arange(len(rows)) if row_ids is None else row_ids)
    zero = FrameResult(np.zeros((proto.top_k, n_mu)), np.zeros(0), np.zeros(0, bool), {"predicted": len(rows)},
                       details=det)
    if len(rows) == 0 or not frame.objects:
        return zero
    keep = grasp_nms(rows, proto.nms_translation, proto.nms_rotation)
    det["stage"][keep] = 1
    n_nms = len(keep)
    # nearest model point -> object (the first of equally near points, as an argmin over all of them)
    pts = np.concatenate([o.model_points for o in frame.objects])
    owner = np.repeat(np.arange(len(frame.objects)), [len(o.model_points) for o in frame.objects])
    obj = owner[nearest_points(rows[keep, 13:16], pts)]
    det["object"][keep] = obj
    # per-object top 10 by confidence
    per_obj = []
    for k in range(len(frame.objects)):
        sel = keep[obj == k]
        sel = sel[np.argsort(rows[sel, 0])[::-1]][: proto.per_object]  # GraspGroup.sort_by_score, then [:10]
        per_obj.append(sel)
    kept = np.concatenate(per_obj)
    det["stage"][kept] = 2
    conf_sorted = np.sort(rows[kept, 0])[::-1]
    min_score = conf_sorted[min(proto.top_k - 1, len(conf_sorted) - 1)]
    # table points that can fall in some object's crop (the union box of the crops), once per frame
    if frame.table_near is None:
        lo_all, hi_all = pts.min(0) - proto.crop_margin, pts.max(0) + proto.crop_margin
        t = frame.table
        t = t[(t[:, 0] > lo_all[0]) & (t[:, 0] < hi_all[0]) & (t[:, 1] > lo_all[1]) & (t[:, 1] < hi_all[1])
              & (t[:, 2] > lo_all[2]) & (t[:, 2] < hi_all[2])]
    evaluated, checks = [], []
    for k, sel in enumerate(per_obj):
        sel = sel[rows[sel, 0] >= min_score]
        if not len(sel):
            continue
        r = rows[sel]
        mp = frame.objects[k].model_points
        lo, hi = mp.min(0) - proto.crop_margin, mp.max(0) + proto.crop_margin
        # the reference's workspace: scene points (all model points, the table) strictly inside the box
        near = np.concatenate([pts, t if frame.table_near is None else frame.table[frame.table_near[k]]])
        crop = near[np.flatnonzero((near[:, 0] > lo[0]) & (near[:, 0] < hi[0]))]
        crop = crop[(crop[:, 1] > lo[1]) & (crop[:, 1] < hi[1]) & (crop[:, 2] > lo[2]) & (crop[:, 2] < hi[2])]
        coll, empty, part = collision_and_empty(r, crop, proto, parts=True)
        det["stage"][sel] = 3
        det["collision"][sel], det["empty"][sel], det["min_mu"][sel] = coll, empty, -1.0
        det["collision_parts"][sel] = part
        evaluated.append(sel)
        if (~(coll | empty)).any():
            checks.append((k, sel[~(coll | empty)]))
    # force closure of the grasps that neither collide nor are empty: all objects' at once on their SDFs
    if checks:
        objs = [frame.objects[k] for k, _ in checks]
        if all(isinstance(o.closure, SdfForceClosure) for o in objs):
            bank, index = _bank([o.closure for o in frame.objects])
            alphas = bank.contact_alphas([rows[g] for _, g in checks], [o.cam_from_object for o in objs],
                                         [index[k] for k, _ in checks])
            det["min_mu"][np.concatenate([g for _, g in checks])] = min_friction(*alphas, proto.frictions)
        else:
            for o, (_, g) in zip(objs, checks, strict=True):
                det["min_mu"][g] = min_friction(*o.closure.contact_alphas(rows[g], o.cam_from_object), proto.frictions)
    ev = np.concatenate(evaluated)
    ev = ev[np.argsort(-rows[ev, 0])]  # eval_scene's argsort of the per-object lists, concatenated
    det["rank"][ev] = np.arange(len(ev))
    s = det["min_mu"][ev]
    return FrameResult(precision_at_k(s, proto), s, det["collision"][ev] | det["empty"][ev],
                       {"predicted": len(rows), "after_nms": n_nms, "evaluated": len(ev)}, details=det)


_BANKS: dict[tuple[int, ...], tuple[SdfBank, list[int]]] = {}


def _bank(closures: list[SdfForceClosure]) -> tuple[SdfBank, list[int]]:
    """The :class:`SdfBank` of a frame's models (made once per set of models) and each object's index in it."""
    key = tuple(id(c) for c in closures)
    if key not in _BANKS:
        unique = list({id(c): c for c in closures}.values())
        pos = {id(c): i for i, c in enumerate(unique)}
        if len(_BANKS) >= 2:  # scenes come one after the other; a bank holds its grids (~8 MB per model)
            _BANKS.pop(next(iter(_BANKS)))
        _BANKS[key] = (SdfBank(unique), [pos[id(c)] for c in closures])
    return _BANKS[key]


def nearest_points(queries: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(q,) index of the nearest of ``points`` (m, 3) to each query (q, 3); the lowest index among ties.

    A k-d tree finds the two nearest; where they are within rounding of each other the distances
    are recomputed as graspnetAPI's ``compute_closest_points`` computes them (``np.linalg.norm`` of
    the differences, first minimum), so that the same object wins.
    """
    from scipy.spatial import cKDTree

    if len(points) == 1:
        return np.zeros(len(queries), np.int64)
    d, idx = cKDTree(points).query(queries, k=2)
    out = idx[:, 0].copy()
    close = np.flatnonzero(d[:, 1] - d[:, 0] <= 1e-9 * np.maximum(d[:, 1], 1e-300) + 1e-15)
    if len(close):
        out[close] = np.argmin(np.linalg.norm(queries[close, None, :] - points[None], axis=-1), axis=-1)
    return out


def summarise(precisions: np.ndarray, proto: Protocol) -> dict[str, Any]:
    """AP numbers of stacked frame precisions (frames, top_k, n_mu) (in percent, as papers report)."""
    p = np.asarray(precisions)
    if p.size == 0:
        return {"AP": 0.0, "AP_mu": {str(m): 0.0 for m in proto.frictions}, "frames": 0}
    per_mu = p.mean(axis=(0, 1))
    return {"AP": 100 * float(p.mean()), "AP_mu": {str(m): 100 * float(v) for m, v in zip(proto.frictions, per_mu, strict=True)},
            "frames": int(len(p)), "precision_at_k": (100 * p.mean(axis=0)).tolist()}
