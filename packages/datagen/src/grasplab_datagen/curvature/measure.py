"""The (modified) discrete mean curvature measure per vertex (thesis eq. 4.22), vectorised.

For a vertex ``p`` and the ball ``B_r(p)``::

    h(p) = sum over edges e of  length(e ∩ B_r(p)) * beta(e)                      (eq. 4.22)

``|beta(e)|`` is the angle between the normals of the two triangles sharing ``e``; positive for a
convex edge, negative for a concave one; boundary and non-manifold edges contribute 0. The
*modified* measure (the thesis' edge filter) keeps only the edges incident to ``p``, so a thin
plate's far face no longer leaks into its near face; an incident edge starts at the ball's centre,
so its part inside the ball is ``min(|e|, r)``. The *unmodified* measure sums every edge crossing
the ball (line-ball intersection), which is twice trimesh's ``discrete_mean_curvature_measure``
(Cohen-Steiner and Morvan's normal-cycle measure carries a factor 1/2: it approximates the
integral of H = (k1 + k2) / 2, ours that of k1 + k2). Everything is numpy on edge arrays: no loop
over vertices or edges.
"""

from __future__ import annotations

import numpy as np


def signed_dihedral(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Manifold interior edges (E, 2) and their signed dihedral angles (E,) (convex +, concave -)."""
    import trimesh

    m = trimesh.Trimesh(vertices, faces, process=False)
    edges = np.asarray(m.face_adjacency_edges, np.int64)
    ang = np.asarray(m.face_adjacency_angles, np.float64)
    convex = np.asarray(m.face_adjacency_convex, bool)
    # an edge shared by more than two faces appears in several adjacency pairs: drop it (non-manifold)
    key = np.sort(edges, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    manifold = cnt[inv.reshape(-1)] == 1
    return key[manifold], np.where(convex, ang, -ang)[manifold]


def segment_ball_length(a: np.ndarray, b: np.ndarray, centre: np.ndarray, r: float) -> np.ndarray:
    """Length of segments a-b (n, 3) inside balls of radius r around ``centre`` (n, 3)."""
    d = b - a
    length = np.linalg.norm(d, axis=1)
    u = d / np.maximum(length, 1e-300)[:, None]
    t0 = np.einsum("ij,ij->i", centre - a, u)
    dist2 = np.einsum("ij,ij->i", centre - a, centre - a) - t0 ** 2
    h = np.sqrt(np.clip(r * r - dist2, 0.0, None))
    lo, hi = np.clip(t0 - h, 0.0, length), np.clip(t0 + h, 0.0, length)
    return np.where(dist2 < r * r, hi - lo, 0.0)


def mean_curvature_measure(vertices: np.ndarray, faces: np.ndarray, radius: float = 0.01,
                           modified: bool = True) -> np.ndarray:
    """(V,) eq. 4.22 at every vertex of a triangle mesh (object units, radians x length).

    Args:
        vertices: (V, 3).  faces: (F, 3).
        radius: ball radius r (0.01 m in the thesis).
        modified: keep only the edges incident to each vertex (the thesis' filter).
    """
    v = np.asarray(vertices, np.float64)
    edges, beta = signed_dihedral(v, np.asarray(faces, np.int64))
    out = np.zeros(len(v))
    if not len(edges):
        return out
    if modified:
        w = np.minimum(np.linalg.norm(v[edges[:, 1]] - v[edges[:, 0]], axis=1), radius) * beta
        np.add.at(out, edges[:, 0], w)
        np.add.at(out, edges[:, 1], w)
        return out
    from scipy.spatial import cKDTree

    mid = 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])
    half = 0.5 * np.linalg.norm(v[edges[:, 1]] - v[edges[:, 0]], axis=1)
    pairs = cKDTree(v).query_ball_point(mid, radius + half.max() + 1e-12)  # candidate (edge, vertex) pairs
    cnt = np.array([len(p) for p in pairs])
    e_idx = np.repeat(np.arange(len(edges)), cnt)
    p_idx = np.fromiter((i for p in pairs for i in p), dtype=np.int64, count=int(cnt.sum()))
    length = segment_ball_length(v[edges[e_idx, 0]], v[edges[e_idx, 1]], v[p_idx], radius)
    np.add.at(out, p_idx, length * beta[e_idx])
    return out


def curvature_colours(h: np.ndarray, bound: float = 0.1) -> np.ndarray:
    """(V, 3) RGB in [0, 1] (eq. 4.23-4.24): clipped to [-b, b]; red = concavity, green = convexity."""
    c = np.clip(h, -bound, bound)
    out = np.zeros((len(h), 3))
    out[:, 1] = np.where(c > 0, c / bound, 0.0)                   # (h+ - 0) / (b - 0)
    out[:, 0] = np.where(c < 0, 1.0 - (c + bound) / bound, 0.0)   # 1 - (h- - (-b)) / (0 - (-b))
    return out


def decimate(vertices: np.ndarray, faces: np.ndarray, target_vertices: int = 1000) -> tuple[np.ndarray, np.ndarray, float]:
    """Quadric error metric simplification (Open3D) to about ``target_vertices``; returns (V, F, Hausdorff m)."""
    import open3d as o3d

    v, f = np.asarray(vertices, np.float64), np.asarray(faces, np.int64)
    if len(v) <= target_vertices:
        return v, f, 0.0
    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    s = m.simplify_quadric_decimation(target_number_of_triangles=max(4, 2 * target_vertices))
    s.remove_unreferenced_vertices()
    vs, fs = np.asarray(s.vertices), np.asarray(s.triangles)
    return vs, fs, hausdorff(v, f, vs, fs)


def hausdorff(v1: np.ndarray, f1: np.ndarray, v2: np.ndarray, f2: np.ndarray, samples: int = 20000) -> float:
    """Symmetric Hausdorff distance between two meshes, from surface samples (m)."""
    import open3d as o3d
    from grasplab_core.sampling import sample_triangles

    rng = np.random.default_rng(0)
    out = 0.0
    for (va, fa), (vb, fb) in (((v1, f1), (v2, f2)), ((v2, f2), (v1, f1))):
        pts, _ = sample_triangles(va[fa], samples, rng)
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(vb.astype(np.float32)), o3d.core.Tensor(fb.astype(np.uint32)))
        out = max(out, float(scene.compute_distance(o3d.core.Tensor(pts.astype(np.float32))).numpy().max()))
    return out
