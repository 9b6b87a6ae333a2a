"""Scene grasp labels: ACRONYM-FORK01 (thesis §4.1.2.5) and ACRONYM-FORK01-COL (§4.3.4).

Every physics-successful object grasp with two fork contacts is moved into the scene by its
object's pose and checked against the whole scene (support + other objects) with the real
Panda collision mesh (:class:`~grasplab_datagen.scenes.collide.SceneCollider`).

* **fork01** keeps the collision-free ones (``collision_free`` true, COL fields -1).
* **col** keeps a 1:1 set per scene: ``2m`` valid grasps (label 0, kind 0: successful in
  isolation, collision-free in the scene), ``m`` successful-in-isolation grasps that collide in
  the clutter (label 1, kind 1) and ``m`` valid grasps perturbed until they collide (label 1,
  kind 2). A perturbation rotates the hand about the point between its finger pads by
  U[0, ``max_angle``] about a uniform random axis and translates it by U[0, ``max_translation``]
  in a uniform random direction; each source grasp gets up to ``tries`` perturbations, each
  checked against the whole scene *including* the grasped object. The contacts of a perturbed
  grasp are its source's contacts moved with the hand; ``source_grasp`` names the source, which
  is always one of the stored valid grasps. ``m = min(#valid // 2, #colliding, #perturbed)``.

Rows are sorted by (scene object, kind), so each object's grasps are contiguous.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from grasplab_core.grasps import TRUST_ANGLE, TRUST_TRANSLATION, perturbation_motions, transform_points

from grasplab_datagen.scenes.collide import SceneCollider
from grasplab_datagen.scenes.compose import Composition

GRASP_FIELDS = ("world_from_grasp", "contacts", "contact_width", "scene_object", "object_grasp", "physics_success",
                "collision_free", "col_label", "col_kind", "source_grasp")


@dataclass(frozen=True)
class PerturbConfig:
    """COL perturbation constants (thesis §4.3.4).

    Attributes:
        max_angle: rotation angle bound, rad (U[0, 0.261]).
        max_translation: translation bound, m (U[0, 0.02]).
        tries: perturbations per source grasp before giving it up.
    """

    max_angle: float = TRUST_ANGLE
    max_translation: float = TRUST_TRANSLATION
    tries: int = 20


@dataclass
class SceneGrasps:
    """The grasps of one scene (rows local to the scene) and how they were made."""

    arrays: dict[str, np.ndarray]
    stats: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.arrays["contact_width"])


def perturbations(world_from_grasp: np.ndarray, rng: np.random.Generator, cfg: PerturbConfig) -> np.ndarray:
    """(n, 4, 4) world-frame motions ``M`` (perturbed = ``M @ pose``) of the COL rule: the trust region's
    (:func:`grasplab_core.grasps.perturbation_motions`; the rotation about the grasp centre) with ``cfg``'s bounds."""
    return perturbation_motions(world_from_grasp, rng, cfg.max_angle, cfg.max_translation)


def _empty() -> dict[str, np.ndarray]:
    return {"world_from_grasp": np.zeros((0, 4, 4)), "contacts": np.zeros((0, 2, 3)), "contact_width": np.zeros(0),
            "scene_object": np.zeros(0, np.int32), "object_grasp": np.zeros(0, np.int64)}


def candidate_grasps(comp: Composition) -> dict[str, np.ndarray]:
    """All successful object grasps of the placed objects, moved into the world frame."""
    parts = []
    for k, (a, pose) in enumerate(zip(comp.assets, comp.world_from_object, strict=True)):
        c = transform_points(pose, a.contacts)
        parts.append({"world_from_grasp": pose @ a.obj_from_grasp, "contacts": c,
                      "contact_width": np.linalg.norm(c[:, 0] - c[:, 1], axis=1),
                      "scene_object": np.full(len(c), k, np.int32), "object_grasp": a.object_grasp})
    if not parts:
        return _empty()
    return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}


