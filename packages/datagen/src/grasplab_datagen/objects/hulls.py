"""Convex-hull files: one ``.obj`` with one ``o`` group per hull (what pybullet reads as a compound)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grasplab_core.files import atomic_write_text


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
    atomic_write_text(path, "\n".join(lines) + "\n")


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


def shrink_hull(vertices: np.ndarray, distance: float) -> np.ndarray:
    """The convex hull of ``vertices`` with every face moved inwards by ``distance``.

    Bullet rounds a convex hull by its collision margin (the shape it collides is the hull grown by
    a sphere of that radius); a hull shrunk by the margin first collides as the original hull with
    edges rounded by the margin. A hull thinner than ``2 * distance`` along some direction keeps
    its faces that far in as far as it can: it becomes a small hull around its interior point.

    Args:
        vertices: (V, 3) points, m.
        distance: inward offset, m (>= 0).

    Returns:
        (W, 3) vertices of the shrunk hull.
    """
    from scipy.optimize import linprog
    from scipy.spatial import ConvexHull, HalfspaceIntersection

    v = np.asarray(vertices, np.float64)
    if distance <= 0:
        return v
    eq = ConvexHull(v).equations  # (F, 4): n . x + c <= 0 inside, |n| = 1
    # Chebyshev centre: the deepest interior point and its depth
    res = linprog(np.r_[np.zeros(3), -1.0], A_ub=np.c_[eq[:, :3], np.ones(len(eq))], b_ub=-eq[:, 3],
                  bounds=[(None, None)] * 3 + [(0, None)], method="highs")
    centre, depth = res.x[:3], res.x[3]
    d = min(distance, 0.9 * depth)
    shrunk = eq.copy()
    shrunk[:, 3] += d
    pts = HalfspaceIntersection(shrunk, centre).intersections
    return pts[ConvexHull(pts).vertices]
