"""Core's optional extras: a module of an extra imports nothing of it until called, and a missing extra is one
error line that names the ``pip install`` adding it (the CLIs print a GrasplabError as one ``error:`` line)."""

import subprocess
import sys

import numpy as np
import pytest
from grasplab_core.errors import GrasplabError, MissingExtraError


def _square(x: int) -> int:
    return x * x


@pytest.mark.parametrize("missing", ["tqdm", "threadpoolctl", "dask.distributed"])
def test_the_task_runner_without_its_extra_raises_one_line_naming_grasplab_core_parallel(monkeypatch, missing):
    from grasplab_core.parallel import map_tasks

    monkeypatch.setitem(sys.modules, missing, None)  # `import missing` now raises ImportError
    with pytest.raises(MissingExtraError) as e:
        map_tasks(_square, [1, 2], workers=1 if missing != "dask.distributed" else 2, progress=False)
    msg = str(e.value)
    assert isinstance(e.value, GrasplabError) and "\n" not in msg
    assert msg == f"grasplab_core.parallel needs {missing}, which is not installed: pip install 'grasplab-core[parallel]'"
    assert e.value.__cause__ is None and e.value.__suppress_context__


def test_the_mesh_bvh_without_python_fcl_raises_one_line_naming_grasplab_core_collision(monkeypatch):
    from grasplab_core.collision import bvh_model

    monkeypatch.setitem(sys.modules, "fcl", None)
    with pytest.raises(MissingExtraError, match=r"^grasplab_core\.collision needs fcl, which is not installed: "
                                                r"pip install 'grasplab-core\[collision\]'$"):
        bvh_model(np.zeros((3, 3)), np.array([[0, 1, 2]]))


def test_importing_the_modules_of_the_extras_imports_none_of_their_dependencies():
    code = ("import sys, grasplab_core.parallel, grasplab_core.collision; "
            "print(','.join(m for m in ('dask', 'distributed', 'tqdm', 'threadpoolctl', 'fcl') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""
