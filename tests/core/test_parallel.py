"""grasplab_core.parallel: the one task runner (serial, or a local Dask cluster), results in item order."""

import time

import pytest


def _slow_square(x: int) -> int:
    time.sleep(0.2 if x == 0 else 0.0)  # the first item finishes last on a pool
    return x * x


def _blas_threads(_: int) -> int:
    from threadpoolctl import threadpool_info

    return max((p["num_threads"] for p in threadpool_info() if p.get("user_api") == "blas"), default=1)


def test_serial_tasks_keep_the_item_order_and_run_with_one_blas_thread():
    pytest.importorskip("dask.distributed")
    from grasplab_core.parallel import map_tasks, run_tasks

    assert map_tasks(_slow_square, [3, 1, 2], progress=False) == [9, 1, 4]
    assert list(run_tasks(_slow_square, [2, 0], progress=False)) == [4, 0]
    assert map_tasks(_blas_threads, [0, 1], progress=False) == [1, 1]


def test_a_local_cluster_returns_the_results_in_item_order():
    pytest.importorskip("dask.distributed")
    from grasplab_core.parallel import map_tasks

    assert map_tasks(_slow_square, list(range(6)), workers=2, progress=False) == [x * x for x in range(6)]
