"""The vectorised COL perturbation loop gives the previous loop's sources, motions, checks and generator state.

The previous loop (one Python iteration per active source and round) is kept here as the reference;
both run on the same colliders with generators of the same seed, on whole composed COL scenes, with
the thesis constants and with constants that exhaust sources (few tries, tiny motions) and the
source list (more wanted than can be found).
"""

from __future__ import annotations

import numpy as np
import pytest
from grasplab_datagen.scenes import label
from grasplab_datagen.scenes.build import ScenesConfig, eligible_objects, make_scene
from grasplab_datagen.scenes.collide import SceneCollider
from grasplab_datagen.scenes.label import PerturbConfig, candidate_grasps, perturbations


def _previous_perturb_until_colliding(poses, order, wanted, collider, rng, cfg):  # noqa: ANN001, ANN202
    """The replaced loop, as it was."""
    found_src: list[int] = []
    found_m: list[np.ndarray] = []
    tries = np.zeros(len(order), np.int64)
    active: list[int] = []
    ptr = 0
    checks = 0
    while len(found_src) < wanted:
        need = wanted - len(found_src)
        want_active = int(np.ceil(need * 1.25)) + 4
        while len(active) < want_active and ptr < len(order):
            active.append(ptr)
            ptr += 1
        if not active:
            break
        act = np.array(active)
        base = poses[order[act]]
        motion = perturbations(base, rng, cfg)
        hit = collider.collides(motion @ base)
        checks += len(act)
        tries[act] += 1
        keep = []
        for j, a in enumerate(act):
            if hit[j] and len(found_src) < wanted:
                found_src.append(int(order[a]))
                found_m.append(motion[j])
            elif not hit[j] and tries[a] < cfg.tries:
                keep.append(int(a))
        active = keep
    return np.array(found_src, np.int64), np.array(found_m).reshape(-1, 4, 4), checks


def _cfg(lib, grasps, **kw):  # noqa: ANN001, ANN003, ANN202
    return ScenesConfig(library=str(lib), grasps=str(grasps), scenes=3, min_objects=4, max_objects=6, seed=11,
                        variant="col", **kw)


@pytest.fixture(scope="module")
def composed(lib_and_grasps):  # noqa: ANN001, ANN201
    """(composition, support extents, world_from_support) of three COL scenes."""
    lib, grasps = lib_and_grasps
    cfg = _cfg(lib, grasps)
    names = eligible_objects(cfg)
    seen = []
    real = label.label_scene

    def spy(comp, ext, wfs, *a, **k):  # noqa: ANN001, ANN002, ANN003, ANN202
        seen.append((comp, ext, wfs))
        return real(comp, ext, wfs, *a, **k)

    label.label_scene = spy
    try:
        for k in range(3):
            make_scene(cfg, names, k)
    finally:
        label.label_scene = real
    return seen


@pytest.mark.parametrize(("wanted_scale", "pcfg"), [
    (1.0, PerturbConfig()),
    (1.0, PerturbConfig(max_angle=0.02, max_translation=0.002, tries=3)),  # sources run out of tries
    (50.0, PerturbConfig(tries=2)),  # more wanted than the sources can give: the source list runs out
])
def test_vectorised_perturbation_loop_matches_the_previous_loop(composed, wanted_scale, pcfg):  # noqa: ANN001
    for j, (comp, ext, wfs) in enumerate(composed):
        cand = candidate_grasps(comp)
        meshes = [(a.vertices, a.bvh, p, a.box_tree) for a, p in zip(comp.assets, comp.world_from_object, strict=True)]
        collider = SceneCollider(ext, wfs, meshes)
        coll = collider.collides(cand["world_from_grasp"], skip_object=cand["scene_object"])
        free = np.flatnonzero(~coll)
        wanted = int(min(len(free) // 2, coll.sum()) * wanted_scale)
        order = np.random.default_rng(j).permutation(free)
        rng_new, rng_old = np.random.default_rng(100 + j), np.random.default_rng(100 + j)
        got = label._perturb_until_colliding(cand["world_from_grasp"], order, wanted, collider, rng_new, pcfg)
        want = _previous_perturb_until_colliding(cand["world_from_grasp"], order, wanted, collider, rng_old, pcfg)
        assert len(want[0]) > 0
        for g, w in zip(got, want, strict=True):
            if isinstance(w, np.ndarray):
                assert g.dtype == w.dtype and g.shape == w.shape
            np.testing.assert_array_equal(g, w)
        assert rng_new.integers(1 << 62) == rng_old.integers(1 << 62)  # the same draws were made


def test_col_scenes_with_the_previous_loop_are_bit_identical(lib_and_grasps, monkeypatch):  # noqa: ANN001
    lib, grasps = lib_and_grasps
    cfg = _cfg(lib, grasps)
    names = eligible_objects(cfg)
    got = [make_scene(cfg, names, k)["grasps"] for k in range(3)]
    monkeypatch.setattr(label, "_perturb_until_colliding", _previous_perturb_until_colliding)
    want = [make_scene(cfg, names, k)["grasps"] for k in range(3)]
    assert sum(int((w["col_kind"] == 2).sum()) for w in want) > 0
    for g, w in zip(got, want, strict=True):
        assert set(g) == set(w)
        for f in w:
            assert g[f].dtype == w[f].dtype
            np.testing.assert_array_equal(g[f], w[f])
