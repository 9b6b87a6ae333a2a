"""Thesis-layout tables: our numbers land in the right cells next to the thesis' own."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from grasplab_evaluation.cli import cli
from grasplab_evaluation.collision import collision_metrics


def test_collision_tables_put_ours_next_to_the_thesis(tmp_path):
    rng = np.random.default_rng(0)
    label = rng.integers(0, 2, 400)
    rep = {"cgn-larger": collision_metrics(label, label * 0.8 + 0.1 * rng.random(400)),  # perfect ranking
           "mfcm": collision_metrics(label, rng.random(400))}
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "collision.json").write_text(json.dumps(rep))
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "refine.json").write_text(json.dumps(
        {"attempted": 200, "successful": 150, "non_colliding": 90, "still_grasping": 148, "fully_valid": 90}))
    r = CliRunner().invoke(cli, ["table", "collision", "--collision", str(tmp_path / "c"), "--refine",
                                 str(tmp_path / "r"), "--out", str(tmp_path / "t")])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "t.md").read_text()
    assert "| cgn-larger | 1.000 | 1.000/1.000 | 1.000/1.000 | 0.873 | 0.851/0.900 | 0.906/0.841 |" in md
    assert "0.527/0.806 (T5.8)" in md
    # refinement: 90 of 200 attempted is 45.0 %, of 150 successful 60.0 %; the thesis' 51.5 % is of successful
    assert "| valid | 90 | 45.0% | 60.0% | 17962 | 48.8% | 51.5% |" in md
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["fig_5_5"]["cgn-larger"]["precision_at_recall_0.75"] == pytest.approx(1.0)
    assert data["fig_5_5"]["cgn-larger"]["thesis"] == 0.583


def test_ap_table_reads_reports_per_split_and_refuses_other_files(tmp_path):
    for split, ap in (("seen", 20.5), ("novel", 4.25)):
        d = tmp_path / split
        d.mkdir()
        (d / "report.json").write_text(json.dumps({"AP": ap, "dataset": {"split": split}}))
    r = CliRunner().invoke(cli, ["table", "ap", "--report", f"graspnet+mfcm={tmp_path / 'seen'}",
                                 "--report", f"graspnet+mfcm={tmp_path / 'novel'}", "--out", str(tmp_path / "ap")])
    assert r.exit_code == 0, r.output
    md = (tmp_path / "ap.md").read_text()
    assert "| graspnet+mfcm | 20.50 | n/a | 4.25 | 41.96 | 37.29 | 12.15 |" in md
    assert "contact-graspnet-crv (thesis only) | not run" in md
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "report.json").write_text("{}")
    from grasplab_core.errors import InputError
    from grasplab_evaluation.tables import ap_table

    with pytest.raises(InputError, match="not an `evaluation ap` report"):
        ap_table({"x": tmp_path / "bad"})
