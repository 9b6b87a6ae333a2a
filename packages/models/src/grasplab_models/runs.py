"""What every training run shares: presets, the held-out split, logging, checkpoints, the end of a run.

A run folder holds ``config.json``, ``checkpoint.pt`` (model, optimiser, step, config, schema
version; written atomically), ``log.jsonl``, ``curves.png`` and ``metrics.json``. Under
``torchrun`` only rank 0 writes (see :mod:`grasplab_models.distributed`).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
from grasplab_core.errors import InputError, OptionError
from grasplab_core.version import SCHEMA_VERSION

from grasplab_models import distributed as dist
from grasplab_models.checkpoints import read_checkpoint, save_checkpoint

C = TypeVar("C")


def resolve_preset(preset: Any, presets: dict[str, Any], cls: type, model: str) -> tuple[Any, str]:
    """``(config, name)`` from a preset name or a config object.

    Raises:
        OptionError: an unknown preset name, with the closest one and the model's presets.
    """
    if isinstance(preset, cls):
        return preset, preset.name
    try:
        return presets[preset], preset
    except KeyError as e:  # a registry's UnknownPreset: the closest name and the list
        raise OptionError(f"--preset {preset}: {e}") from None


def held_out(scene_index: np.ndarray, test_fraction: float = 0.1) -> np.ndarray:
    """(n,) bool: rows whose scene is among the last ``test_fraction`` of the scenes (none with one scene)."""
    scenes = np.unique(scene_index)
    n_test = max(1, int(round(test_fraction * len(scenes)))) if len(scenes) > 1 else 0
    return np.isin(scene_index, scenes[len(scenes) - n_test:])


def split_views(scene_index: np.ndarray, test_fraction: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Train and test row indices, split by scene with :func:`held_out`."""
    test = held_out(scene_index, test_fraction)
    return np.flatnonzero(~test), np.flatnonzero(test)


def resume(model: torch.nn.Module, ckpt: Path) -> tuple[dict | None, int]:
    """Load a run's checkpoint into ``model`` when there is one: ``(state or None, step)``.

    Raises:
        InputError: the checkpoint is unreadable or unsafe (:func:`read_checkpoint`), or holds
            another model's weights (the run folder belongs to another run).
    """
    if not ckpt.exists():
        return None, 0
    state = read_checkpoint(ckpt)
    try:
        model.load_state_dict(state["model"])
        step = int(state["step"])
    except (RuntimeError, KeyError, TypeError, ValueError) as e:
        raise InputError(f"{ckpt}: a {state['model_type']} checkpoint whose weights do not fit this model "
                         f"({type(e).__name__}); this run folder belongs to another run: use another --out") from None
    return state, step


def refuse_past(out: Path, steps: int) -> None:
    """Refuse a run folder whose checkpoint is already past ``steps`` (before anything is written there).

    Resuming it would train nothing and leave the longer run's weights under a shorter run's
    ``config.json``: a later ship or prediction would take them for a ``steps``-step run.

    Raises:
        InputError: the folder's checkpoint holds more steps than asked for.
    """
    ckpt = Path(out) / "checkpoint.pt"
    if ckpt.exists():
        done = int(read_checkpoint(ckpt).get("step", 0))
        if done > steps:
            raise InputError(f"--out {out}: holds a run at step {done}, past --steps {steps}; use another --out "
                             f"(or --steps {done} or more to go on with it)")


def start(model: torch.nn.Module, out: Path, ctx: dist.DistContext,
          lr: float) -> tuple[torch.nn.Module, torch.nn.Module, torch.optim.Optimizer, int]:
    """Resume ``model`` from ``out/checkpoint.pt`` when there is one, wrap it for this process
    group and make its Adam optimizer (state restored on resume).

    Returns:
        ``(net, model, optimizer, step)``: ``net`` is what trains (DDP when distributed), ``model``
        what checkpoints store (SyncBatchNorm conversion makes a new module), ``step`` where to go on.
    """
    state, step = resume(model, out / "checkpoint.pt")
    net = dist.wrap(model, ctx)
    model = dist.unwrap(net)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    if state is not None:
        opt.load_state_dict(state["optimizer"])
    return net, model, opt, step


