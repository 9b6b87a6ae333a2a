"""The benchmarks' shared input: the embedded (pybullet) library with antipodal grasps, built once per folder.

Used by bench_scenes, bench_render, bench_curvature, parity_sets (and pipelines/experiment_collision.sh).
Deterministic: the first ``n_objects`` of the library per split group, ``per_object`` grasps sampled with
seed 0, every grasp labelled a success (no physics: the benchmarks time what comes after).
"""

from __future__ import annotations

import sys
from pathlib import Path


def library_with_grasps(root: Path, n_objects: int = 14, per_object: int = 1000,
                        seen_only: bool = True) -> tuple[Path, Path]:
    """``(root/library, root/grasps)``: the library and one ACRONYM ``.h5`` per object (those of the 'seen'
    split only with ``seen_only``); what is already there is kept."""
    import numpy as np
    import trimesh
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.acronym_h5 import ObjectGrasps, write_grasps
    from grasplab_datagen.grasps.sampling import sample_antipodal
    from grasplab_datagen.objects.library import build_library, library_index

    lib, grasps = root / "library", root / "grasps"
    if not (lib / "library.zarr").exists():
        build_library(LibraryConfig(source="pybullet", limit=n_objects, hulls=False), lib)
    grasps.mkdir(parents=True, exist_ok=True)
    for name, row in library_index(str(lib)).items():
        f = grasps / f"{name}.h5"
        if (seen_only and row["split"] != "seen") or f.exists():
            continue
        m = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
        s = sample_antipodal(m.vertices, m.faces, per_object, seed=0)
        write_grasps(f, ObjectGrasps(transforms=s.obj_from_grasp, success=np.ones(len(s.obj_from_grasp), np.int64),
                                     simulator="pybullet", object_file=row["mesh_path"], object_scale=1.0))
    return lib, grasps


if __name__ == "__main__":  # python benchmarks/bench_fixtures.py DIR: build the benchmarks' library and grasps there
    print(*library_with_grasps(Path(sys.argv[1] if len(sys.argv) > 1 else "data/bench")))
