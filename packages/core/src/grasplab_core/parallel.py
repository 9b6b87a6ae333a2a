"""Run independent tasks serially, on a local Dask cluster, or on an existing one; with progress: the one
parallel helper of every package (``grasplab-core[parallel]``: dask.distributed, tqdm, threadpoolctl, imported
only when called).

:func:`run_tasks` yields results as tasks finish (in completion order; callers write each result
atomically, so an interrupted run resumes by skipping finished items); :func:`map_tasks` returns them in
the order of the items.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from grasplab_core.errors import missing_extra

T = TypeVar("T")
R = TypeVar("R")
EXTRA = "parallel"  # this module is core's [parallel] extra (tests/boundaries/test_dependencies.py)


def run_tasks(fn: Callable[[T], R], items: Sequence[T], workers: int = 1, scheduler: str | None = None,
              desc: str = "tasks", progress: bool = True) -> Iterator[R]:
    """Apply ``fn`` to every item and yield the results as they complete.

    Args:
        fn: a picklable top-level function.
        items: its arguments.
        workers: processes of a local Dask cluster; 1 runs in this process, with BLAS/OpenMP
            pools limited to one thread as in a Dask worker (a task is one core's work; idle
            BLAS threads only spin).
        scheduler: address of an existing Dask scheduler (``tcp://host:8786``); overrides ``workers``.
        desc: progress-bar label.
        progress: show a progress bar.

    Raises:
        MissingExtraError: dask.distributed, tqdm or threadpoolctl is not installed (``grasplab-core[parallel]``).
    """
    try:
        from tqdm import tqdm
    except ImportError as e:
        raise missing_extra(EXTRA, __name__, e) from None

    bar = tqdm(total=len(items), desc=desc, disable=not progress, unit="it", dynamic_ncols=True)
    try:
        if scheduler is None and workers <= 1:
            try:
                from threadpoolctl import threadpool_limits
            except ImportError as e:
                raise missing_extra(EXTRA, __name__, e) from None

            for it in items:
                with threadpool_limits(1):
                    r = fn(it)
                yield r
                bar.update()
            return
        try:
            from dask.distributed import Client, LocalCluster, as_completed
        except ImportError as e:
            raise missing_extra(EXTRA, __name__, e) from None

        cluster: Any = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
            client = Client(cluster)
        else:
            client = Client(scheduler)
        try:
            futures = client.map(fn, list(items), pure=False)
            for fut in as_completed(futures):
                yield fut.result()
                bar.update()
                fut.release()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    finally:
        bar.close()


def _indexed(args: tuple[Callable[[Any], Any], int, Any]) -> tuple[int, Any]:
    fn, i, item = args
    return i, fn(item)


def map_tasks(fn: Callable[[T], R], items: Sequence[T], workers: int = 1, scheduler: str | None = None,
              desc: str = "tasks", progress: bool = True) -> list[R]:
    """``[fn(x) for x in items]`` through :func:`run_tasks` (the same pools), in the order of ``items``."""
    out: list[Any] = [None] * len(items)
    for i, r in run_tasks(_indexed, [(fn, i, x) for i, x in enumerate(items)], workers, scheduler, desc, progress):
        out[i] = r
    return out
