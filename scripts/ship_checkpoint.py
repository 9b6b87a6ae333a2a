"""A training run's model as a small checkpoint to ship, with how it was made (checkpoints/README.md).

Writes the run's ``checkpoint.pt`` without the optimiser state (a third of the size), plus a
``provenance_json`` entry (plain JSON text, so the file still loads with ``weights_only=True``) and
the same JSON beside it (``NAME.json``):

* ``recipe``: the command that made the data and the run (``pipelines/train_cpu.sh ...``), and
  ``train_command``: the ``models train`` line of the run (model, preset, steps, seed);
* ``seed``, ``steps``, ``cpu_seconds`` (the training process' CPU time, ``metrics.json``),
  ``commit`` (HEAD when training started, from ``trained_at.json``, and whether the tree was dirty), ``torch`` version, threads;
* ``data_digest``: the digest of the training store's data alone (``grasplab_core.store.data_digest``: the
  same for any run of the recipe that writes the same arrays) and ``data_content_digest``: that store's
  content digest (its header too: command, timings, paths);
* ``weights_sha256`` of the shipped weights and ``check_step`` / ``check_sha256``: the digest of
  the run's snapshot at an early step, which the reproduction test retrains bit for bit
  (``tests/models/test_shipped_checkpoints.py``).

Usage: python scripts/ship_checkpoint.py RUN OUT.pt --recipe TEXT --data TRAIN.zarr [--check-step N]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np


def weights_digest(state_dict: dict[str, Any]) -> str:
    """sha256 over a state dict: each entry's name, dtype, shape and bytes, in sorted name order."""
    h = hashlib.sha256()
    for k in sorted(state_dict):
        a = np.ascontiguousarray(state_dict[k].detach().cpu().numpy())
        h.update(f"{k}|{a.dtype}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _git(*args: str) -> str:
    r = subprocess.run(["git", *args], capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
    return r.stdout.strip()


def ship(run: Path, out: Path, recipe: str, data: str, check_step: int) -> dict[str, Any]:
    """Write the shipped checkpoint and its JSON twin; returns the provenance."""
    import torch
    from grasplab_core.reader import ViewReader
    from grasplab_core.store import data_digest
    from grasplab_models.checkpoints import read_checkpoint, save_checkpoint

    st = read_checkpoint(run)
    cfg = json.loads((run / "config.json").read_text())
    metrics = json.loads((run / "metrics.json").read_text())
    snap = run / "snapshots" / f"step_{check_step:06d}.pt"
    if not snap.exists():
        raise SystemExit(f"{snap}: no snapshot at the check step; train with --snapshot-every dividing {check_step}")
    at = run.parent / "trained_at.json"  # written by pipelines/train_cpu.sh before training
    trained = json.loads(at.read_text()) if at.exists() else {"commit": _git("rev-parse", "HEAD"),
                                                               "dirty": bool(_git("status", "--porcelain", "-uno"))}
    prov = {
        "recipe": recipe,
        "train_command": (f"models train --model {cfg['model']} --preset {cfg['preset']} --data TRAIN "
                          f"--steps {cfg['steps']} --seed {cfg['seed']} (OMP_NUM_THREADS=1)"),
        "model_type": st["model_type"], "preset": cfg["preset"], "seed": int(cfg["seed"]), "steps": int(st["step"]),
        "cpu_seconds": float(metrics.get("cpu_seconds", metrics.get("train", {}).get("cpu_seconds", float("nan")))),
        "commit": trained["commit"], "dirty": bool(trained["dirty"]),
        "torch": torch.__version__, "threads": torch.get_num_threads(),
        "data_digest": data_digest(data), "data_content_digest": ViewReader(data).store.header.get("content_digest"),
        "data_views": len(ViewReader(data)),
        "weights_sha256": weights_digest(st["model"]),
        "check_step": int(check_step), "check_sha256": weights_digest(read_checkpoint(snap)["model"]),
        "metrics": {k: v for k, v in metrics.items() if isinstance(v, (int, float, str))},
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint({"model": st["model"], "step": st["step"], "config": st["config"], "model_type": st["model_type"],
                     "preset": st.get("preset", cfg["preset"]), "schema_version": st.get("schema_version"),
                     "provenance_json": json.dumps(prov)}, out)
    out.with_suffix(".json").write_text(json.dumps(prov, indent=2) + "\n")
    return prov


def main(argv: list[str]) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--recipe", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--check-step", type=int, default=250)
    a = p.parse_args(argv)
    prov = ship(a.run, a.out, a.recipe, a.data, a.check_step)
    print(f"{a.out}: {prov['model_type']} {prov['preset']}, {prov['steps']} steps, {prov['cpu_seconds']:.0f} CPU-s, "
          f"{a.out.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main(sys.argv[1:])
