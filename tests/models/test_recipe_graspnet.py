"""The collision recipe's stages 2-3 (pipelines/collision_predictions.sh, what reproduce_collision.sh runs with
GRASPNET_ROOT=...) on a GraspNet-1Billion-layout root, as a subprocess chain of the installed CLIs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from grasplab_core.version import SCHEMA_VERSION

ROOT = Path(__file__).resolve().parents[2]


def _runs(d: Path) -> dict[str, Path]:
    from grasplab_models.checkpoints import save_checkpoint
    from grasplab_models.collision.net import PRESETS as COL
    from grasplab_models.collision.net import build_model
    from grasplab_models.contact.net import PRESETS as CON
    from grasplab_models.contact.net import ContactGraspNet

    torch.manual_seed(0)
    contact = replace(CON["cpu-small"], name="tiny", points=256, npoints=(64, 16, 8),
                      nsamples=((8, 8, 8), (8, 8, 8), (4, 4, 4)), mlps=(((8, 16),) * 3, ((16, 16),) * 3, ((16, 32),) * 3),
                      global_mlp=(32, 32), fp=((32, 32), (32, 32), (32, 32)), head_channels=16, topk=16, batch=2)
    out = {}
    for name, cfg, model, kind in (("contact", contact, ContactGraspNet(contact), "contact-graspnet"),
                                   ("cpu-small-fast", COL["cpu-small-fast"], build_model(COL["cpu-small-fast"]), None)):
        run = d / name
        run.mkdir(parents=True)
        state = {"model": model.state_dict(), "step": 0, "config": cfg.to_dict(), "schema_version": SCHEMA_VERSION,
                 "preset": cfg.name, **({"model_type": kind} if kind else {})}
        save_checkpoint(state, run / "checkpoint.pt")
        (run / "config.json").write_text(json.dumps({"preset": cfg.name, "steps": 2}))
        (run / "metrics.json").write_text(json.dumps({"preset": cfg.name, "steps": 2, "train_samples": 50}))
        out[name] = run
    return out


@pytest.mark.slow
def test_the_collision_recipe_runs_its_stages_2_and_3_on_a_graspnet_layout_root(graspnet_layout, tmp_path):
    runs = _runs(tmp_path / "runs")
    out = tmp_path / "out"
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "OUT": str(out), "BIN": str(bin_dir), "CONTACT_RUN": str(runs["contact"]),
           "FRAMES": f"--graspnet-root {graspnet_layout} --camera realsense --split test",
           "CLASSIFIERS": f"cpu-small-fast={runs['cpu-small-fast']}", "REFINER": f"cpu-small-fast={runs['cpu-small-fast']}",
           "EXTRA_REFINE": f"greedy={runs['cpu-small-fast']}:greedy:0.1:0.5", "PRED_GRASPS": "30", "TRIES": "10",
           "REFINE_SCENES": "--scene 100 --scene 114", "PROFILE": "test"}
    r = subprocess.run(["bash", str(ROOT / "pipelines" / "collision_predictions.sh")], cwd=ROOT, env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    dumps = sorted(p.relative_to(out / "predictions").as_posix() for p in (out / "predictions").rglob("*.npy"))
    assert dumps == ["scene_0100/realsense/0000.npy", "scene_0100/realsense/0001.npy"]
    lab = np.load(out / "labels.npz")
    assert len(lab["row"]) == sum(len(np.load(out / "predictions" / d)) for d in dumps) > 0
    for name in ("cpu-small-fast", "mfcm", "occlusion-aware"):
        np.testing.assert_array_equal(np.load(out / "scores" / f"{name}.npz")["row"], lab["row"])
    md = (out / "table_collision.md").read_text()
    for head in ("## Table 5.8", "## Fig. 5.5", "## Table 5.9", "### Table 5.9, other settings"):
        assert head in md, head
    assert "GraspNet-1Billion test (realsense)" in md and "| greedy |" in md
    data = json.loads((out / "table_collision.json").read_text())
    assert data["table_5_9"]["proposals_from"] == "predictions" and data["predictions"]["scenes"] == 1
    assert set(data["table_5_8"]) >= {"mfcm", "occlusion-aware", "cpu-small-fast", "cpu-small-fast @ 0.046"}
