"""Benchmark: can the shake test run faster without changing its labels?

Writes reports/bench_physics.json. The same sampled grasps of the same objects are labelled with
the default PhysicsConfig and with cheaper variants (one solver substep, a 1/120 s step, both)
and with a different batch size (64 side-by-side worlds instead of 32), which changes nothing
physical and so measures the simulation's own chaos: the agreement floor. A variant is only
worth adopting if its agreement with the default reaches that floor. Speed ratios are measured in
this process on the same grasps.

Usage: bench_physics.py OUT [LIBRARY [N_OBJECTS [GRASPS]]]  (LIBRARY: a library folder with
hulls; without one, a 6-object pybullet_data library is built in a temporary folder)
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh
from grasplab_datagen.grasps.label import library_rows
from grasplab_datagen.grasps.physics import PhysicsConfig, ShakeSimulator
from grasplab_datagen.grasps.sampling import sample_antipodal
from grasplab_datagen.objects.hulls import read_hull_obj

VARIANTS = {
    "default": PhysicsConfig(),
    "batch64 (chaos floor)": PhysicsConfig(batch=64),
    "substeps1": PhysicsConfig(substeps=1),
    "dt1/120": PhysicsConfig(timestep=1 / 120, substeps=2),
    "dt1/120+substeps1": PhysicsConfig(timestep=1 / 120, substeps=1),
}


def main(out: str = "reports/bench_physics.json", library: str | None = None, n_objects: str = "6",
         grasps: str = "32") -> None:
    tmp = None
    if library is None:
        from grasplab_datagen.config import LibraryConfig
        from grasplab_datagen.objects.library import build_library

        tmp = tempfile.TemporaryDirectory()
        library = str(Path(tmp.name) / "lib")
        build_library(LibraryConfig(source="pybullet", limit=int(n_objects)), library, progress=False)
    lib, rows = library_rows(library)
    rows = [r for r in rows if r["hull_path"]][::2][: int(n_objects)]
    labels: dict[str, list[np.ndarray]] = {k: [] for k in VARIANTS}
    secs = dict.fromkeys(VARIANTS, 0.0)
    for r in rows:
        mesh = trimesh.load(lib / r["mesh_path"], force="mesh", process=False)
        hulls = read_hull_obj(lib / r["hull_path"])
        s = sample_antipodal(mesh.vertices, mesh.faces, int(grasps), seed=np.random.default_rng(0))
        for k, cfg in VARIANTS.items():
            t = time.perf_counter()
            with ShakeSimulator(hulls, r["mass"], np.asarray(r["com"]), r["friction"], cfg) as sim:
                labels[k].append(sim.label(s.obj_from_grasp).success)
            secs[k] += time.perf_counter() - t
    ref = np.concatenate(labels["default"])
    rep = {"objects": [r["name"] for r in rows], "grasps": int(len(ref)), "variants": {
        k: {"grasps_per_second_per_core": len(ref) / secs[k], "speedup_vs_default": secs["default"] / secs[k],
            "success_rate": float(np.concatenate(labels[k]).mean()),
            "agreement_with_default": float((np.concatenate(labels[k]) == ref).mean())}
        for k in VARIANTS}}
    floor = rep["variants"]["batch64 (chaos floor)"]["agreement_with_default"]
    rep["adoptable"] = [k for k, v in rep["variants"].items()
                        if k != "default" and "floor" not in k and v["agreement_with_default"] >= floor]
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main(*sys.argv[1:])
