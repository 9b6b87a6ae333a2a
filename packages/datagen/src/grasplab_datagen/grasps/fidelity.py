"""How close are two sets of grasp labels? Agreement, Cohen's kappa, and the same per region.

Used by ``datagen label`` (our physics against the labels a file already holds, e.g. ACRONYM's
FleX labels) and by ``benchmarks/bench_physics_fidelity.py``.

Regions: the *width between the pads* is how much of the object lies on the pads' centre line
between the open fingers (0.08 m minus both pads' distances to the surface): under 5 mm is a thin
wall or handle, 5-7 cm a body held across; the *approach* is the hand's z axis against the object
frame's z (gravity is along -z): from above, from the side, from below.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from grasplab_core import gripper as G

WIDTH_BANDS = ((0.0, 0.005), (0.005, 0.02), (0.02, 0.05), (0.05, 0.07), (0.07, G.MAX_OPENING + 1e-9))
"""Width between the pads, m: wall or handle, thin part, medium, body, nearly the full opening."""
APPROACH_BANDS = {"from above": (-1.0, -0.5), "from the side": (-0.5, 0.5), "from below": (0.5, 1.0)}
"""Approach z component in the object frame (gravity along -z)."""


def kappa(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Agreement and Cohen's kappa of two 0/1 label vectors (n,).

    Kappa is 1 for identical labels, 0 for agreement at chance level; it is 0 (not undefined) when
    both vectors are constant and equal to each other's base rate.
    """
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    if a.size == 0:
        return float("nan"), float("nan")
    po = float((a == b).mean())
    pe = float(a.mean() * b.mean() + (1 - a.mean()) * (1 - b.mean()))
    return po, (po - pe) / (1 - pe) if pe < 1 else 0.0


def bootstrap_kappa(a: np.ndarray, b: np.ndarray, n: int = 1000, seed: int = 0) -> tuple[float, float]:
    """95 % bootstrap interval (percentiles 2.5, 97.5) of Cohen's kappa, resampling grasps (vectorised)."""
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    if a.size == 0:
        return float("nan"), float("nan")
    idx = np.random.default_rng(seed).integers(0, a.size, size=(n, a.size))
    aa, bb = a[idx], b[idx]
    po = (aa == bb).mean(axis=1)
    pa, pb = aa.mean(axis=1), bb.mean(axis=1)
    pe = pa * pb + (1 - pa) * (1 - pb)
    k = np.where(pe < 1, (po - pe) / np.where(pe < 1, 1 - pe, 1), 0.0)
    lo, hi = np.percentile(k, [2.5, 97.5])
    return float(lo), float(hi)


def confusion(ref: np.ndarray, ours: np.ndarray) -> dict[str, int]:
    """Counts of (reference, ours) label pairs: ``{"1/1": .., "1/0": .., "0/1": .., "0/0": ..}``."""
    ref, ours = np.asarray(ref, bool), np.asarray(ours, bool)
    return {f"{int(r)}/{int(o)}": int((ref == r).__and__(ours == o).sum()) for r in (1, 0) for o in (1, 0)}


def pad_line_widths(vertices: np.ndarray, faces: np.ndarray, obj_from_grasp: np.ndarray,
                    depth: float = G.PAD_DEPTH) -> np.ndarray:
    """Width of object between the open pads on their centre line, per grasp.

    Args:
        vertices: (V, 3) object mesh, object frame, m.
        faces: (F, 3) triangles.
        obj_from_grasp: (n, 4, 4) hand poses.
        depth: hand base to the pads' centre line, m.

    Returns:
        (n,) ``MAX_OPENING`` minus both pads' distances to the first surface along the closing axis
        (a pad whose ray misses counts as the full half opening: width 0 if both miss), m.
    """
    import open3d as o3d

    t = np.asarray(obj_from_grasp, np.float64)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)), o3d.core.Tensor(np.asarray(faces, np.uint32)))
    half = G.MAX_OPENING / 2
    gaps = []
    for side in (1.0, -1.0):  # left pad at +x looks along -x, right pad at -x along +x
        origin = t[:, :3, 3] + depth * t[:, :3, 2] + side * half * t[:, :3, 0]
        rays = np.concatenate([origin, -side * t[:, :3, 0]], axis=1).astype(np.float32)
        hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
        gaps.append(np.minimum(np.where(np.isfinite(hit), hit, half), half))
    return np.clip(G.MAX_OPENING - gaps[0] - gaps[1], 0.0, G.MAX_OPENING)


def compare(ref: np.ndarray, ours: np.ndarray, widths: np.ndarray | None = None,
            approach_z: np.ndarray | None = None, bootstrap: int = 1000, seed: int = 0) -> dict[str, Any]:
    """Everything the fidelity report says about two label vectors (n,), overall and per region.

    Args:
        ref: reference labels (e.g. FleX's).
        ours: our labels for the same grasps.
        widths: (n,) width between the pads (:func:`pad_line_widths`), for the width bands.
        approach_z: (n,) approach z component in the object frame, for the approach bands.
        bootstrap: resamples for kappa's 95 % interval (0: none).
        seed: bootstrap seed.
    """
    ref, ours = np.asarray(ref, np.int64), np.asarray(ours, np.int64)

    def block(k: np.ndarray) -> dict[str, Any]:
        po, kp = kappa(ref[k], ours[k])
        out = {"n": int(k.sum()), "reference_success": float(ref[k].mean()) if k.any() else None,
               "our_success": float(ours[k].mean()) if k.any() else None, "agreement": po, "kappa": kp}
        return out

    every = np.ones(len(ref), bool)
    res = block(every)
    res["confusion_reference_ours"] = confusion(ref, ours)
    if bootstrap:
        res["kappa_95ci"] = bootstrap_kappa(ref, ours, bootstrap, seed)
    if widths is not None:
        w = np.asarray(widths)
        res["by_width_between_pads_m"] = {f"{lo:g}-{min(hi, G.MAX_OPENING):g}": block((w >= lo) & (w < hi))
                                          for lo, hi in WIDTH_BANDS}
    if approach_z is not None:
        az = np.asarray(approach_z)
        res["by_approach"] = {name: block((az >= lo) & (az <= hi) if hi == 1.0 else (az >= lo) & (az < hi))
                              for name, (lo, hi) in APPROACH_BANDS.items()}
    return res