def step_rng(seed: int, step: int, ctx: dist.DistContext) -> np.random.Generator:
    """The numpy generator of one training step (the same on every rank, so ranks agree on the
    global batch), after seeding torch per step and rank (dropout: a resumed run goes on
    identically, and ranks draw their own masks)."""
    torch.manual_seed(seed * 1_000_003 + step + 7919 * ctx.rank)
    return np.random.default_rng(np.random.SeedSequence([seed, step]))


def log_step(ctx: dist.DistContext, out: Path, row: dict[str, Any], model: torch.nn.Module,
             opt: torch.optim.Optimizer, cfg: Any, preset: str, model_type: str | None,
             snapshot_every: int = 0) -> None:
    """Rank 0 appends ``row`` to ``log.jsonl`` and writes the checkpoint; every ``snapshot_every``
    steps also a copy as ``snapshots/step_%06d.pt`` (learning curves evaluate them)."""
    if not ctx.is_main:
        return
    with open(out / "log.jsonl", "a") as f:
        f.write(json.dumps(row) + "\n")
    state = {"model": model.state_dict(), "optimizer": opt.state_dict(), "step": row["step"],
             "config": cfg.to_dict(), "schema_version": SCHEMA_VERSION, "preset": preset,
             "model_type": model_type or "collision-graspnet"}
    save_checkpoint(state, out / "checkpoint.pt")
    if snapshot_every and row["step"] % snapshot_every == 0:
        (out / "snapshots").mkdir(exist_ok=True)
        save_checkpoint(state, out / "snapshots" / f"step_{row['step']:06d}.pt")


def should_log(step: int, steps: int, log_every: int, snapshot_every: int = 0) -> bool:
    """Whether step ``step`` (after the update) is logged and checkpointed."""
    return step % log_every == 0 or step == steps or bool(snapshot_every and step % snapshot_every == 0)


class CpuClock:
    """The training process' CPU seconds (``time.process_time``: every thread of this process),
    carried over a resume from the last ``cpu_seconds`` of the run's ``log.jsonl``."""

    def __init__(self, out: Path) -> None:
        self.before = 0.0
        log = out / "log.jsonl"
        if log.exists():
            for line in log.read_text().splitlines():
                try:
                    self.before = float(json.loads(line).get("cpu_seconds", self.before))
                except (ValueError, AttributeError):
                    continue
        self.t0 = time.process_time()

    def __call__(self) -> float:
        return self.before + time.process_time() - self.t0


def finish(ctx: dist.DistContext, model: torch.nn.Module, out: Path, t0: float, metrics: dict[str, Any],
           evaluate: Any, title: str) -> dict[str, Any]:
    """End a run: non-zero ranks return their digest; rank 0 evaluates and writes metrics and curves."""
    train_s = time.perf_counter() - t0
    dist.barrier(ctx)
    if not ctx.is_main:
        dist.teardown(ctx)
        return {"rank": ctx.rank, "train_seconds_this_run": train_s, "param_digest": dist.param_digest(model)}
    model = model.cpu()
    metrics = {**metrics, "train_seconds_this_run": train_s, "processes": ctx.world,
               "param_digest": dist.param_digest(model), **evaluate(model)}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    plot_curves(out / "log.jsonl", out / "curves.png", title)
    dist.teardown(ctx)
    return metrics


def plot_curves(log_path: Path, png: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not log_path.exists():
        return
    rows = [json.loads(x) for x in log_path.read_text().splitlines() if x.strip()]
    if not rows:
        return
    s = [r["step"] for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    ax[0].plot(s, [r["loss"] for r in rows])
    ax[0].set_title("BCE loss")
    ax[1].plot(s, [r["accuracy"] for r in rows])
    ax[1].set_title("batch accuracy")
    for a in ax:
        a.set_xlabel("step")
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)
