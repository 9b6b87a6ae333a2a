"""Test data built with datagen, by name: built once per session, or once beforehand for a run without datagen.

The models and evaluation tests read stores that only datagen writes (an object library with
grasps, scene sets rendered to views, a GraspNet-1Billion-layout root rendered by datagen's ray
caster). ``make test-isolated`` runs those packages' tests in venvs that hold core and the one
package only, so it builds these first with the full venv::

    .venv/bin/python tests/datagen_fixtures.py DIR

and sets ``GRASPLAB_TEST_FIXTURES=DIR``: the fixture :func:`built` (``tests/conftest.py``) then
returns ``DIR/<name>/...`` and never imports datagen. Without the variable it builds what a test
asks for into the session's temporary folder. Every builder is deterministic (fixed seeds), and
tests only read what it built.
"""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from pathlib import Path

ENV = "GRASPLAB_TEST_FIXTURES"
DONE = ".built.json"
CAMERA = {"width": 160, "height": 120, "fx": 150.0, "fy": 150.0, "cx": 79.5, "cy": 59.5}


def _lib_and_grasps(out: Path, get: Callable[[str], Path]) -> Path:
    """Ten small solids with sampled grasps (labels by a fixed rule: no physics, fast): ``lib/``, ``grasps/``."""
    import numpy as np
    import trimesh
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.acronym_h5 import ObjectGrasps, write_grasps
    from grasplab_datagen.grasps.sampling import sample_antipodal
    from grasplab_datagen.objects.library import build_library, library_index

    meshes = out / "meshes"
    meshes.mkdir()
    for i in range(10):
        if i % 2:
            m = trimesh.creation.box([0.03 + 0.004 * i, 0.04, 0.05 + 0.003 * i])
        else:
            m = trimesh.creation.cylinder(radius=0.02 + 0.002 * i, height=0.06 + 0.005 * i, sections=24)
        m.export(meshes / f"solid_{i}.obj")
    lib = out / "lib"
    build_library(LibraryConfig(source=str(meshes), similar_fraction=0.0, hulls=False), lib, progress=False)
    grasps = out / "grasps"
    grasps.mkdir()
    for name, row in library_index(str(lib)).items():
        m = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
        s = sample_antipodal(m.vertices, m.faces, 150, seed=1)
        success = (np.arange(len(s.obj_from_grasp)) % 5 != 0).astype(np.int64)
        write_grasps(grasps / f"{name}.h5", ObjectGrasps(transforms=s.obj_from_grasp, success=success,
                                                          simulator="pybullet", object_file=row["mesh_path"],
                                                          object_scale=1.0))
    return out


def _views(variant: str, scenes: int, max_objects: int, scene_seed: int, views_per_scene: int, points: int,
           render_seed: int | None) -> Callable[[Path, Callable[[str], Path]], Path]:
    def build(out: Path, get: Callable[[str], Path]) -> Path:
        from grasplab_datagen.render.build import RenderConfig, render_dataset
        from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

        root = get("lib_and_grasps")
        build_scenes(ScenesConfig(variant=variant, library=str(root / "lib"), grasps=str(root / "grasps"),
                                  scenes=scenes, min_objects=4, max_objects=max_objects, seed=scene_seed),
                     out / "ds", progress=False)
        cam = out / "cam.json"
        cam.write_text(json.dumps(CAMERA))
        seed = {} if render_seed is None else {"seed": render_seed}
        return render_dataset(RenderConfig(dataset=str(out / "ds"), views_per_scene=views_per_scene, camera=str(cam),
                                           points=points, **seed), out / "v.zarr", progress=False)
    return build


def _graspnet_layout(out: Path, get: Callable[[str], Path]) -> Path:
    """A GraspNet-1Billion root (scene 100, 2 frames): tests/graspnet_layout.py."""
    from graspnet_layout import make_graspnet_layout

    return make_graspnet_layout(out / "root", frames=2)


BUILDERS: dict[str, Callable[[Path, Callable[[str], Path]], Path]] = {
    "lib_and_grasps": _lib_and_grasps,
    "graspnet_layout": _graspnet_layout,
    # 4 COL scenes, 2 views each: the refinement pipeline (tests/models/test_refine_pipeline.py)
    "views_col_refine": _views("col", 4, 6, 3, 2, 2000, 1),
    # 2 FORK01 scenes, 1 view each: labels of predictions (tests/evaluation/test_label_predictions.py)
    "views_fork01_label": _views("fork01", 2, 5, 5, 1, 1500, 2),
    # 2 FORK01 scenes, 1 view each, the render's default seed: the oracle's AP (tests/evaluation/test_ap.py)
    "views_fork01_oracle": _views("fork01", 2, 5, 1, 1, 2000, None),
}


class Fixtures:
    """``fixtures(name)`` -> the path of the named build, building it (and what it reads) on first use.

    Args:
        workdir: where builds go (``workdir/<name>``).
        prebuilt: only read builds already in ``workdir`` (``GRASPLAB_TEST_FIXTURES``), never build.
    """

    def __init__(self, workdir: Path, prebuilt: bool = False) -> None:
        self.workdir, self.prebuilt, self.paths = Path(workdir), prebuilt, {}

    def __call__(self, name: str) -> Path:
        if name not in BUILDERS:
            raise KeyError(f"no test fixture {name!r}; tests/datagen_fixtures.py builds {sorted(BUILDERS)}")
        if name in self.paths:
            return self.paths[name]
        out = self.workdir / name
        done = out / DONE
        if self.prebuilt:
            if not done.is_file():
                raise FileNotFoundError(f"{ENV}={self.workdir} has no build of {name!r}: run "
                                        f"`.venv/bin/python tests/datagen_fixtures.py {self.workdir}` first")
            path = out / json.loads(done.read_text())["path"]
        else:
            out.mkdir(parents=True, exist_ok=False)
            path = Path(BUILDERS[name](out, self))
            done.write_text(json.dumps({"path": str(path.relative_to(out))}))
        self.paths[name] = path
        return path


def from_environment(tmp: Callable[[], Path]) -> Fixtures:
    """The prebuilt fixtures of ``GRASPLAB_TEST_FIXTURES`` when it is set, else builds under ``tmp()``."""
    pre = os.environ.get(ENV)
    return Fixtures(Path(pre), prebuilt=True) if pre else Fixtures(tmp())


def main(argv: list[str]) -> None:
    """``python tests/datagen_fixtures.py DIR``: build every fixture into DIR (emptied first)."""
    import shutil

    if len(argv) != 1:
        sys.exit("usage: python tests/datagen_fixtures.py DIR")
    out = Path(argv[0]).resolve()
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    fixtures = Fixtures(out)
    for name in BUILDERS:
        print(f"{name}: {fixtures(name)}", flush=True)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    main(sys.argv[1:])
