"""Refinement of colliding proposals (thesis §4.3.2): perturb until the classifier calls them valid.

Each proposal gets ``tries`` perturbations at once, always relative to the *original* pose (the
trust region): a rotation by U[0, ``max_angle``] about a uniform random axis and a translation by
U[0, ``max_translation``] in a uniform random direction. The rotation's pivot is a choice
(``pivot``; the draws are :func:`grasplab_core.grasps.perturb`'s, the bounds
:data:`~grasplab_core.grasps.TRUST_ANGLE` and :data:`~grasplab_core.grasps.TRUST_TRANSLATION`):

* ``"hand"``: the thesis' rule, ``R_pert = R P`` and ``t_pert = t + d`` (§4.3.2): the hand frame
  turns about its own origin, the hand base, so a 0.261 rad turn swings the finger pads by up to
  0.027 m on top of the translation;
* ``"centre"`` (the default, as the COL perturbation of datagen): the same turn about the point
  between the finger pads, which stays within ``max_translation`` of where it was; a deviation
  from the thesis, chosen so that the trust region bounds how far the grasp point moves.

All tries of all proposals are classified as one batch; a proposal takes its first try that the
model calls valid (probability below ``threshold``) and that has at least ``min_points`` observed
scene points in the closing region of the Panda pads at ``opening`` (0.08 m: the real hand's,
which is what closes on the object and what ``evaluation recheck`` tests with the object's surface
samples; the classifier's input gripper is the thesis' 0.1 m fork, a collision model, not the
grasp). The thesis asks for "scene points in the gripper finger opening" without a number; 5 keeps
a stray noise point from counting. The model's verdict is not the result: ``evaluation recheck``
re-checks the refined poses against the full meshes.
"""

from __future__ import annotations

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.grasps import TRUST_ANGLE, TRUST_TRANSLATION, perturb


def points_between_fingers(scene: np.ndarray, poses: np.ndarray, nearest: int = 256, chunk: int = 4096,
                           opening: float = G.MAX_OPENING) -> np.ndarray:
    """(n,) observed points (N, 3) inside the closing region of each pose (n, 4, 4) at ``opening``.

    Counted among the ``nearest`` scene points of each grasp centre (one KD-tree query for all
    poses), so the count is exact up to ``nearest`` and the cost does not grow with N.
    """
    from scipy.spatial import cKDTree

    region = G.closing_region(opening)
    out = np.zeros(len(poses), np.int64)
    if not len(poses) or not len(scene):
        return out
    k = min(nearest, len(scene))
    tree = cKDTree(scene)
    centre = poses[:, :3, 3] + G.PAD_DEPTH * poses[:, :3, 2]
    for s in range(0, len(poses), chunk):
        _, idx = tree.query(centre[s:s + chunk], k=k)
        pts = scene[np.asarray(idx).reshape(-1, k)]  # (m, k, 3)
        p = poses[s:s + chunk]
        local = np.einsum("mkj,mji->mki", pts - p[:, None, :3, 3], p[:, :3, :3])  # R^T (x - t)
        out[s:s + chunk] = np.all((local >= region[0]) & (local <= region[1]), axis=2).sum(axis=1)
    return out


def refine(model: object, scene: np.ndarray, poses: np.ndarray, tries: int = 100, max_angle: float = TRUST_ANGLE,
           max_translation: float = TRUST_TRANSLATION, min_points: int = 5, threshold: float = 0.5,
           seed: int = 0, batch: int = 4096, pivot: str = "centre",
           opening: float = G.MAX_OPENING) -> dict[str, np.ndarray]:
    """Refine (P, 4, 4) proposals against one view's points (N, 3).

    Returns:
        ``pose`` (P, 4, 4) refined (the original where refinement failed), ``accepted`` (P,) bool,
        ``tries`` (P,) the accepted try's number (``tries`` when none), ``score`` (P,) its score.
    """
    from grasplab_models.collision.net import classify

    rng = np.random.default_rng(seed)
    p = len(poses)
    cand = perturb(np.repeat(poses, tries, axis=0), rng, max_angle, max_translation, pivot)  # (P * T, 4, 4), per proposal
    score = np.concatenate([classify(model, scene, cand[i:i + batch]) for i in range(0, len(cand), batch)]) \
        if len(cand) else np.zeros(0)
    inside = points_between_fingers(scene, cand, opening=opening)
    ok = ((score < threshold) & (inside >= min_points)).reshape(p, tries)
    first = np.where(ok.any(1), ok.argmax(1), tries)
    accepted = first < tries
    pick = np.arange(p) * tries + np.minimum(first, tries - 1)
    out = poses.copy()
    out[accepted] = cand[pick[accepted]]
    return {"pose": out, "accepted": accepted, "tries": first, "score": np.where(accepted, score[pick], np.nan)}


