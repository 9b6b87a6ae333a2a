"""Each package declares what it imports, and imports what it declares (its ``pyproject.toml``).

The shared development venv holds every package's dependencies, so a missing declaration works
there and fails for a user who installs one package alone. These tests read the sources' syntax
trees (every ``import`` and ``from ... import``, also inside functions, and the module names given to
``importlib.import_module`` / ``importlib.util.find_spec`` as string literals), drop the standard
library and the package itself, map import names to distribution names, and compare with the
declared ``dependencies`` and ``optional-dependencies`` (extras count as declared). ``make
test-isolated`` then installs models and evaluation alone beside core and runs their tests there.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ["core", "datagen", "models", "evaluation"]

# import name -> distribution name, where they differ (everything else: the import name, "_" -> "-")
DISTRIBUTION = {"PIL": "pillow", "fcl": "python-fcl", "mpl_toolkits": "matplotlib", "pybullet_data": "pybullet",
                "grasplab_core": "grasplab-core", "grasplab_datagen": "grasplab-datagen",
                "grasplab_models": "grasplab-models", "grasplab_evaluation": "grasplab-evaluation"}

def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirement_name(req: str) -> str:
    return _norm(re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", req).group(1))


def declared(package: str) -> dict[str, str]:
    """Distribution name -> where it is declared (``dependencies`` or ``extra <name>``)."""
    project = tomllib.loads((ROOT / "packages" / package / "pyproject.toml").read_text())["project"]
    out = {_requirement_name(r): "dependencies" for r in project.get("dependencies", [])}
    for extra, reqs in project.get("optional-dependencies", {}).items():
        for r in reqs:
            out.setdefault(_requirement_name(r), f"extra {extra}")
    return out


def _dynamic_import(node: ast.Call) -> str | None:
    """The module of ``importlib.import_module("x")`` / ``importlib.util.find_spec("x")`` / ``find_spec("x")``."""
    f = node.func
    name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
    if name in ("import_module", "find_spec") and node.args and isinstance(node.args[0], ast.Constant) \
            and isinstance(node.args[0].value, str) and not node.args[0].value.startswith("."):
        return node.args[0].value
    return None


def imported(package: str) -> dict[str, str]:
    """Top-level import name (not standard library) -> the first ``file:line`` importing it."""
    src = ROOT / "packages" / package / "src"
    out: dict[str, str] = {}
    for path in sorted(src.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module] if node.level == 0 and node.module else []
            elif isinstance(node, ast.Call):
                names = [m] if (m := _dynamic_import(node)) else []
            else:
                continue
            for n in names:
                top = n.split(".")[0]
                if top not in sys.stdlib_module_names and top != "__future__":
                    out.setdefault(top, f"{path.relative_to(ROOT)}:{node.lineno}")
    return out


def _self(package: str) -> str:
    return f"grasplab-{package}"


def test_the_scan_sees_imports_inside_functions_dynamic_imports_and_drops_the_standard_library(tmp_path,
                                                                                            monkeypatch):
    pkg = tmp_path / "packages" / "demo" / "src" / "demo"
    pkg.mkdir(parents=True)
    (pkg / "a.py").write_text("import os, json\nimport numpy as np\nfrom . import b\n"
                              "def f():\n    from PIL import Image\n    import scipy.spatial\n"
                              "    importlib.util.find_spec('pybullet_data')\n    importlib.import_module('.x', 'demo')\n")
    (tmp_path / "packages" / "demo" / "pyproject.toml").write_text(
        '[project]\nname = "demo"\ndependencies = ["numpy>=1", "SciPy_x>=2"]\n'
        '[project.optional-dependencies]\nimg = ["Pillow[extra]>=10; python_version>\'3\'"]\n')
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert set(imported("demo")) == {"numpy", "PIL", "scipy", "pybullet_data"}
    assert imported("demo")["PIL"].endswith("a.py:5")
    assert declared("demo") == {"numpy": "dependencies", "scipy-x": "dependencies", "pillow": "extra img"}


@pytest.mark.parametrize("package", PACKAGES)
def test_every_import_of_a_package_is_a_declared_dependency(package):
    have = declared(package)
    missing = {d: where for name, where in imported(package).items()
               if (d := _norm(DISTRIBUTION.get(name, name))) not in have and d != _self(package)}
    assert not missing, (f"packages/{package}/pyproject.toml does not declare what its sources import "
                         f"(distribution: first import): {missing}")


@pytest.mark.parametrize("package", PACKAGES)
def test_every_declared_dependency_of_a_package_is_imported(package):
    used = {_norm(DISTRIBUTION.get(name, name)) for name in imported(package)}
    unused = sorted(set(declared(package)) - used)
    assert not unused, f"packages/{package}/pyproject.toml declares dependencies its sources never import: {unused}"
