"""DistributedDataParallel training with torchrun: 2 CPU processes, gloo backend."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from grasplab_core.testing import make_tiny_store

WORKER = Path(__file__).with_name("ddp_worker.py")


def _torchrun(model: str, data: Path, out: Path, nproc: int = 2) -> subprocess.CompletedProcess:
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(WORKER.parent)}
    return subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc-per-node={nproc}",
                           str(WORKER), model, str(data), str(out)], env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.parametrize("model", ["collision", "contact"])
def test_two_cpu_processes_train_one_model(tmp_path, model):
    from grasplab_models import distributed as dist
    from grasplab_models.checkpoints import read_checkpoint

    data = make_tiny_store(tmp_path / "v.zarr", "views", n=6, seed=2, dims={"N": 64})
    out = tmp_path / "run"
    r = _torchrun(model, data, out)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    ranks = [json.loads((out / f"rank{i}.json").read_text()) for i in range(2)]
    # each rank trained on its own half of every batch; the averaged gradients keep them identical
    assert ranks[0]["param_digest"] == ranks[1]["param_digest"]
    # rank 0 alone wrote the run: one log line per logged step, a checkpoint of the shared model
    assert len((out / "log.jsonl").read_text().splitlines()) == (3 if model == "collision" else 2)
    assert json.loads((out / "config.json").read_text())["processes"] == 2
    st = read_checkpoint(out)
    if model == "collision":
        from grasplab_models.collision.net import CollisionNetConfig, build_model

        m = build_model(CollisionNetConfig.from_dict(st["config"]))
    else:
        from grasplab_models.contact.net import ContactGraspNet, ContactNetConfig

        m = ContactGraspNet(ContactNetConfig.from_dict(st["config"]))
    m.load_state_dict(st["model"])
    assert dist.param_digest(m) == ranks[0]["param_digest"]


def test_a_batch_that_does_not_split_is_refused():
    from grasplab_core.errors import InputError
    from grasplab_models.distributed import DistContext

    ctx = DistContext(rank=1, world=4)
    assert ctx.rank_slice(12) == slice(3, 6)
    with pytest.raises(InputError, match="does not split over 4 processes"):
        ctx.check_batch(6)
    assert torch.device("cpu") == ctx.device
