"""Run by ``torchrun`` in tests/models/test_ddp.py: train a tiny model, write this rank's result."""

from __future__ import annotations

import json
import os
import sys

from tiny_presets import COLLISION_TINY, CONTACT_TINY

COL_TINY, CGN_TINY = COLLISION_TINY, CONTACT_TINY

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
