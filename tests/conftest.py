"""Shared fixtures: tiny meshes built in code (regenerable, no files to download), and the packages a test needs.

Data that only datagen writes comes from :func:`built` (``tests/datagen_fixtures.py``), so the
models and evaluation tests also run in venvs without datagen (``make test-isolated``). A test that
imports another grasplab package than its own says so with ``@pytest.mark.needs("evaluation")``:
it is skipped, with that reason, where the package is not installed; anything else that is missing
fails.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from datagen_fixtures import from_environment


def pytest_collection_modifyitems(config, items):
    for item in items:
        for mark in item.iter_markers("needs"):
            missing = [f"grasplab_{p}" for p in mark.args if importlib.util.find_spec(f"grasplab_{p}") is None]
            if missing:
                item.add_marker(pytest.mark.skip(reason=f"needs {', '.join(missing)}, not installed here"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """``built(name)`` -> the path of the named datagen build (tests/datagen_fixtures.py: BUILDERS)."""
    return from_environment(lambda: tmp_path_factory.mktemp("built"))


@pytest.fixture(scope="session")
def lib_and_grasps(built):
    """Ten small solids with sampled grasps (labels by a fixed rule: no physics, fast): (library, grasps folder)."""
    root = built("lib_and_grasps")
    return root / "lib", root / "grasps"


@pytest.fixture(scope="session")
def graspnet_layout(built):
    """A GraspNet-1Billion root (scene 100, 2 frames) with depth, label, meta, crv, models and
    annotations (tests/graspnet_layout.py, from the committed parity fixture)."""
    return built("graspnet_layout")
