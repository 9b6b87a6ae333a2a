"""Each package declares what it imports, and imports what it declares (its ``pyproject.toml``).

The shared development venv holds every package's dependencies, so a missing declaration works
there and fails for a user who installs one package alone. These tests read the sources' syntax
trees (every ``import`` and ``from ... import``, also inside functions, and the module names given to
``importlib.import_module`` / ``importlib.util.find_spec`` as string literals), drop the standard
library and the package itself, map import names to distribution names, and compare with the
declared ``dependencies`` and ``optional-dependencies`` (extras count as declared). Core's extras
that are a module of core as a whole (``EXTRA = "<name>"`` in it: grasplab_core.parallel, .collision)
are checked further: such a module imports only base dependencies and its extra's, each of the latter
guarded to raise ``missing_extra``; a package importing it asks for ``grasplab-core[<name>]``, and a
package asking for it imports it. ``make test-isolated`` then installs models and evaluation alone
beside core and runs their tests there.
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


# core's extras: a module of core that is one extra as a whole says so (``EXTRA = "<name>"`` at its top level:
# grasplab_core.parallel, grasplab_core.collision); a package importing it must ask for that extra of core
# (``grasplab-core[<name>]``), since its own dependencies are then installed with core. Core's other extras
# (meshes, images, cli, graspnet) are single functions of otherwise slim modules, not checked this way.


def core_extra_modules() -> dict[str, str]:
    """Module of core (``grasplab_core.parallel``) -> the extra it is (the value of its top-level ``EXTRA``)."""
    out = {}
    for path in sorted((ROOT / "packages" / "core" / "src" / "grasplab_core").rglob("*.py")):
        for node in ast.parse(path.read_text(), filename=str(path)).body:
            if isinstance(node, ast.Assign) and [getattr(t, "id", None) for t in node.targets] == ["EXTRA"] \
                    and isinstance(node.value, ast.Constant):
                rel = path.relative_to(ROOT / "packages" / "core" / "src").with_suffix("")
                out[".".join(rel.parts)] = node.value.value
    return out


def core_extras_requested(package: str) -> set[str]:
    """The extras of grasplab-core a package's ``dependencies`` ask for."""
    project = tomllib.loads((ROOT / "packages" / package / "pyproject.toml").read_text())["project"]
    out: set[str] = set()
    for r in project.get("dependencies", []):
        m = re.match(r"\s*grasplab[-_]core\s*(\[([^\]]*)\])?", r, re.I)
        if m:
            out.update(x.strip() for x in (m.group(2) or "").split(",") if x.strip())
    return out


