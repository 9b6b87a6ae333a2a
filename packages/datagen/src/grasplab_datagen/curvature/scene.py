"""Curvature colours of library objects and whole scenes (ACRONYM-FORK01-CRV), and ``.ply`` export."""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np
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


def scene_curvature(scenes_store: str | Path, k: int, radius: float = 0.01, bound: float = 0.1,
                    modified: bool = True) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per scene object: world-frame vertices, faces and colours (the support is not coloured)."""
    from grasplab_core.store import open_store

    st = open_store(scenes_store, kind="scenes")
    lib = Path(st.header["library"])
    libst = open_store(lib / "library.zarr", kind="library")
    mesh_of = dict(zip(libst["objects"].strings("name"), libst["objects"].strings("mesh_path"), strict=True))
    os_ = st.child_slice("scenes", "object_ends", k)
    out = []
    for name, pose in zip(st["scene_objects"].strings("object_name")[os_],
                          np.asarray(st["scene_objects"]["world_from_object"][os_]), strict=True):
        v, f, _, c = mesh_curvature(str(lib / mesh_of[name]), radius, bound, modified)
        out.append((transform_points(pose, v), f, c))
    return out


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
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    m.export(tmp, file_type="ply")
    tmp.replace(path)
    return path
