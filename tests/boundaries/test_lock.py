"""requirements.lock describes the set-up: every distribution it installs is pinned at the installed version,
nothing else is pinned, and every pin satisfies every range asked of it (the pyproject files with all their
extras, the development tools, the installed distributions' own requirements). ``make lock`` regenerates it
(scripts/lock.py); ``make setup``, ``make test-isolated`` and the Docker images install through it."""

from __future__ import annotations

import importlib.metadata as md
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import lock  # noqa: E402


@pytest.fixture(scope="module")
def installed() -> lock.Closure:
    try:
        md.version("grasplab-datagen")
    except md.PackageNotFoundError:
        pytest.skip("the full set-up is not installed here (make setup)")
    return lock.closure(ROOT)


def test_the_lock_pins_every_distribution_the_set_up_installs_at_its_installed_version(installed):
    text = (ROOT / "requirements.lock").read_text()
    assert lock.problems(text, installed) == []
    pins = lock.parse(text)
    assert pins["torch"] == "2.13.0" and md.version("torch").startswith("2.13.0")  # the CPU wheel on disk
    for name in ("numpy", "zarr", "open3d", "dask", "python-fcl", "pytest", "import-linter"):
        assert name in pins, name


def test_the_lock_is_what_make_lock_writes(installed):
    assert (ROOT / "requirements.lock").read_text() == lock.render(installed)


def _stale(text: str, pattern: str, repl: str) -> str:
    new = re.sub(pattern, repl, text, count=1, flags=re.M)
    assert new != text, pattern
    return new


def test_a_stale_lock_is_refused_naming_what_is_stale(installed):
    text = (ROOT / "requirements.lock").read_text()
    pins = lock.parse(text)
    numpy = pins["numpy"]
    dropped = lock.problems(_stale(text, r"^numpy==.*\n", ""), installed)
    assert dropped == [f"numpy {md.version('numpy')} is installed by the set-up but not pinned: run make lock"]
    other = lock.problems(_stale(text, r"^numpy==.*$", "numpy==1.26.0"), installed)
    assert f"numpy is pinned at 1.26.0 but {numpy} is installed: run make lock (or make setup)" in other
    stray = lock.problems(text + "left-pad==1.0\n", installed)
    assert stray == ["left-pad==1.0 is pinned but the set-up does not install it: run make lock"]
    assert lock.problems(text + "numpy>=1\n", installed)[0].startswith("the lock is malformed: line ")


def test_a_pin_outside_a_pyproject_range_is_refused(installed, tmp_path):
    """A copy of the workspace whose datagen asks for a zarr the lock's pin is not: refused, naming the range."""
    import shutil

    for p in lock.PACKAGES:
        (tmp_path / "packages" / p).mkdir(parents=True)
        shutil.copy(ROOT / "packages" / p / "pyproject.toml", tmp_path / "packages" / p / "pyproject.toml")
    shutil.copy(ROOT / lock.DEV, tmp_path / lock.DEV)
    text = (ROOT / "requirements.lock").read_text()
    zarr = lock.parse(text)["zarr"]
    py = tmp_path / "packages" / "core" / "pyproject.toml"
    py.write_text(py.read_text().replace('"zarr>=3.1,<4"', f'"zarr>{zarr}"'))
    found = lock.problems(text, lock.closure(tmp_path), tmp_path)
    assert f"zarr=={zarr} does not satisfy zarr>{zarr} (asked by packages/core/pyproject.toml)" in found
    # an extra's range counts too, though the set-up asks for no extra of core's but through other packages
    py.write_text(py.read_text().replace('images = ["pillow>=10"]', 'images = ["pillow>=999"]'))
    found = lock.problems(text, lock.closure(tmp_path), tmp_path)
    assert any(f.startswith("pillow==") and f.endswith("pillow>=999 (asked by packages/core/pyproject.toml [images])")
               for f in found), found


def test_the_set_up_and_the_isolated_installs_go_through_the_lock():
    setup = (ROOT / "scripts" / "setup.sh").read_text()
    assert "LOCK=${GRASPLAB_LOCK-requirements.lock}" in setup and 'args+=(-c "$LOCK")' in setup
    assert "scripts/lock.py --roots" in setup and "torch==" not in setup  # torch's pin: lock.TORCH, then the lock
    assert "install -c requirements.lock" in (ROOT / "scripts" / "test_isolated.sh").read_text()
    make = (ROOT / "Makefile").read_text()
    assert re.search(r"^\$\(STAMP\):.*requirements\.lock", make, re.M)
    assert re.search(r"^lock:.*\n\tGRASPLAB_LOCK= .*setup\.sh\n\t\$\(PY\) scripts/lock\.py --write requirements\.lock",
                     make, re.M)
    assert lock.roots()[0] == lock.TORCH == "torch==2.13.0"
