"""Convex-hull files: one ``.obj`` with one ``o`` group per hull (what pybullet reads as a compound)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def write_hull_obj(path: str | Path, hulls: list[np.ndarray]) -> None:
    """Write convex hulls, given as (V_i, 3) vertex arrays, atomically; faces come from qhull."""
    from scipy.spatial import ConvexHull

    path = Path(path)
    lines, base = [], 1
    for i, v in enumerate(hulls):
        v = np.asarray(v, np.float64)
        hull = ConvexHull(v)
        used = np.unique(hull.simplices)
        remap = np.full(len(v), -1)
        remap[used] = np.arange(len(used))
        lines.append(f"o hull_{i}")
        lines.extend(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in v[used])
        # orient every face outwards (qhull simplices are unordered)
        centre = v[used].mean(axis=0)
        for tri in hull.simplices:
            a, b, c = v[tri]
            if np.dot(np.cross(b - a, c - a), a - centre) < 0:
                tri = tri[[0, 2, 1]]
            lines.append("f " + " ".join(str(remap[t] + base) for t in tri))
        base += len(used)
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def read_hull_obj(path: str | Path) -> list[np.ndarray]:
    """The hulls of a hull file as a list of (V_i, 3) vertex arrays."""
    hulls: list[list[list[float]]] = []
    current: list[list[float]] | None = None
    for line in Path(path).read_text().splitlines():
        if line.startswith("o "):
            current = []
            hulls.append(current)
        elif line.startswith("v "):
            if current is None:
                current = []
                hulls.append(current)
            current.append([float(x) for x in line.split()[1:4]])
    return [np.asarray(h) for h in hulls if len(h) >= 4]
