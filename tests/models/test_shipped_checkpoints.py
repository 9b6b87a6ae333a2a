"""The checkpoints the demo ships (checkpoints/): they load safely, say how they were made, and the recipe remakes them.

How a shipped checkpoint is tied to its recipe (checkpoints/README.md):

* cheap: the file loads with ``weights_only=True``, carries complete provenance (recipe, command,
  seed, steps, CPU seconds, commit, the training data's digest), its weights hash to the recorded
  digest, its configuration is its shipped preset's (``cpu``; ``cpu-small-fast`` for the collision
  model); and each preset's training loop is bit for bit a function of the data and the seed (two
  runs of a few steps on a small store agree in every weight, another seed does not), and a run
  stopped after N steps holds the first N steps of the longer run;
* slow (``-m slow``, about 20 CPU-minutes): the recipe's data stage run again from scratch gives each
  file's recorded data digest (the training views for the grasp generators, the COL views for the
  collision model), and its first ``check_step`` optimiser steps give the recorded weights at that
  step bit for bit. The rest of the run is the same deterministic loop for more steps. A
  change to datagen or core since the recorded commit that changes the data fails it, naming the
  changed files: the checkpoints are then to be retrained (``make train-cpu SHIP=checkpoints``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
from dataclasses import replace
from pathlib import Path

import pytest
import torch
from grasplab_core.errors import InputError

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "checkpoints").glob("*.pt"))
REQUIRED = ("recipe", "train_command", "model_type", "preset", "seed", "steps", "cpu_seconds", "commit", "torch",
            "data_digest", "weights_sha256", "check_step", "check_sha256")


def _ship():
    spec = importlib.util.spec_from_file_location("ship_checkpoint", ROOT / "scripts" / "ship_checkpoint.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _preset(model_type: str):
    if model_type == "contact-graspnet":
        from grasplab_models.contact.net import PRESETS
    elif model_type == "graspnet":
        from grasplab_models.graspnet.net import PRESETS
    else:
        from grasplab_models.collision.net import PRESETS

        return PRESETS["cpu-small-fast"]
    return PRESETS["cpu"]


def _train_fn(model_type: str):
    if model_type == "contact-graspnet":
        from grasplab_models.contact.train import train_contact

        return train_contact
    if model_type == "graspnet":
        from grasplab_models.graspnet.train import train_graspnet

        return train_graspnet
    from grasplab_models.collision.train import train

    return train


def test_the_demo_ships_a_contact_graspnet_a_graspnet_and_a_collision_graspnet_checkpoint():
    assert {p.name for p in SHIPPED} == {"contact-cpu.pt", "graspnet-cpu.pt", "collision-cpu.pt"}


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_a_shipped_checkpoint_loads_weights_only_with_complete_provenance_and_its_recorded_weights(path):
    state = torch.load(path, weights_only=True, map_location="cpu")
    prov = json.loads(state["provenance_json"])
    assert prov == json.loads(path.with_suffix(".json").read_text())
    missing = [k for k in REQUIRED if prov.get(k) in (None, "")]
    assert not missing, missing
    assert _ship().weights_digest(state["model"]) == prov["weights_sha256"]
    assert int(state["step"]) == prov["steps"] and prov["check_step"] < prov["steps"]
    preset = _preset(prov["model_type"])  # a field added since, at its default, is the same preset
    assert type(preset).from_dict(json.loads(state["config_json"])) == preset
    assert "optimizer" not in state and path.stat().st_size < 5e6


@pytest.mark.parametrize("model", ["contact-graspnet", "graspnet", "collision-graspnet"])
def test_shipped_preset_training_is_bit_exact_stops_where_told_and_refuses_a_shorter_rerun(model, built, tmp_path):
    """Two runs of the shipped preset (on fewer points) agree in every weight, another seed does not;
    a run of a 4-step schedule stopped after 2 steps (what the slow test retrains) has the weights
    of the first 2 steps of the 4-step run, which then resumes to the full run's weights; and the
    finished 4-step folder refuses a 2-step run (which would train nothing under a 2-step config)."""
    from grasplab_models.checkpoints import read_checkpoint

    train = _train_fn(model)
    small = {"points": 1024} if model != "collision-graspnet" else {"scene_points": 1024, "batch": 8}
    cpu = replace(_preset(model), **small)  # the shipped preset's loop on fewer points (a quicker test)
    data = built("views_col_refine")
    digest = _ship().weights_digest
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        got = []
        for name, seed in (("a", 0), ("b", 0), ("c", 1)):
            train(data, tmp_path / name, preset=cpu, steps=2, seed=seed, progress=False, snapshot_every=1)
            got.append(digest(read_checkpoint(tmp_path / name)["model"]))
        train(data, tmp_path / "long", preset=cpu, steps=4, seed=0, progress=False, snapshot_every=2)
        train(data, tmp_path / "stopped", preset=cpu, steps=4, seed=0, progress=False, stop_after=2)
        stopped = read_checkpoint(tmp_path / "stopped")
        first = digest(stopped["model"])
        train(data, tmp_path / "stopped", preset=cpu, steps=4, seed=0, progress=False)
    finally:
        torch.set_num_threads(threads)
    assert got[0] == got[1]
    assert got[2] != got[0]
    assert int(stopped["step"]) == 2
    assert first == digest(read_checkpoint(tmp_path / "long" / "snapshots" / "step_000002.pt")["model"])
    assert digest(read_checkpoint(tmp_path / "stopped")["model"]) == digest(read_checkpoint(tmp_path / "long")["model"])
    config = (tmp_path / "long" / "config.json").read_text()
    with pytest.raises(InputError, match="holds a run at step 4, past --steps 2"):
        train(data, tmp_path / "long", preset=cpu, steps=2, seed=0, progress=False)
    assert (tmp_path / "long" / "config.json").read_text() == config


def _run(cmd: list[str], env: dict[str, str]) -> None:
    """Run a recipe command; on failure, fail with its last lines of output (not a bare exit status)."""
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if r.returncode:
        tail = "\n".join((r.stdout + r.stderr).splitlines()[-15:])
        pytest.fail(f"{' '.join(cmd[:2])} ... exited {r.returncode}:\n{tail}")


@pytest.mark.slow
def test_the_recipe_remakes_the_shipped_data_and_first_steps_bit_for_bit(tmp_path):
    from grasplab_core.store import data_digest
    from grasplab_models.checkpoints import read_checkpoint

    provs = {p.stem: json.loads(p.with_suffix(".json").read_text()) for p in SHIPPED}
    calls = {tuple(prov["recipe"].split()[2:6]) for prov in provs.values()}
    assert len(calls) == 1, f"the shipped files name different recipe calls: {calls}"
    scenes, steps, gn_steps, seed = calls.pop()
    env = {**os.environ, "STAGES": "data", "OMP_NUM_THREADS": "1"}
    settings: dict[str, str] = {}  # the recipe's settings given as variables, e.g. (GRASPS=512 COL_SCENES=160)
    for name, prov in provs.items():
        for key, value in re.findall(r"\b([A-Z_]+)=(\d+)", prov["recipe"]):
            assert settings.setdefault(key, value) == value, (
                f"checkpoints/{name}.pt's recipe sets {key}={value}, another file's {settings[key]}")
    env.update(settings)
    _run(["bash", "pipelines/train_cpu.sh", str(tmp_path), scenes, steps, gn_steps, seed], env)
    stores = {"contact-graspnet": "train-views.zarr", "graspnet": "train-views.zarr", "collision-graspnet": "col-views.zarr"}
    for name, prov in provs.items():
        if data_digest(tmp_path / "cpu" / stores[prov["model_type"]]) != prov["data_digest"]:
            changed = subprocess.run(["git", "diff", "--stat", prov["commit"], "HEAD", "--", "packages/core/src",
                                      "packages/datagen/src", "pipelines"],
                                     cwd=ROOT, capture_output=True, text=True).stdout.strip()
            pytest.fail(f"the recipe no longer remakes the data of checkpoints/{name}.pt; refresh the files with "
                        f"`make train-cpu SHIP=checkpoints`. Data code changed since {prov['commit'][:9]}:\n{changed}\n"
                        "(with no data code changed, the CPU: physics labels differ between CPUs with and without "
                        "AVX-512, checkpoints/README.md)")
    for name, prov in provs.items():
        run = tmp_path / name
        _run([str(ROOT / ".venv/bin/models"), "train", "--model", prov["model_type"], "--preset", prov["preset"],
              "--data", str(tmp_path / "cpu" / stores[prov["model_type"]]), "--out", str(run),
              "--steps", str(prov["steps"]), "--stop-after", str(prov["check_step"]), "--seed", str(prov["seed"])], env)
        assert _ship().weights_digest(read_checkpoint(run)["model"]) == prov["check_sha256"], name
