"""Curvature colours of library objects and whole scenes (ACRONYM-FORK01-CRV), and ``.ply`` export."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.files import atomic_path
from grasplab_core.grasps import transform_points

from grasplab_datagen.curvature.measure import curvature_colours, decimate, mean_curvature_measure

MAX_VERTICES = 20000
"""Meshes above this are decimated (QEM) for the measure; colours go back to every vertex by nearest vertex."""


@lru_cache(maxsize=4096)
def mesh_curvature(path: str, radius: float = 0.01, bound: float = 0.1, modified: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, measure (V,), colours (V, 3)) of a mesh file in its own frame."""
    import trimesh

    m = trimesh.load(path, force="mesh", process=False)
    v, f = np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)
    if len(v) > MAX_VERTICES:
        from scipy.spatial import cKDTree

        vd, fd, _ = decimate(v, f, MAX_VERTICES)
        hd = mean_curvature_measure(vd, fd, radius, modified)
        h = hd[cKDTree(vd).query(v)[1]]
    else:
        h = mean_curvature_measure(v, f, radius, modified)
    return v, f, h, curvature_colours(h, bound)


def scene_curvature(scenes: Any, k: int, radius: float = 0.01, bound: float = 0.1,
                    modified: bool = True) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per object of scene ``k`` of a scenes store (a path or a :class:`~grasplab_core.scenes.SceneReader`):
    world-frame vertices (V, 3) m, faces and colours (V, 3) in [0, 1] (the support is not coloured)."""
    from grasplab_core.scenes import SceneReader

    reader = scenes if isinstance(scenes, SceneReader) else SceneReader(scenes)
    return [(transform_points(o.world_from_object, v), f, c) for o in reader.scene(k).objects
            for v, f, _, c in [mesh_curvature(str(o.mesh), radius, bound, modified)]]


def write_ply(path: str | Path, parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> Path:
    """One ``.ply`` of the concatenated meshes with vertex colours (uint8 RGB), written atomically."""
    import trimesh

    vs, fs, cs, off = [], [], [], 0
    for v, f, c in parts:
        vs.append(v)
        fs.append(f + off)
        cs.append(c)
        off += len(v)
    colours = (np.concatenate(cs) * 255).round().astype(np.uint8)
    m = trimesh.Trimesh(np.concatenate(vs), np.concatenate(fs), vertex_colors=np.c_[colours, np.full(len(colours), 255)],
                        process=False)
    path = Path(path)
    with atomic_path(path) as tmp:
        m.export(tmp, file_type="ply")
    return path
