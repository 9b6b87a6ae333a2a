"""Shared fixtures: tiny meshes built in code (regenerable, no files to download)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def lib_and_grasps(tmp_path_factory):
    """Ten small solids with sampled grasps (labels by a fixed rule: no physics, fast)."""
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.acronym_h5 import ObjectGrasps, write_grasps
    from grasplab_datagen.grasps.sampling import sample_antipodal
    from grasplab_datagen.objects.library import build_library
    from grasplab_datagen.scenes.assets import library_index

    root = tmp_path_factory.mktemp("scenes")
    meshes = root / "meshes"
    meshes.mkdir()
    for i in range(10):
        if i % 2:
            m = trimesh.creation.box([0.03 + 0.004 * i, 0.04, 0.05 + 0.003 * i])
        else:
            m = trimesh.creation.cylinder(radius=0.02 + 0.002 * i, height=0.06 + 0.005 * i, sections=24)
        m.export(meshes / f"solid_{i}.obj")
    lib = root / "lib"
    build_library(LibraryConfig(source=str(meshes), similar_fraction=0.0, hulls=False), lib, progress=False)
    grasps = root / "grasps"
    grasps.mkdir()
    for name, row in library_index(str(lib)).items():
        m = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
        s = sample_antipodal(m.vertices, m.faces, 150, seed=1)
        success = (np.arange(len(s.obj_from_grasp)) % 5 != 0).astype(np.int64)
        write_grasps(grasps / f"{name}.h5", ObjectGrasps(transforms=s.obj_from_grasp, success=success,
                                                          simulator="pybullet", object_file=row["mesh_path"],
                                                          object_scale=1.0))
    return lib, grasps


@pytest.fixture(scope="session")
def graspnet_layout(tmp_path_factory):
    """A GraspNet-1Billion root (scene 100, 2 frames) with depth, label, meta, crv, models and
    annotations (tests/graspnet_layout.py, from the committed parity fixture)."""
    from graspnet_layout import make_graspnet_layout

    return make_graspnet_layout(tmp_path_factory.mktemp("graspnet") / "root", frames=2)
