"""The Franka Panda parallel-jaw gripper, shared by every package.

Frame (ACRONYM / Contact-GraspNet hand frame, all lengths in metres): origin at the hand base,
``z`` = approach, ``x`` = closing direction (left finger at +x), ``y = z x x``. Fingertips lie at
``z = TIP_DEPTH``; the finger-pad centre line (the "baseline") at ``z = PAD_DEPTH``.

Three models of the same hand:

* :func:`collision_mesh` -- the real hand and finger collision meshes of ``pybullet_data/franka_panda``,
  shipped with this package (``grasplab_core/data/panda``, Apache 2.0, see its ``NOTICE.md``; needs
  trimesh), at a given opening;
* :func:`fork_mesh` -- the simplified "fork" of thesis §4.1.2.5 (Fig. 4.5): four boxes,
  32 vertices, 0.1 m finger opening, used for contact computation and the gripper cloud;
* :data:`CONTROL_POINTS` -- the 5 points of Contact-GraspNet's ADD-S loss (Fig. 4.3).
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from grasplab_core.errors import GrasplabError
from grasplab_core.sampling import farthest_point_sampling, rng_from, sample_triangles

MAX_OPENING = 0.08
"""Opening of the real Panda hand (two fingers at 0.04 m each), m."""
FORK_OPENING = 0.1
"""Finger opening of the simplified fork (thesis §4.1.2.5), m."""
PAD_DEPTH = 0.1034
"""Hand base to finger-pad centre line along the approach (``d`` of eq. 4.7), m."""
TIP_DEPTH = 0.112204
"""Hand base to fingertips along the approach, m."""
FINGER_BASE_DEPTH = 0.0584
"""Hand base to the finger joints (where the fingers start), m."""
FINGER_THICKNESS = 0.02
"""Finger size along the hand's y axis (fork model), m."""
FORK_FINGER_WIDTH = 0.01
"""Finger size along the closing axis (fork model), m."""

CONTROL_POINTS = np.array(
    [
        [0.0, 0.0, 0.0],
        [0.052687, -0.00006, 0.075274],
        [-0.052687, 0.00006, 0.075274],
        [0.052687, -0.00006, 0.105274],
        [-0.052687, 0.00006, 0.105274],
    ]
)
"""(5, 3) Contact-GraspNet ADD-S control points in the hand frame (base, two finger bases, two tips)."""

CONTROL_POINTS_SYMMETRIC = CONTROL_POINTS[[0, 2, 1, 4, 3]]
"""(5, 3) the same points with the fingers swapped (the grasp rotated 180 degrees about z)."""


def finger_pad_centres(opening: float | np.ndarray = MAX_OPENING) -> np.ndarray:
    """Finger-pad centres of a gripper opened to ``opening``.

    Args:
        opening: scalar or (n,) gripper opening in m.

    Returns:
        (2, 3) or (n, 2, 3) points in the hand frame: left (+x) then right (-x), at ``z = PAD_DEPTH``.
    """
    w = np.asarray(opening, dtype=np.float64)
    out = np.zeros((*w.shape, 2, 3))
    out[..., 0, 0] = w / 2
    out[..., 1, 0] = -w / 2
    out[..., :, 2] = PAD_DEPTH
    return out


