"""The refinement perturbation's two pivots (thesis §4.3.2's R P about the hand base, or the pad centre)."""

from __future__ import annotations

import numpy as np
import pytest
from grasplab_core import gripper as G
from grasplab_core.grasps import perturb
from grasplab_core.sampling import random_rotations
from grasplab_models.collision.refine import _within


def _poses(n, rng):
    p = np.tile(np.eye(4), (n, 1, 1))
    p[:, :3, :3] = random_rotations(n, np.pi, rng)
    p[:, :3, 3] = rng.normal(size=(n, 3))
    return p


def _angle(a, b):
    rel = np.einsum("nji,njk->nik", a[:, :3, :3], b[:, :3, :3])
    return np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))


@pytest.mark.parametrize("pivot", ["hand", "centre"])
def test_each_pivot_stays_put_within_the_trust_region_and_turns_at_most_the_bound(pivot):
    rng = np.random.default_rng(0)
    p = _poses(2000, rng)
    q = perturb(p, rng, 0.261, 0.02, pivot=pivot)
    depth = 0.0 if pivot == "hand" else G.PAD_DEPTH
    moved = np.linalg.norm((q[:, :3, 3] + depth * q[:, :3, 2]) - (p[:, :3, 3] + depth * p[:, :3, 2]), axis=1)
    ang = _angle(p, q)
    assert moved.max() <= 0.02 + 1e-12 and ang.max() <= 0.261 + 1e-9
    assert moved.max() > 0.018 and ang.max() > 0.25  # the bounds are reached, not a smaller box
    assert _within(p, q, 0.261, 0.02, pivot).all()
    np.testing.assert_allclose(q[:, 3], np.broadcast_to([0, 0, 0, 1], (2000, 4)))
    r = q[:, :3, :3]
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)


def test_the_hand_pivot_is_r_p_and_t_plus_d_and_swings_the_pads_further_than_the_centre_pivot():
    rng = np.random.default_rng(1)
    p = _poses(2000, rng)
    q = perturb(p, np.random.default_rng(2), 0.261, 0.0, pivot="hand")  # rotation only
    np.testing.assert_allclose(q[:, :3, 3], p[:, :3, 3])  # t + d with d = 0: the hand base stays
    assert _angle(p, q).max() <= 0.261 + 1e-9  # the angle of P = R^T R'
    pads = np.linalg.norm(q[:, :3, 2] - p[:, :3, 2], axis=1) * G.PAD_DEPTH  # the pad centre swings with the turn
    assert pads.max() == pytest.approx(2 * np.sin(0.261 / 2) * G.PAD_DEPTH, rel=0.05)
    c = perturb(p, np.random.default_rng(2), 0.261, 0.0, pivot="centre")
    np.testing.assert_allclose(c[:, :3, 3] + G.PAD_DEPTH * c[:, :3, 2], p[:, :3, 3] + G.PAD_DEPTH * p[:, :3, 2],
                               atol=1e-12)  # the centre pivot keeps the grasp point
    turn = random_rotations(2000, 0.261, np.random.default_rng(2))  # the draws both made
    np.testing.assert_allclose(q[:, :3, :3], p[:, :3, :3] @ turn, atol=1e-12)  # hand: R P (a hand-frame axis)
    np.testing.assert_allclose(c[:, :3, :3], turn @ p[:, :3, :3], atol=1e-12)  # centre: about a camera-frame axis
    with pytest.raises(ValueError, match="pivot"):
        perturb(p, rng, pivot="tip")
