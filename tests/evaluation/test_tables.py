"""Thesis-layout tables: our numbers land in the right cells next to the thesis' own."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from grasplab_evaluation.cli import cli
from grasplab_evaluation.collision import collision_metrics


def test_collision_tables_put_ours_next_to_the_thesis_and_say_why_they_are_not_comparable(tmp_path):
    rng = np.random.default_rng(0)
    label = rng.integers(0, 2, 400)
    rep = {"cgn-larger": collision_metrics(label, label * 0.8 + 0.1 * rng.random(400)),  # perfect ranking
           "mfcm": collision_metrics(label, rng.random(400))}
    rep["cgn-larger"]["source"] = {"preset": "cgn-larger", "steps": 10, "batch": 12, "train_samples": 240, "epochs": 0.5}
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "collision.json").write_text(json.dumps(rep))
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "refine.json").write_text(json.dumps(
        {"attempted": 200, "successful": 150, "non_colliding": 90, "still_grasping": 148, "fully_valid": 90,
         "settings": {"search": "greedy", "accept": 0.1, "max_tries": 100}}))
    r = CliRunner().invoke(cli, ["table", "collision", "--collision", str(tmp_path / "c"), "--refine",
                                 str(tmp_path / "r"), "--profile", "smoke", "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "t.md").read_text()
    assert ("| cgn-larger | cgn-larger / 10 / 0.5 | 1.000 | 1.000/1.000 | 1.000/1.000 | 0.873 | 0.851/0.900 | "
            "0.906/0.841 | **not comparable**: data: not recorded (the thesis: ACRONYM-FORK01-COL, ShapeNetSem objects); "
            "trained 10 steps = 0.5 epochs (the thesis: about 30) |") in md
    assert "0.527/0.806 (T5.8)" in md and "Ours: profile smoke; data not recorded" in md
    assert "the thesis' MFCM figures are on GraspNet-1Billion proposals" in md
    # refinement: 90 of 200 attempted is 45.0 %, of 150 successful 60.0 %; the thesis' 51.5 % is of successful
    assert "| valid | 90 | 45.0% | 60.0% | 17962 | 48.8% | 51.5% |" in md
    assert "search greedy (the thesis: random); accept 0.1 (the thesis: 0.5)" in md
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["fig_5_5"]["cgn-larger"]["precision_at_recall_0.75"] == pytest.approx(1.0)
    assert data["fig_5_5"]["cgn-larger"]["thesis"] == 0.583 and data["profile"] == "smoke"
    assert len(data["table_5_7"]["cgn-larger"]["not_comparable"]) == 2
    assert data["table_5_9"]["settings"]["search"] == "greedy"


def _ap_report(d, ap, dataset, predictions=None, frames=4):
    d.mkdir(parents=True)
    (d / "report.json").write_text(json.dumps({"AP": ap, "dataset": dataset, "frames": frames,
                                               "predictions": str(predictions or d)}))
    return d


def test_ap_table_records_data_width_and_training_and_refuses_other_files(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"model": "contact-graspnet", "preset": "cpu-small", "steps": 60,
                                                 "config": {"batch": 4}}))
    (run / "metrics.json").write_text(json.dumps({"preset": "cpu-small", "steps": 60}))
    preds = tmp_path / "preds"
    preds.mkdir()
    (preds / "predict.json").write_text(json.dumps({"model": "contact-graspnet", "checkpoint": str(run),
                                                    "opening": 0.08, "s_high": 0.23, "s_low": 0.19}))
    gpreds = tmp_path / "gpreds"
    gpreds.mkdir()
    (gpreds / "predict.json").write_text(json.dumps({"model": "graspnet", "collision": "mfcm"}))
    emb = {"views": "/x/novel-views.zarr", "split": "seen", "variant": "fork01"}
    seen = _ap_report(tmp_path / "seen", 20.5, {"graspnet_root": "/gn", "camera": "kinect", "split": "seen",
                                                "scenes": [100, 101]}, gpreds, frames=512)
    novel = _ap_report(tmp_path / "novel", 4.25, {**emb, "split": "novel"}, gpreds)
    cgn = _ap_report(tmp_path / "cgn", 1.5, {**emb, "split": "novel"}, preds)
    r = CliRunner().invoke(cli, ["table", "ap", "--report", f"graspnet+mfcm={seen}", "--report", f"graspnet+mfcm={novel}",
                                 "--report", f"contact-graspnet={cgn}", "--profile", "demo", "--out", str(tmp_path / "ap")])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "ap.md").read_text()
    assert "ours on GraspNet-1Billion, embedded views store (fork01)" in md and "profile demo" in md
    assert ("| graspnet+mfcm | 20.50 | n/a | 4.25 | 41.96 | 37.29 | 12.15 | **not comparable**: training length not "
            "recorded; data: our embedded scenes, not GraspNet-1Billion |") in md
    assert ("| contact-graspnet | n/a | n/a | 1.50 | 9.64 | 12.24 | 3.70 | **not comparable**: data: our embedded "
            "scenes, not GraspNet-1Billion; trained 60 steps (the thesis: 144000 iterations at batch 3) |") in md
    # the width convention of each row is in the table: fixed opening (Contact-GraspNet) vs decoded (GraspNet)
    assert "| graspnet+mfcm | seen | GraspNet-1Billion (kinect) | 2 | 512 | ? | ? | decoded opening; collision mfcm |" in md
    assert "| contact-graspnet | novel | embedded views store (fork01) | ? | 4 | cpu-small | 60 | fixed 0.08 m opening; thresholds 0.23/0.19 |" in md
    assert "contact-graspnet-crv (thesis only) | not run" in md
    data = json.loads((tmp_path / "ap.json").read_text())
    assert data["rows"]["contact-graspnet"]["data"][0]["settings"]["steps"] == 60
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "report.json").write_text("{}")
    from grasplab_core.errors import InputError
    from grasplab_evaluation.tables import ap_table

    with pytest.raises(InputError, match="not an `evaluation ap` report"):
        ap_table({"x": tmp_path / "bad"})


def test_every_thesis_constant_names_its_table_or_section_and_page():
    from grasplab_evaluation import thesis

    names = [k for k in vars(thesis) if k.isupper() and k not in ("SOURCES", "REFERENCE_SOURCES")]
    assert len(names) >= 10
    for k in names:
        src = thesis.SOURCES.get(k) or thesis.REFERENCE_SOURCES.get(k)
        assert src, f"{k} has no source"
        if k in thesis.SOURCES:
            assert ("Table" in src or "§" in src or "Fig." in src) and "p. " in src, f"{k}: {src}"
    assert set(thesis.SOURCES) | set(thesis.REFERENCE_SOURCES) == set(names)


def test_a_shipped_checkpoint_file_names_its_preset_and_steps_from_its_json_twin(tmp_path):
    import json

    from grasplab_evaluation.tables import checkpoint_info

    ck = tmp_path / "checkpoints" / "contact-cpu.pt"
    ck.parent.mkdir()
    ck.write_bytes(b"weights")
    assert "preset" not in checkpoint_info(ck)  # no run folder, no twin: nothing to say
    ck.with_suffix(".json").write_text(json.dumps({"preset": "cpu", "steps": 2500, "seed": 0}))
    info = checkpoint_info(ck)
    assert (info["preset"], info["steps"], info["shipped"]) == ("cpu", 2500, str(ck))
