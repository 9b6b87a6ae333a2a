"""Multi-process training with DistributedDataParallel, launched by ``torchrun``.

``torchrun --nproc-per-node 4 -m grasplab_models.cli train ...`` sets ``RANK``, ``WORLD_SIZE``,
``LOCAL_RANK`` and the rendezvous address; :func:`setup` reads them and joins the process group
(NCCL on CUDA, gloo on CPU). Without them it returns a single-process context and nothing
changes. The training loops use one rule for every world size: the *global* batch of a step is
drawn from ``(seed, step)`` exactly as in a single process and rank ``r`` trains on the ``r``-th
of ``world`` equal slices of it, so the thesis' batch sizes mean the same thing on 1 or 8
devices. Rank 0 alone writes logs, checkpoints and metrics.

BatchNorm statistics are per rank on CPU (``SyncBatchNorm`` needs CUDA); on CUDA the models are
converted to ``SyncBatchNorm``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from grasplab_core.errors import InputError


@dataclass(frozen=True)
class DistContext:
    """Where this process sits in a (possibly single-process) run.

    Attributes:
        rank: global rank (0 = writes outputs).
        world: number of processes.
        local_rank: rank on this machine (selects the CUDA device).
        device: the torch device this process computes on.
    """

    rank: int = 0
    world: int = 1
    local_rank: int = 0
    device: torch.device = torch.device("cpu")

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world > 1

    def rank_slice(self, batch: np.ndarray | int) -> slice:
        """This rank's part of a global batch of ``batch`` rows (equal parts; checked by :func:`setup`)."""
        n = batch if isinstance(batch, int) else len(batch)
        per = n // self.world
        return slice(self.rank * per, (self.rank + 1) * per)

    def check_batch(self, batch: int) -> None:
        """Refuse a global batch that does not split evenly over the processes."""
        if batch % self.world:
            raise InputError(f"batch {batch} does not split over {self.world} processes; "
                             f"use --nproc-per-node that divides it (or a preset with another batch)")


def setup(device: str | None = None) -> DistContext:
    """Join the process group that ``torchrun`` describes in the environment, if any.

    Args:
        device: 'cpu', 'cuda' or None (CUDA when available).
    """
    use_cuda = torch.cuda.is_available() if device is None else device.startswith("cuda")
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    local = int(os.environ.get("LOCAL_RANK", "0"))
    dev = torch.device(f"cuda:{local}" if use_cuda else "cpu")
    if use_cuda:
        torch.cuda.set_device(dev)
    if world > 1 and not torch.distributed.is_initialized():
        torch.distributed.init_process_group(backend="nccl" if use_cuda else "gloo")
    return DistContext(rank, world, local, dev)


def wrap(model: torch.nn.Module, ctx: DistContext) -> torch.nn.Module:
    """Move ``model`` to the context's device and wrap it in DDP when the run has several processes."""
    model = model.to(ctx.device)
    if not ctx.distributed:
        return model
    if ctx.device.type == "cuda":
        model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)
    from torch.nn.parallel import DistributedDataParallel

    return DistributedDataParallel(model, device_ids=[ctx.device.index] if ctx.device.type == "cuda" else None)


def unwrap(model: torch.nn.Module) -> torch.nn.Module:
    """The plain module inside a DDP wrapper (what checkpoints store)."""
    return model.module if hasattr(model, "module") else model


def barrier(ctx: DistContext) -> None:
    if ctx.distributed:
        torch.distributed.barrier()


def mean_scalar(value: float, ctx: DistContext) -> float:
    """The mean of a per-rank float over all ranks (for logging global losses)."""
    if not ctx.distributed:
        return value
    t = torch.tensor([value], dtype=torch.float64)
    if ctx.device.type == "cuda":
        t = t.to(ctx.device)
    torch.distributed.all_reduce(t)
    return float(t.item()) / ctx.world


def to_device(x: Any, device: torch.device) -> Any:
    """Move tensors inside nested tuples, lists and dicts to ``device``."""
    if isinstance(x, torch.Tensor):
        return x.to(device, non_blocking=True)
    if isinstance(x, dict):
        return {k: to_device(v, device) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return type(x)(to_device(v, device) for v in x)
    return x


def param_digest(model: torch.nn.Module) -> str:
    """SHA-256 of the trainable parameters (not buffers: BatchNorm statistics stay per rank on CPU).

    Equal on every rank of a DDP run, since all ranks apply the same averaged gradients.
    """
    import hashlib

    h = hashlib.sha256()
    for name, p in sorted(unwrap(model).named_parameters()):
        h.update(name.encode())
        h.update(p.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def teardown(ctx: DistContext) -> None:
    if ctx.distributed and torch.distributed.is_initialized():
        torch.distributed.destroy_process_group()
