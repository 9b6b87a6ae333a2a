"""No artefact crosses a package except through core: models and evaluation write and read every kind of
:mod:`grasplab_core.artefacts` with core's writer and reader, and call numpy's file functions on nothing
else than the foreign files listed here (GraspNet-1Billion's own labels)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from grasplab_core.artefacts import KINDS

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("models", "evaluation")
NUMPY_IO = {"save", "savez", "savez_compressed", "load", "fromfile", "tofile", "loadtxt", "savetxt", "genfromtxt"}

# numpy file calls allowed outside core: (file, function) -> the foreign file it reads
FOREIGN = {
    ("packages/models/src/grasplab_models/graspnet/root.py", "object_labels"):
        "GraspNet-1Billion's grasp_label/%03d_labels.npz (the dataset's own files)",
    ("packages/models/src/grasplab_models/graspnet/root.py", "scene_collision"):
        "GraspNet-1Billion's collision_label/scene_%04d/collision_labels.npz (the dataset's own files)",
}

# kind -> (packages that write it, packages that read it), through core
FLOWS = {
    "grasps": ({"models", "evaluation"}, {"models", "evaluation"}),  # models predict, evaluation oracle
    "graspnet_rows": ({"models"}, {"models", "evaluation"}),
    "collision_scores": ({"models"}, {"evaluation"}),
    "refinements": ({"models"}, {"evaluation"}),
    "prediction_labels": ({"evaluation"}, {"models", "evaluation"}),
    "refinement_checks": ({"evaluation"}, {"evaluation"}),
}


def _sources(package: str):
    for path in sorted((ROOT / "packages" / package / "src").rglob("*.py")):
        yield path.relative_to(ROOT).as_posix(), ast.parse(path.read_text(), filename=str(path))


def _functions(tree: ast.AST):
    """(enclosing function name or '<module>', node) of every node."""
    stack = [("<module>", tree)]
    while stack:
        owner, node = stack.pop()
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef) else owner
            yield inner, child
            stack.append((inner, child))


def numpy_io_calls(package: str) -> dict[tuple[str, str], list[int]]:
    """(file, function) -> lines of calls to numpy's file functions (``np.load``, ``numpy.savez``, a
    ``from numpy import load``...)."""
    out: dict[tuple[str, str], list[int]] = {}
    for rel, tree in _sources(package):
        direct = {a.asname or a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "numpy"
                  for a in n.names if a.name in NUMPY_IO}
        for owner, node in _functions(tree):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            hit = (isinstance(f, ast.Attribute) and f.attr in NUMPY_IO and isinstance(f.value, ast.Name)
                   and f.value.id in ("np", "numpy")) or (isinstance(f, ast.Name) and f.id in direct)
            if hit:
                out.setdefault((rel, owner), []).append(node.lineno)
    return {k: sorted(v) for k, v in out.items()}


def artefact_calls(package: str) -> dict[str, dict[str, list[str]]]:
    """kind -> {"write"/"read": ["file:line", ...]} of core's writer and readers called with a literal kind."""
    roles = {"write_artefact": "write", "read_artefact": "read", "check_artefact": "read"}
    out: dict[str, dict[str, list[str]]] = {}
    for rel, tree in _sources(package):
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in roles:
                kind = node.args[1] if len(node.args) > 1 else next((k.value for k in node.keywords if k.arg == "kind"), None)
                if isinstance(kind, ast.Constant):
                    out.setdefault(kind.value, {}).setdefault(roles[node.func.id], []).append(f"{rel}:{node.lineno}")
    return out


def test_models_and_evaluation_call_numpy_file_functions_only_on_the_listed_foreign_files():
    found = {k: v for p in PACKAGES for k, v in numpy_io_calls(p).items()}
    unexpected = {f"{f}:{fn}": lines for (f, fn), lines in found.items() if (f, fn) not in FOREIGN}
    assert not unexpected, ("files written or read with numpy outside core (write and read them with "
                            f"grasplab_core.artefacts, or list a foreign format in FOREIGN): {unexpected}")
    stale = sorted(f"{f}:{fn}" for f, fn in FOREIGN if (f, fn) not in found)
    assert not stale, f"FOREIGN lists functions that no longer call numpy's file functions: {stale}"


def test_the_scan_finds_numpy_file_calls_however_numpy_is_named(tmp_path, monkeypatch):
    src = tmp_path / "packages" / "demo" / "src" / "demo"
    src.mkdir(parents=True)
    (src / "a.py").write_text("import numpy as np\nimport numpy\nfrom numpy import savez as s\n"
                              "def f(p):\n    return np.load(p)\n"
                              "def g(p):\n    numpy.savez(p)\n    s(p)\n    np.asarray(p)\n"
                              "from grasplab_core.artefacts import write_artefact\n"
                              "write_artefact(1, 'grasps', {})\n")
    monkeypatch.setattr(__import__(__name__), "ROOT", tmp_path)
    assert numpy_io_calls("demo") == {("packages/demo/src/demo/a.py", "f"): [5],
                                      ("packages/demo/src/demo/a.py", "g"): [7, 8]}
    assert artefact_calls("demo") == {"grasps": {"write": ["packages/demo/src/demo/a.py:11"]}}


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_each_kind_is_written_and_read_only_through_core_by_the_packages_it_crosses(kind):
    assert set(FLOWS) == set(KINDS)
    writers, readers = FLOWS[kind]
    calls = {p: artefact_calls(p).get(kind, {}) for p in PACKAGES}
    assert {p for p in PACKAGES if calls[p].get("write")} == writers, calls
    assert {p for p in PACKAGES if calls[p].get("read")} == readers, calls
