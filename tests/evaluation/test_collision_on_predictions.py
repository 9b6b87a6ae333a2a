"""The thesis' stages 2 and 3 on predictions (§5.3.2-5.3.3): label on the meshes -> classify
(Collision-GraspNet, MFCM, occlusion-aware) -> metrics of both classes -> refine -> re-check -> Tables 5.8-5.9,
through the CLIs on a GraspNet-1Billion-layout root; and the thesis' weighted figures from its own counts."""

from __future__ import annotations

import json
import shutil
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from grasplab_core.version import SCHEMA_VERSION

PARITY = Path(__file__).parent / "fixtures" / "graspnet_parity"


def test_weighted_accuracy_and_f1_are_the_definitions_that_give_the_thesis_figures():
    from grasplab_evaluation import thesis
    from grasplab_evaluation.collision import decision_metrics

    def arrays(tp, fn, fp, tn):
        label = np.r_[np.ones(tp + fn), np.zeros(fp + tn)].astype(int)
        score = np.r_[np.ones(tp), np.zeros(fn), np.ones(fp), np.zeros(tn)]
        return label, score

    c = thesis.MFCM_TABLE_5_8["confusion"]
    m = decision_metrics(*arrays(c["tp_colliding"], c["fn_colliding"], c["fp_colliding"], c["tn_colliding"]), 0.5)
    assert (round(m["colliding"]["precision"], 3), round(m["colliding"]["recall"], 3)) == (0.527, 0.750)
    assert (round(m["valid"]["precision"], 3), round(m["valid"]["recall"], 3)) == (0.806, 0.606)
    assert round(m["weighted_f1"], 3) == thesis.WEIGHTED_5_3_2["mfcm"]["weighted_f1"] == 0.665
    assert round(m["weighted_accuracy"], 3) == 0.678  # the thesis quotes 0.668 (see thesis.WEIGHTED_5_3_2)
    n_col, n_val = thesis.PREDICTIONS_5_3_2["colliding"], thesis.PREDICTIONS_5_3_2["valid"]
    for key in ("cgn-larger @ 0.046", "cgn-larger @ 0.5"):
        w = thesis.WEIGHTED_5_3_2[key]
        tp = round(w["recall"] * n_col)
        fp = round(tp / w["precision"]) - tp
        m = decision_metrics(*arrays(tp, n_col - tp, fp, n_val - fp), 0.5)
        assert round(m["weighted_accuracy"], 3) == w["weighted_accuracy"], key
        assert round(m["weighted_f1"], 3) == w["weighted_f1"], key