def _within(orig: np.ndarray, cand: np.ndarray, max_angle: float, max_translation: float,
            pivot: str = "centre") -> np.ndarray:
    """(n,) whether each candidate stays in the trust region of its original pose (the pivot moved at
    most ``max_translation``, turned at most ``max_angle``)."""
    depth = G.PAD_DEPTH if pivot == "centre" else 0.0
    c0 = orig[:, :3, 3] + depth * orig[:, :3, 2]
    c1 = cand[:, :3, 3] + depth * cand[:, :3, 2]
    rel = np.einsum("nji,njk->nik", orig[:, :3, :3], cand[:, :3, :3])
    ang = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    return (np.linalg.norm(c1 - c0, axis=1) <= max_translation + 1e-12) & (ang <= max_angle + 1e-12)


def refine_greedy(model: object, scene: np.ndarray, poses: np.ndarray, tries: int = 100, rounds: int = 5,
                  max_angle: float = TRUST_ANGLE, max_translation: float = TRUST_TRANSLATION, min_points: int = 5,
                  threshold: float = 0.5, seed: int = 0, batch: int = 4096, pivot: str = "centre",
                  opening: float = G.MAX_OPENING) -> dict[str, np.ndarray]:
    """A stronger search within the same trust region and try budget: ``rounds`` rounds of
    ``tries / rounds`` perturbations each, every round around the lowest-scoring pose found so far
    (a greedy descent of the classifier's score), candidates outside the trust region of the
    original dropped. Same acceptance rule and output as :func:`refine`."""
    from grasplab_models.collision.net import classify

    rng = np.random.default_rng(seed)
    p = len(poses)
    per = max(1, tries // rounds)
    best = poses.copy()
    best_score = np.full(p, np.inf)
    out = poses.copy()
    accepted = np.zeros(p, bool)
    used = np.full(p, tries)
    for rd in range(rounds):
        todo = np.flatnonzero(~accepted)
        if not len(todo):
            break
        scale = 1.0 if rd == 0 else 0.5
        base = np.repeat(best[todo], per, axis=0)
        orig = np.repeat(poses[todo], per, axis=0)
        cand = perturb(base, rng, max_angle * scale, max_translation * scale, pivot)
        inside_tr = _within(orig, cand, max_angle, max_translation, pivot)
        score = np.concatenate([classify(model, scene, cand[i:i + batch]) for i in range(0, len(cand), batch)])
        score = np.where(inside_tr, score, np.inf)
        between = points_between_fingers(scene, cand, opening=opening)
        ok = ((score < threshold) & (between >= min_points)).reshape(len(todo), per)
        sc = score.reshape(len(todo), per)
        first = np.where(ok.any(1), ok.argmax(1), per)
        hit = first < per
        pick = np.arange(len(todo)) * per + np.minimum(first, per - 1)
        out[todo[hit]] = cand[pick[hit]]
        accepted[todo[hit]] = True
        used[todo[hit]] = rd * per + first[hit]
        j = sc.argmin(1)  # move the search to the best candidate of the round
        better = sc[np.arange(len(todo)), j] < best_score[todo]
        idx = todo[better]
        best[idx] = cand[(np.arange(len(todo)) * per + j)[better]]
        best_score[idx] = sc[np.arange(len(todo)), j][better]
    return {"pose": out, "accepted": accepted, "tries": used, "score": np.where(accepted, 0.0, np.nan)}