def _box(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (8, 3) and outward triangles (12, 3) of an axis-aligned box."""
    v = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    f = np.array([
        [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # x-, x+
        [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # y-, y+
        [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # z-, z+
    ])
    return v, f


def fork_boxes(opening: float = FORK_OPENING) -> np.ndarray:
    """The fork as four axis-aligned boxes (left finger, right finger, crossbar, stem).

    Returns:
        (4, 2, 3) array of (lower, upper) corners in the hand frame, m.
    """
    h = FINGER_THICKNESS / 2
    fw = FORK_FINGER_WIDTH
    o = opening / 2
    return np.array([
        [[o, -h, FINGER_BASE_DEPTH], [o + fw, h, TIP_DEPTH]],
        [[-o - fw, -h, FINGER_BASE_DEPTH], [-o, h, TIP_DEPTH]],
        [[-o - fw, -h, FINGER_BASE_DEPTH - fw], [o + fw, h, FINGER_BASE_DEPTH]],
        [[-fw / 2, -h, 0.0], [fw / 2, h, FINGER_BASE_DEPTH - fw]],
    ])


def fork_mesh_arrays(opening: float = FORK_OPENING) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (32, 3) and triangles (48, 3) of the fork, hand frame, m."""
    verts, faces = [], []
    for i, (lo, hi) in enumerate(fork_boxes(opening)):
        v, f = _box(lo, hi)
        verts.append(v)
        faces.append(f + 8 * i)
    return np.concatenate(verts), np.concatenate(faces)


def fork_mesh(opening: float = FORK_OPENING) -> Any:
    """The fork as a ``trimesh.Trimesh`` (needs trimesh)."""
    trimesh = _trimesh()
    v, f = fork_mesh_arrays(opening)
    return trimesh.Trimesh(v, f, process=False)


def gripper_points(n: int = 2000, opening: float = FORK_OPENING, seed: int | np.random.Generator | None = 0,
                   oversample: int = 8) -> np.ndarray:
    """A point cloud of the fork surface by farthest point sampling (thesis §4.3.3: 2000 points).

    Args:
        n: number of points.
        opening: fork opening, m.
        seed: seed or generator for the dense surface sample.
        oversample: dense samples per output point before FPS.

    Returns:
        (n, 3) float32 points in the hand frame, m.
    """
    rng = rng_from(seed)
    v, f = fork_mesh_arrays(opening)
    pts, _ = sample_triangles(v[f], n * oversample, rng)
    keep = farthest_point_sampling(pts, n, seed=rng)
    return pts[keep].astype(np.float32)


def _trimesh() -> Any:
    try:
        import trimesh
    except ImportError:  # pragma: no cover - exercised only without the extra
        raise GrasplabError("the gripper meshes need trimesh: pip install 'grasplab-core[meshes]'") from None
    return trimesh


PANDA_MESHES = Path(__file__).parent / "data" / "panda"
"""The Panda collision meshes (``hand.obj``, ``finger.obj``) and their licence, package data of core."""


def panda_mesh_dir() -> Path:
    """Folder of the Panda collision meshes ``hand.obj`` and ``finger.obj`` (URDF frames, m).

    Raises:
        GrasplabError: when the installed package lacks them (a broken install).
    """
    missing = [n for n in ("hand.obj", "finger.obj") if not (PANDA_MESHES / n).is_file()]
    if missing:
        raise GrasplabError(f"grasplab-core is installed without its Panda meshes ({', '.join(missing)} missing "
                            f"in {PANDA_MESHES}): reinstall it (pip install --force-reinstall grasplab-core)")
    return PANDA_MESHES


@lru_cache(maxsize=8)
def _collision_parts(opening: float) -> tuple[Any, Any, Any]:
    trimesh = _trimesh()
    d = panda_mesh_dir()
    hand = trimesh.load(d / "hand.obj", force="mesh")
    finger = trimesh.load(d / "finger.obj", force="mesh")
    for m in (hand, finger):
        m.merge_vertices(merge_tex=True, merge_norm=True)
    # URDF frames: fingers slide along y. A +90 degree turn about z makes them slide along x and
    # puts the hand exactly on ACRONYM's franka_gripper_collision_mesh.stl (a -90 degree turn gives
    # the same outline turned 180 degrees: 1.9 mm mean surface distance to ACRONYM's mesh).
    # The URDF's -y finger then lands at +x: it is the "left" finger.
    to_acronym = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 0, 1])
    q = opening / 2
    left = finger.copy()
    left.apply_transform(trimesh.transformations.translation_matrix([0, -q, FINGER_BASE_DEPTH])
                         @ trimesh.transformations.rotation_matrix(np.pi, [0, 0, 1]))
    right = finger.copy()
    right.apply_transform(trimesh.transformations.translation_matrix([0, q, FINGER_BASE_DEPTH]))
    for m in (hand, left, right):
        m.apply_transform(to_acronym)
    return hand, left, right


def collision_mesh(opening: float = MAX_OPENING) -> Any:
    """The real Panda hand + fingers collision mesh at ``opening`` (trimesh.Trimesh, hand frame).

    The fingers' inner faces lie at ``x = +-opening / 2``.
    """
    trimesh = _trimesh()
    if not 0.0 <= opening <= MAX_OPENING + 1e-9:
        raise GrasplabError(f"Panda opening {opening} m outside [0, {MAX_OPENING}]")
    return trimesh.util.concatenate([p.copy() for p in _collision_parts(float(opening))])


def collision_parts(opening: float = MAX_OPENING) -> tuple[Any, Any, Any]:
    """(hand, left finger, right finger) collision meshes at ``opening`` (copies, hand frame)."""
    return tuple(p.copy() for p in _collision_parts(float(opening)))  # type: ignore[return-value]


def closing_region(opening: float = MAX_OPENING) -> np.ndarray:
    """The box swept by the finger pads while closing: (2, 3) lower/upper corners, hand frame, m."""
    h = FINGER_THICKNESS / 2
    return np.array([[-opening / 2, -h, FINGER_BASE_DEPTH], [opening / 2, h, TIP_DEPTH]])
