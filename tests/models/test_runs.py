"""Run folders of the grasp generators: CPU-time bookkeeping over resumes and learning-curve snapshots."""

from __future__ import annotations

import json

import pytest


@pytest.mark.parametrize("model", ["contact-graspnet", "graspnet"])
def test_snapshots_and_cpu_seconds_survive_a_resume(tmp_path, model):
    import torch
    from grasplab_core.testing import make_tiny_store
    from grasplab_models.checkpoints import read_checkpoint

    data = make_tiny_store(tmp_path / "v.zarr", "views", n=4, seed=2, dims={"N": 64})
    out = tmp_path / "run"
    if model == "contact-graspnet":
        from grasplab_models.contact.train import train_contact as train
        from test_contact import TINY as cfg
    else:
        from dataclasses import replace

        from grasplab_models.graspnet.net import PRESETS
        from grasplab_models.graspnet.train import train_graspnet as train

        cfg = replace(PRESETS["cpu-small"], name="tiny", points=64, sa_npoints=(32, 16, 8, 4), crop_nsample=8)
    torch.manual_seed(0)
    train(data, out, cfg, steps=4, log_every=3, snapshot_every=2, progress=False)
    rows = [json.loads(x) for x in (out / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [2, 3, 4]  # logged at snapshots, every 3 and at the end
    assert sorted(p.name for p in (out / "snapshots").iterdir()) == ["step_000002.pt", "step_000004.pt"]
    assert read_checkpoint(out / "snapshots" / "step_000002.pt")["step"] == 2
    cpu = [r["cpu_seconds"] for r in rows]
    assert 0 < cpu[0] < cpu[1] < cpu[2]
    train(data, out, cfg, steps=6, log_every=3, snapshot_every=2, progress=False)  # resume
    rows = [json.loads(x) for x in (out / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [2, 3, 4, 6]
    assert rows[-1]["cpu_seconds"] > cpu[2]  # counted on from the first run's total
    assert json.loads((out / "metrics.json").read_text())["cpu_seconds"] >= rows[-1]["cpu_seconds"]