def _cli(module, *args):
    cli = __import__(f"grasplab_{module}.cli", fromlist=["cli"]).cli
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == 0, r.output + repr(r.exception)
    return r


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two untrained Collision-GraspNet checkpoints (a fast and a faithful tiny one), as `models train` writes them."""
    import torch
    from grasplab_models.checkpoints import save_checkpoint
    from grasplab_models.collision.net import PRESETS as COL
    from grasplab_models.collision.net import SALayer, build_model

    root = tmp_path_factory.mktemp("runs")
    torch.manual_seed(0)
    faithful = replace(COL["cpu-small"], name="tiny", scene_points=64, gripper_points=32, layers=(
        SALayer(16, (0.2, 0.4), (8, 8), ((8, 16), (8, 16))),), global_mlp=(32, 32), fc=(16,), dropout=0.0, batch=8)
    out = {}
    for name, cfg, model, kind in (("fast", COL["cpu-small-fast"], build_model(COL["cpu-small-fast"]), None),
                                   ("faithful", faithful, build_model(faithful), None)):
        d = root / name
        d.mkdir()
        state = {"model": model.state_dict(), "step": 0, "config": cfg.to_dict(), "schema_version": SCHEMA_VERSION,
                 "preset": cfg.name}
        if kind:
            state["model_type"] = kind
        save_checkpoint(state, d / "checkpoint.pt")
        (d / "config.json").write_text(json.dumps({"preset": cfg.name, "steps": 3, "model": cfg.to_dict()}))
        (d / "metrics.json").write_text(json.dumps({"preset": cfg.name, "steps": 3, "train_samples": 120}))
        out[name] = d
    return out


@pytest.mark.needs("models")
def test_stages_2_and_3_run_end_to_end_on_a_graspnet_root_and_every_method_sees_the_same_samples(graspnet_layout, runs,
                                                                                                 tmp_path, monkeypatch):
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_models.collision.filters import mfcm_scores
    from grasplab_models.collision.refine import _within, points_between_fingers
    from grasplab_models.on_predictions import RootFrames, read_poses

    root, dump = graspnet_layout, tmp_path / "dump"
    src = ["--graspnet-root", root, "--camera", "realsense", "--split", "seen"]
    # predictions: the parity fixture's dumps of these frames (ground truth, jittered, pushed and random grasps);
    # `models predict --graspnet-root` writes the same layout (tests/models/test_graspnet_predict.py)
    (dump / "scene_0100" / "realsense").mkdir(parents=True)
    for a in (0, 1):
        shutil.copy(PARITY / "dump" / "scene_0100" / "realsense" / f"{a:04d}.npy", dump / "scene_0100" / "realsense")
    labels = tmp_path / "labels.npz"
    _cli("evaluation", "label-predictions", *src, "--predictions", dump, "--out", labels)
    lab = np.load(labels)
    assert len(lab["row"]) == 80 and 10 < lab["label"].sum() < 70  # 40 a frame, both classes on the meshes
    results = {}
    for name, method in (("mfcm", "mfcm"), ("occlusion-aware", "occlusion-aware"), ("fast", runs["fast"]),
                         ("faithful", runs["faithful"])):
        results[name] = tmp_path / f"{name}.npz"
        _cli("models", "classify-predictions", "--method", method, *src, "--predictions", dump,
             "--labels", labels, "--out", results[name], "--max-samples", "60")
    first = np.load(results["mfcm"])
    assert len(first["label"]) == 60
    for name, path in results.items():  # the same seeded subset for every method, labels from the meshes
        z = np.load(path)
        np.testing.assert_array_equal(z["frame"], first["frame"], err_msg=name)
        np.testing.assert_array_equal(z["row"], first["row"], err_msg=name)
        k = {(f, r): i for i, (f, r) in enumerate(zip(lab["frame"], lab["row"], strict=True))}
        assert z["label"].tolist() == [int(lab["label"][k[(f, r)]]) for f, r in zip(z["frame"], z["row"], strict=True)]
    # MFCM's raw score is graspnet-baseline's detector on the frame's sampled points
    frames = RootFrames(root, "realsense", "seen")  # 20000 points a frame, as classify-predictions samples them
    for key in np.unique(first["frame"]):
        sel = first["frame"] == key
        pose, width = read_poses(frames.prediction_path(dump, key), first["row"][sel])
        np.testing.assert_allclose(first["raw"][sel], mfcm_scores(frames.observation(key)["points"],
                                                                  pose_to_graspnet(pose, width)))
    _cli("evaluation", "collision", *[f"--results={n}={p}" for n, p in results.items()], "--also-threshold", "0.046",
         "--out", tmp_path / "pred-report")
    rep = json.loads((tmp_path / "pred-report" / "collision.json").read_text())
    assert rep["mfcm"]["analytic"] and "at_threshold" not in rep["mfcm"] and "0.046" in rep["fast"]["at_threshold"]
    assert rep["fast"]["source"]["preset"] == "cpu-small-fast"
    for f in ("collision_pr_colliding.png", "collision_pr.png"):
        assert (tmp_path / "pred-report" / f).read_bytes()[:4] == b"\x89PNG"
    # stage 3: refine what the classifier calls colliding, re-check on the meshes; a stand-in classifier with a
    # known answer ("colliding" iff the hand origin's x lies in the upper half of its centimetre, so that a
    # perturbation of up to 2 cm can always leave it) makes the accepted tries checkable
    import grasplab_models.collision.net as cn

    def rule(p):
        return (np.mod(np.asarray(p)[:, 0, 3] * 100, 1.0) >= 0.5).astype(float)

    monkeypatch.setattr(cn, "classify", lambda model, scene, p: rule(p))
    refined = tmp_path / "refined.npz"
    _cli("models", "refine", "--checkpoint", runs["fast"], *src, "--points", "100000", "--predictions", dump,
         "--labels", labels, "--threshold", "0.5", "--accept", "0.5", "--tries", "20", "--out", refined)
    z = np.load(refined)
    assert len(z["frame"]) == 80 and z["attempted"].any()
    np.testing.assert_array_equal(z["attempted"], z["classifier_score"] >= 0.5)
    np.testing.assert_array_equal(z["attempted"], rule(z["original"]) == 1)
    acc = np.flatnonzero(z["accepted"])
    assert len(acc) > 5 and (rule(z["pose"][acc]) == 0).all()  # accepted tries are ones the classifier calls valid
    assert not z["accepted"][~z["attempted"]].any()
    assert _within(z["original"][acc], z["pose"][acc], 0.261, 0.02).all()
    dense = RootFrames(root, "realsense", "seen", points=100000)
    for i in acc:
        pts = dense.observation(str(z["frame"][i]))["points"]
        assert points_between_fingers(pts, z["pose"][i][None])[0] >= 5
    checked = tmp_path / "checked.npz"
    _cli("evaluation", "recheck", *src, "--refined", refined, "--out", checked)
    c = np.load(checked)
    np.testing.assert_array_equal(c["original_colliding"], z["label"] == 1)  # the recheck agrees with the labels
    _cli("evaluation", "refine", "--results", checked, "--out", tmp_path / "ref-report")
    t = json.loads((tmp_path / "ref-report" / "refine.json").read_text())
    att, y = z["attempted"], z["label"] == 1
    assert t["classification"]["precision"] == pytest.approx((att & y).sum() / att.sum())
    assert t["classification"]["recall"] == pytest.approx((att & y).sum() / max(y.sum(), 1))
    assert t["settings"]["threshold"] == 0.5 and t["settings"]["pivot"] == "centre" and t["proposals_from"] == "predictions"
    _cli("evaluation", "table", "collision", "--predictions", tmp_path / "pred-report", "--labels", labels,
             "--refine", tmp_path / "ref-report", "--profile", "test", "--out", tmp_path / "table")
    md = (tmp_path / "table.md").read_text()
    assert "## Table 5.8" in md and "## Table 5.9" in md and "## Fig. 5.5: colliding-class (class 1) PR on the predictions" in md
    assert "80 predictions" in md and "GraspNet-1Billion seen (realsense)" in md
    assert "| mfcm | analytic | 0.5 | colliding |" in md and "0.527 | 0.750 | 0.668 / 0.665" in md
    assert "| fast @ 0.046 |" in md
    assert "the generator's training not recorded" in md and "refined by cpu-small-fast (the thesis: cgn-larger)" in md
    assert "| precision | " in md and "| 0.729 |" in md
    data = json.loads((tmp_path / "table.json").read_text())
    assert data["predictions"]["predictions"] == 80 and data["table_5_8"]["mfcm"]["thesis"]["colliding"]["precision"] == 0.527
