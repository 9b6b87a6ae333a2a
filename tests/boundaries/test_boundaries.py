"""Package boundaries: the contract stays slim and CLIs start without heavy imports."""

import subprocess
import sys

import pytest

HEAVY = ["torch", "open3d", "pybullet", "coacd", "fcl", "trimesh", "dask", "h5py"]


@pytest.mark.parametrize("module", ["grasplab_core.store", "grasplab_core.grasps", "grasplab_core.gripper",
                                    "grasplab_datagen.cli", "grasplab_models.cli", "grasplab_evaluation.cli"])
def test_no_heavy_import_at_startup(module):
    code = f"import sys, {module}; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"{module} imports {out} at start-up"


def _lint_imports():
    import shutil
    from pathlib import Path

    exe = Path(sys.executable).with_name("lint-imports")
    return str(exe) if exe.exists() else shutil.which("lint-imports")


def test_import_contracts_hold():
    """import-linter: models/evaluation never import datagen nor each other; core imports none of the heavy
    stack, and dask / fcl only in the modules of its two extras, which no other core module imports; models by model (the PointNet++ ops import no model, Contact-GraspNet neither of the others); no
    import cycle in any package."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    r = subprocess.run([_lint_imports(), "--no-cache"], cwd=root, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "8 kept, 0 broken" in r.stdout


def test_the_no_cycles_contract_breaks_on_a_cycle_between_modules_of_a_subpackage(tmp_path):
    """The contract of the root pyproject.toml, applied to a package whose subpackage has a cycle made of
    imports inside functions (what the three cycles of issue 19 were): broken, naming the imports."""
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    contract = next(c for c in tomllib.loads((root / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
                    if c["type"] == "acyclic_siblings")
    assert sorted(contract["ancestors"]) == sorted(f"grasplab_{p}" for p in ("core", "datagen", "models", "evaluation"))
    pkg = tmp_path / "cyc" / "grasps"
    pkg.mkdir(parents=True)
    (tmp_path / "cyc" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "label.py").write_text("def f():\n    from cyc.grasps.register import g\n    return g\n")
    (pkg / "register.py").write_text("def g():\n    from cyc.grasps import label\n    return label\n")
    (tmp_path / "pyproject.toml").write_text(
        '[tool.importlinter]\nroot_packages = ["cyc"]\n\n[[tool.importlinter.contracts]]\n'
        f'name = "{contract["name"]}"\ntype = "acyclic_siblings"\nancestors = ["cyc"]\n')
    r = subprocess.run([_lint_imports(), "--no-cache", "pyproject.toml"], cwd=tmp_path, capture_output=True,
                       text=True, env={"PYTHONPATH": str(tmp_path), "PATH": ""})
    assert r.returncode == 1, r.stdout + r.stderr
    assert "0 kept, 1 broken" in r.stdout and "No cycles are allowed in cyc.grasps" in r.stdout, r.stdout


def test_the_extras_contracts_break_when_a_core_module_imports_an_extra_module_or_its_dependency(tmp_path):
    """The slim-core and the two extras contracts of the root pyproject.toml, applied to a stand-in of the four
    packages whose core store imports grasplab_core.parallel inside a function and whose collision module imports
    dask: the parallel extra's contract is broken, naming both imports (the former ignored imports let the first
    pass); datagen importing grasplab_core.parallel is allowed."""
    import json
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    config = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["importlinter"]
    contracts = [c for c in config["contracts"] if c["type"] == "protected" or c["name"] == "the core contract stays slim"]
    assert len(contracts) == 3 and not any("ignored_imports" in c for c in contracts)
    section = "[tool.importlinter]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in config.items() if k != "contracts")
    for c in contracts:
        section += "\n[[tool.importlinter.contracts]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in c.items())
    for pkg in ("grasplab_core", "grasplab_datagen", "grasplab_models", "grasplab_evaluation"):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    core = tmp_path / "grasplab_core"
    (core / "parallel.py").write_text("def run():\n    import threadpoolctl\n    import tqdm\n"
                                      "    from dask.distributed import Client\n    return Client, tqdm, threadpoolctl\n")
    (core / "collision.py").write_text("def bvh():\n    import fcl\n    import dask\n    return fcl, dask\n")
    (core / "store.py").write_text("def f():\n    from grasplab_core import parallel\n    return parallel\n")
    (tmp_path / "grasplab_datagen" / "build.py").write_text("from grasplab_core.parallel import run\n")
    (tmp_path / "pyproject.toml").write_text(section)
    r = subprocess.run([_lint_imports(), "--no-cache", "pyproject.toml"], cwd=tmp_path, capture_output=True,
                       text=True, env={"PYTHONPATH": str(tmp_path), "PATH": ""})
    assert r.returncode == 1, r.stdout + r.stderr
    assert "2 kept, 1 broken" in r.stdout, r.stdout
    assert "core's parallel extra" in r.stdout and "BROKEN" in r.stdout
    assert "grasplab_core.store -> grasplab_core.parallel" in r.stdout, r.stdout
    assert "grasplab_core.collision -> dask" in r.stdout, r.stdout
    assert "grasplab_datagen" not in r.stdout.split("Broken contracts")[-1], r.stdout


def test_models_and_evaluation_info_open_stores_through_the_schema_and_refuse_another_version(tmp_path):
    import json
    import shutil

    from click.testing import CliRunner
    from grasplab_core.testing import make_tiny_store
    from grasplab_evaluation.cli import cli as ecli
    from grasplab_models.cli import cli as mcli

    p = make_tiny_store(tmp_path / "v.zarr", "views")
    future = tmp_path / "future.zarr"
    shutil.copytree(p, future)
    meta = json.loads((future / "zarr.json").read_text())
    meta["attributes"]["grasplab"]["schema_version"] = "99.0"  # a store written by a later schema
    (future / "zarr.json").write_text(json.dumps(meta))
    for c in (mcli, ecli):
        r = CliRunner().invoke(c, ["info", str(p)])
        assert r.exit_code == 0 and '"views": 3' in r.output and '"kind": "views"' in r.output
        r = CliRunner().invoke(c, ["info", str(future)])
        assert r.exit_code != 0 and "schema" in str(r.exception) and "99.0" in str(r.exception)