def label_scene(comp: Composition, support_extents: np.ndarray, world_from_support: np.ndarray, variant: str,
                rng: np.random.Generator, perturb: PerturbConfig | None = None, check_own_object: bool = False,
                support_clearance: float = 0.0) -> SceneGrasps:
    """Collision-filter and label the grasps of a composed scene.

    Args:
        comp: the placed objects.
        support_extents, world_from_support: the support box.
        variant: 'fork01' or 'col'.
        rng: the scene's labelling generator.
        perturb: COL perturbation constants.
        check_own_object: also check each object grasp against its own object (object grasps are
            sampled collision-free with the same gripper mesh, so this is off by default).
        support_clearance: see :class:`SceneCollider`.

    Returns:
        :class:`SceneGrasps` with the fields of :data:`GRASP_FIELDS` (``source_grasp`` local).
    """
    import time

    perturb = perturb or PerturbConfig()
    cand = candidate_grasps(comp)
    collider = SceneCollider(support_extents, world_from_support,
                             [(a.vertices, a.bvh, p, a.box_tree)
                              for a, p in zip(comp.assets, comp.world_from_object, strict=True)],
                             support_clearance=support_clearance)
    n = len(cand["contact_width"])
    skip = None if check_own_object else cand["scene_object"]
    coll = collider.collides(cand["world_from_grasp"], skip_object=skip)
    free_idx, coll_idx = np.flatnonzero(~coll), np.flatnonzero(coll)
    stats: dict[str, Any] = {"candidates": n, "collision_free": len(free_idx), "colliding": len(coll_idx),
                             "filter_seconds": collider.stats.seconds}
    if variant == "fork01":
        sel = free_idx
        out = {k: v[sel] for k, v in cand.items()}
        m_sel = len(sel)
        out.update(physics_success=np.ones(m_sel, bool), collision_free=np.ones(m_sel, bool),
                   col_label=np.full(m_sel, -1, np.int8), col_kind=np.full(m_sel, -1, np.int8),
                   source_grasp=np.full(m_sel, -1, np.int64))
    elif variant == "col":
        t0 = time.perf_counter()
        m0 = min(len(free_idx) // 2, len(coll_idx))
        order = rng.permutation(free_idx)
        src, motion, tries = _perturb_until_colliding(cand["world_from_grasp"], order, m0, collider, rng, perturb)
        m = min(m0, len(src))
        src, motion = src[:m], motion[:m]
        rest = np.setdiff1d(free_idx, src)
        valid = np.concatenate([src, rng.choice(rest, size=m, replace=False)])
        colliding = rng.choice(coll_idx, size=m, replace=False)
        stats.update(perturb_tries=tries, perturbed=m, perturb_seconds=time.perf_counter() - t0)
        out = _col_rows(cand, valid, colliding, src, motion)
    else:
        raise ValueError(f"unknown variant {variant!r}; expected 'fork01' or 'col'")
    order = np.lexsort((out["col_kind"], out["scene_object"]))
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    out = {k: v[order] for k, v in out.items()}
    has_src = out["source_grasp"] >= 0
    out["source_grasp"][has_src] = inverse[out["source_grasp"][has_src]]
    stats["checks"] = collider.stats.poses
    stats["fcl_calls"] = collider.stats.support_fcl + collider.stats.object_fcl
    stats["collide_seconds"] = collider.stats.seconds
    return SceneGrasps(out, stats)


def _perturb_until_colliding(poses: np.ndarray, order: np.ndarray, wanted: int, collider: SceneCollider,
                             rng: np.random.Generator, cfg: PerturbConfig) -> tuple[np.ndarray, np.ndarray, int]:
    """Perturb sources (in ``order``) until ``wanted`` collide; returns sources, motions, checks made.

    Sources are tried in rounds (one perturbation each per round, all checked in one batch); a
    source leaves after its first colliding perturbation or after ``cfg.tries`` attempts. A round
    tops the active sources up to ``ceil(1.25 need) + 4`` from ``order`` (``need``: collisions still
    wanted), keeps the first ``need`` colliding ones in the active order, and carries the others
    that stay free and have tries left over, in order, ahead of the newcomers.
    """
    found_src: list[np.ndarray] = []
    found_m: list[np.ndarray] = []
    n_found = 0
    tries = np.zeros(len(order), np.int64)
    active = np.zeros(0, np.int64)  # positions in ``order``
    ptr = 0
    checks = 0
    while n_found < wanted:
        need = wanted - n_found
        add = min(max(int(np.ceil(need * 1.25)) + 4 - len(active), 0), len(order) - ptr)
        if add:
            active = np.concatenate([active, np.arange(ptr, ptr + add, dtype=np.int64)])
            ptr += add
        if not len(active):
            break
        base = poses[order[active]]
        motion = perturbations(base, rng, cfg)
        hit = collider.collides(motion @ base)
        checks += len(active)
        tries[active] += 1
        first = np.flatnonzero(hit)[:need]
        found_src.append(order[active[first]])
        found_m.append(motion[first])
        n_found += len(first)
        active = active[~hit & (tries[active] < cfg.tries)]
    return (np.concatenate(found_src).astype(np.int64) if found_src else np.zeros(0, np.int64),
            np.concatenate(found_m).reshape(-1, 4, 4) if found_m else np.zeros((0, 4, 4)), checks)


def _col_rows(cand: dict[str, np.ndarray], valid: np.ndarray, colliding: np.ndarray, src: np.ndarray,
              motion: np.ndarray) -> dict[str, np.ndarray]:
    m = len(colliding)
    nv = len(valid)
    pos_of = {int(g): i for i, g in enumerate(valid)}  # candidate row -> row in the output
    pert = {
        "world_from_grasp": motion @ cand["world_from_grasp"][src],
        "contacts": transform_points(motion, cand["contacts"][src]),
        "contact_width": cand["contact_width"][src],
        "scene_object": cand["scene_object"][src],
        "object_grasp": np.full(len(src), -1, np.int64),
    }
    rows = {k: np.concatenate([cand[k][valid], cand[k][colliding], pert[k]]) for k in pert}
    kinds = np.concatenate([np.zeros(nv, np.int8), np.ones(m, np.int8), np.full(len(src), 2, np.int8)])
    rows["physics_success"] = kinds < 2
    rows["collision_free"] = kinds == 0
    rows["col_label"] = (kinds > 0).astype(np.int8)
    rows["col_kind"] = kinds
    rows["source_grasp"] = np.concatenate([np.full(nv + m, -1, np.int64),
                                           np.array([pos_of[int(s)] for s in src], np.int64)])
    return rows