def core_modules_imported(package: str) -> dict[str, str]:
    """Module of core a package imports (``grasplab_core.parallel``, also through ``from grasplab_core import
    parallel`` and inside functions) -> the first ``file:line``."""
    out: dict[str, str] = {}
    for path in sorted((ROOT / "packages" / package / "src").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            else:
                continue
            for n in names:
                parts = n.split(".")
                for i in range(2, len(parts) + 1):
                    if parts[0] == "grasplab_core":
                        out.setdefault(".".join(parts[:i]), f"{path.relative_to(ROOT)}:{node.lineno}")
    return out


def extras_problems(package: str) -> list[str]:
    """What a package gets wrong about core's extras: a module of an extra imported without asking for the
    extra, an extra asked for whose module it never imports, an extra core does not have."""
    modules = core_extra_modules()
    have = tomllib.loads((ROOT / "packages" / "core" / "pyproject.toml").read_text())["project"]
    have = set(have.get("optional-dependencies", {}))
    asked = core_extras_requested(package)
    used = core_modules_imported(package)
    out = [f"packages/{package}/pyproject.toml asks for grasplab-core[{e}], an extra core does not have"
           for e in sorted(asked - have)]
    out += [f"{where} imports {m} but packages/{package}/pyproject.toml does not ask for grasplab-core[{e}]"
            for m, e in sorted(modules.items()) if m in used and e not in asked for where in [used[m]]]
    out += [f"packages/{package}/pyproject.toml asks for grasplab-core[{e}] but never imports {m}"
            for m, e in sorted(modules.items()) if e in asked and m not in used]
    return out


def _guarded_imports(tree: ast.AST, extra: str) -> set[int]:
    """Line numbers of the imports inside a ``try`` whose ``except ImportError`` raises ``missing_extra(extra, ...)``."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Try):
            continue
        for h in node.handlers:
            catches = h.type is not None and "ImportError" in ast.unparse(h.type)
            raises = any(isinstance(r, ast.Raise) and isinstance(r.exc, ast.Call)
                         and getattr(r.exc.func, "id", None) == "missing_extra" and r.exc.args
                         and ast.unparse(r.exc.args[0]) in (repr(extra), "EXTRA") for r in ast.walk(h))
            if catches and raises:
                out.update(n.lineno for stmt in node.body for n in ast.walk(stmt)
                           if isinstance(n, ast.Import | ast.ImportFrom))
    return out


def test_the_modules_of_core_s_extras_import_only_their_extra_and_each_such_import_names_it_when_missing():
    modules = core_extra_modules()
    assert modules == {"grasplab_core.parallel": "parallel", "grasplab_core.collision": "collision"}
    core = tomllib.loads((ROOT / "packages" / "core" / "pyproject.toml").read_text())["project"]
    base = {_requirement_name(r) for r in core["dependencies"]}
    for module, extra in modules.items():
        given = {_requirement_name(r) for r in core["optional-dependencies"][extra]}
        path = ROOT / "packages" / "core" / "src" / (module.replace(".", "/") + ".py")
        tree = ast.parse(path.read_text())
        guarded = _guarded_imports(tree, extra)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom) and not getattr(node, "level", 0):
                top = (node.names[0].name if isinstance(node, ast.Import) else node.module).split(".")[0]
                if top in sys.stdlib_module_names or top in ("__future__", "grasplab_core"):
                    continue
                dist = _norm(DISTRIBUTION.get(top, top))
                assert dist in base | given, f"{module}:{node.lineno} imports {top}, not of grasplab-core[{extra}]"
                if dist not in base:
                    assert node.lineno in guarded, (f"{module}:{node.lineno} imports {top} unguarded: a missing "
                                                    f"extra must raise missing_extra({extra!r}, ...)")


@pytest.mark.parametrize("package", ["datagen", "models", "evaluation"])
def test_a_package_importing_a_module_of_an_extra_of_core_asks_for_that_extra(package):
    assert extras_problems(package) == []


def test_a_missing_or_unused_extra_of_core_is_found(tmp_path, monkeypatch):
    """A stand-in workspace: demo imports grasplab_core.parallel inside a function and asks for no extra; then
    for [collision] only; then for [parallel] and an extra core lacks."""
    core = tmp_path / "packages" / "core"
    (core / "src" / "grasplab_core").mkdir(parents=True)
    (core / "src" / "grasplab_core" / "parallel.py").write_text('EXTRA = "parallel"\n')
    (core / "src" / "grasplab_core" / "collision.py").write_text('EXTRA = "collision"\n')
    (core / "pyproject.toml").write_text('[project]\nname = "grasplab-core"\ndependencies = []\n'
                                         '[project.optional-dependencies]\nparallel = ["dask"]\ncollision = ["fcl"]\n')
    demo = tmp_path / "packages" / "demo"
    (demo / "src" / "demo").mkdir(parents=True)
    (demo / "src" / "demo" / "a.py").write_text("def f():\n    from grasplab_core import parallel\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)

    def asks(deps: str) -> list[str]:
        (demo / "pyproject.toml").write_text(f'[project]\nname = "grasplab-demo"\ndependencies = [{deps}]\n')
        return extras_problems("demo")

    assert core_extra_modules() == {"grasplab_core.parallel": "parallel", "grasplab_core.collision": "collision"}
    assert asks('"grasplab-core>=1.0"') == [
        "packages/demo/src/demo/a.py:2 imports grasplab_core.parallel but packages/demo/pyproject.toml does not ask "
        "for grasplab-core[parallel]"]
    assert asks('"grasplab-core[collision]>=1.0"') == [
        "packages/demo/src/demo/a.py:2 imports grasplab_core.parallel but packages/demo/pyproject.toml does not ask "
        "for grasplab-core[parallel]",
        "packages/demo/pyproject.toml asks for grasplab-core[collision] but never imports grasplab_core.collision"]
    assert asks('"grasplab-core[parallel]>=1.0"') == []
    assert asks('"grasplab-core[parallel,gpu]>=1.0"') == [
        "packages/demo/pyproject.toml asks for grasplab-core[gpu], an extra core does not have"]
