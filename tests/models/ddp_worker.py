"""Run by ``torchrun`` in tests/models/test_ddp.py: train a tiny model, write this rank's result."""

from __future__ import annotations

import json
import os
import sys
from dataclasses import replace

from grasplab_models.collision.net import PRESETS as COL
from grasplab_models.collision.net import SALayer
from grasplab_models.contact.net import PRESETS as CGN

COL_TINY = replace(COL["cpu-small"], name="tiny", scene_points=64, gripper_points=32, layers=(
    SALayer(16, (0.2, 0.4), (8, 8), ((8, 16), (8, 16))),), global_mlp=(32, 32), fc=(16,), dropout=0.0, batch=8, lr=5e-3)
CGN_TINY = replace(CGN["cpu-small"], name="tiny", points=64, npoints=(32, 16, 8),
                   nsamples=((8, 8, 8), (8, 8, 8), (4, 4, 4)),
                   mlps=(((8, 16),) * 3, ((16, 16),) * 3, ((16, 32),) * 3), global_mlp=(32, 32),
                   fp=((32, 32), (32, 32), (32, 32)), topk=16, batch=2, lr=5e-3)

if __name__ == "__main__":
    model, data, out = sys.argv[1:4]
    if model == "collision":
        from grasplab_models.collision.train import train

        r = train(data, out, preset=COL_TINY, steps=6, log_every=2, progress=False, max_test=20)
    else:
        from grasplab_models.contact.train import train_contact

        r = train_contact(data, out, preset=CGN_TINY, steps=4, log_every=2, progress=False)
    with open(os.path.join(out, f"rank{os.environ['RANK']}.json"), "w") as f:
        json.dump({k: r[k] for k in ("param_digest", "train_seconds_this_run")}, f)
