"""Collision-classifier and refinement metrics on hand-computed examples."""

from __future__ import annotations

import json

import numpy as np
import pytest
from grasplab_evaluation.collision import (
    auroc,
    average_precision,
    collision_metrics,
    precision_at_recall,
    recall_at_precision,
    refinement_table,
)


def test_hand_computed_pr_auc_and_fixed_points():
    y = np.array([1, 0, 1, 0])
    s = np.array([0.9, 0.8, 0.7, 0.1])
    # PR points: (P 1, R .5), (.5, .5), (2/3, 1), (.5, 1) -> AP = .5 * 1 + .5 * 2/3
    assert average_precision(y, s) == pytest.approx(0.5 + 1 / 3)
    assert auroc(y, s) == pytest.approx(0.75)  # 3 of 4 positive-negative pairs ordered right
    assert precision_at_recall(y, s, 0.75) == pytest.approx(2 / 3)
    assert recall_at_precision(y, s, 0.9) == pytest.approx(0.5)
    assert auroc(y, -s) == pytest.approx(0.25)


def test_perfect_and_confusion_counts():
    y = np.array([1, 1, 0, 0, 0])
    m = collision_metrics(y, np.array([0.9, 0.6, 0.4, 0.2, 0.7]), bootstrap=0)
    assert m["confusion"] == {"tp_colliding": 2, "fp_colliding": 1, "fn_colliding": 0, "tn_colliding": 2}
    assert m["accuracy"] == pytest.approx(0.8)
    assert m["valid"]["precision"] == 1.0 and m["valid"]["recall"] == pytest.approx(2 / 3)
    perfect = collision_metrics(y, y.astype(float), bootstrap=0)
    assert perfect["auroc"] == 1.0 and perfect["valid"]["average_precision"] == 1.0


def test_bootstrap_intervals_bracket_the_estimate(rng):
    y = rng.integers(0, 2, 400)
    s = np.clip(y * 0.6 + rng.normal(0.2, 0.25, 400), 0, 1)
    scene = np.repeat(np.arange(40), 10)
    m = collision_metrics(y, s, scene, bootstrap=100)
    lo, hi = m["ci95"]["accuracy"]
    assert lo <= m["accuracy"] <= hi and hi - lo < 0.2


def test_refinement_table_counts_and_cli(tmp_path):
    from click.testing import CliRunner
    from grasplab_evaluation.cli import cli

    att = np.array([1, 1, 1, 1, 0], bool)
    acc = np.array([1, 1, 1, 0, 1], bool)
    free = np.array([1, 0, 1, 1, 1], bool)
    grasp = np.array([1, 1, 0, 1, 1], bool)
    t = refinement_table(att, acc, free, grasp)
    assert (t["attempted"], t["successful"], t["non_colliding"], t["still_grasping"], t["fully_valid"]) == (4, 3, 2, 2, 1)
    np.savez(tmp_path / "r.npz", attempted=att, accepted=acc, collision_free=free, grasping=grasp)
    r = CliRunner().invoke(cli, ["refine", "--results", str(tmp_path / "r.npz"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0 and "fully_valid 1" in r.output
    np.savez(tmp_path / "c.npz", label=np.array([1, 0, 1, 0]), score=np.array([0.9, 0.8, 0.7, 0.1]))
    r = CliRunner().invoke(cli, ["collision", "--results", f"m={tmp_path / 'c.npz'}", "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "o" / "collision.json").read_text())
    assert rep["m"]["auroc"] == pytest.approx(0.75) and (tmp_path / "o" / "collision_pr.png").exists()
