"""Grasp representations and exact conversions between them.

* **Pose**: (4, 4) ``obj_from_grasp`` of the Panda hand base, ACRONYM frame (see
  :mod:`grasplab_core.gripper`): x = baseline ``b`` (closing), z = approach ``a``.
* **Contact** (Contact-GraspNet, thesis eq. 4.7): contact ``c`` on one finger pad, approach ``a``,
  baseline ``b`` pointing from ``c`` to the other pad, contact width ``w`` (from ``c`` to the other pad's contact), ``d`` = hand base to
  baseline distance (:data:`~grasplab_core.gripper.PAD_DEPTH`)::

      R = [b, a x b, a],    t = c + w/2 * b - d * a

  The thesis prints ``+ d a``; with ``d`` measured from the base *towards* the pads the base lies
  behind the pads, hence the minus (as in Contact-GraspNet's code). Both agree for ``d -> -d``.
* **GraspNet-1Billion row** (17 floats): ``score, width, height, depth, R (9, row-major),
  t (3), object_id`` with rotation columns approach (x), width direction (y), height (z) and
  translation at the grasp point, the fingertips ``depth`` beyond it along the approach.
"""

from __future__ import annotations

import numpy as np

from grasplab_core.gripper import PAD_DEPTH, TIP_DEPTH

GRASPNET_ROW = 17
GRASPNET_HEIGHT = 0.02
"""Default GraspNet gripper height, m."""
GRASPNET_DEPTH = 0.02
"""Default GraspNet depth used when converting a Panda pose (fingertips 2 cm past the grasp point), m."""


def normalize(v: np.ndarray, axis: int = -1) -> np.ndarray:
    """Unit vectors along ``axis`` (zero vectors stay zero)."""
    n = np.linalg.norm(v, axis=axis, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def gram_schmidt(approach: np.ndarray, baseline: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormalise (a, b) as Contact-GraspNet does (eq. 4.8-4.9): b unit, a made orthogonal to b.

    Args:
        approach: (..., 3) approach vectors.
        baseline: (..., 3) baseline vectors.

    Returns:
        (a, b), each (..., 3), unit and orthogonal.
    """
    b = normalize(baseline)
    a = approach - np.sum(approach * b, axis=-1, keepdims=True) * b
    return normalize(a), b


def pose_from_contact(contact: np.ndarray, approach: np.ndarray, baseline: np.ndarray,
                      contact_width: np.ndarray | float, depth: float = PAD_DEPTH) -> np.ndarray:
    """Hand-base poses from contact representations (eq. 4.7).

    Args:
        contact: (..., 3) contact point on one pad.
        approach: (..., 3) unit approach ``a``.
        baseline: (..., 3) unit baseline ``b`` from ``contact`` towards the other pad, ``b . a = 0``.
        contact_width: (...) distance from ``contact`` to the other pad's contact along ``b``, m
            (the hand's centre lies halfway; not the gripper opening it is checked with).
        depth: base to baseline distance, m.

    Returns:
        (..., 4, 4) poses in the frame of the inputs.
    """
    c, a, b = (np.asarray(x, dtype=np.float64) for x in (contact, approach, baseline))
    w = np.asarray(contact_width, dtype=np.float64)[..., None]
    out = np.zeros((*c.shape[:-1], 4, 4))
    out[..., :3, 0] = b
    out[..., :3, 1] = np.cross(a, b)
    out[..., :3, 2] = a
    out[..., :3, 3] = c + w / 2 * b - depth * a
    out[..., 3, 3] = 1.0
    return out


def contact_from_pose(pose: np.ndarray, contact_width: np.ndarray | float, depth: float = PAD_DEPTH
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`pose_from_contact` with the contact on the -x pad.

    Args:
        pose: (..., 4, 4) hand-base poses.
        contact_width: (...) distance between the two contacts, m.

    Returns:
        contact (..., 3), approach (..., 3), baseline (..., 3).
    """
    pose = np.asarray(pose, dtype=np.float64)
    w = np.asarray(contact_width, dtype=np.float64)[..., None]
    b = pose[..., :3, 0]
    a = pose[..., :3, 2]
    c = pose[..., :3, 3] + depth * a - w / 2 * b
    return c, a, b


def pose_to_graspnet(pose: np.ndarray, opening: np.ndarray | float, score: np.ndarray | float = 1.0,
                     object_id: np.ndarray | float = -1, depth: float = GRASPNET_DEPTH,
                     height: float = GRASPNET_HEIGHT) -> np.ndarray:
    """Panda hand-base poses -> GraspNet-1Billion grasp rows.

    The GraspNet translation is put ``depth`` behind the Panda fingertips along the approach, so
    that both representations put the fingertips at the same place.

    Args:
        pose: (n, 4, 4) poses (any frame; the rows come out in the same frame).
        opening: (n,) or scalar gripper opening, m (the rows' width column).
        score: (n,) or scalar confidence.
        object_id: (n,) or scalar object id.
        depth: GraspNet depth, m.
        height: GraspNet height, m.

    Returns:
        (n, 17) float64 rows.
    """
    pose = np.asarray(pose, dtype=np.float64).reshape(-1, 4, 4)
    n = len(pose)
    rot = pose[:, :3, [2, 0, 1]]  # approach, closing, height = a, b, a x b
    a = pose[:, :3, 2]
    t = pose[:, :3, 3] + (TIP_DEPTH - depth) * a
    out = np.zeros((n, GRASPNET_ROW))
    out[:, 0] = score
    out[:, 1] = opening
    out[:, 2] = height
    out[:, 3] = depth
    out[:, 4:13] = rot.reshape(n, 9)
    out[:, 13:16] = t
    out[:, 16] = object_id
    return out


def graspnet_to_pose(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """GraspNet-1Billion grasp rows -> Panda hand-base poses (inverse of :func:`pose_to_graspnet`).

    Args:
        rows: (n, 17) rows.

    Returns:
        poses (n, 4, 4), openings (n,) m (the rows' width column), scores (n,).

    Raises:
        ValueError: on a wrong shape.
    """
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2 or rows.shape[1] != GRASPNET_ROW:
        raise ValueError(f"GraspNet grasp rows must have shape (n, 17), got {rows.shape}")
    n = len(rows)
    rot = rows[:, 4:13].reshape(n, 3, 3)
    pose = np.zeros((n, 4, 4))
    pose[:, :3, 0] = rot[:, :, 1]
    pose[:, :3, 1] = rot[:, :, 2]
    pose[:, :3, 2] = rot[:, :, 0]
    a = rot[:, :, 0]
    pose[:, :3, 3] = rows[:, 13:16] - (TIP_DEPTH - rows[:, 3:4]) * a
    pose[:, 3, 3] = 1.0
    return pose, rows[:, 1].copy(), rows[:, 0].copy()


def transform_points(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply (4, 4) or (..., 4, 4) transforms to (..., n, 3) points."""
    t = np.asarray(transform)
    return points @ np.swapaxes(t[..., :3, :3], -1, -2) + t[..., None, :3, 3]


def invert_transform(transform: np.ndarray) -> np.ndarray:
    """Inverse of rigid (..., 4, 4) transforms."""
    t = np.asarray(transform, dtype=np.float64)
    out = np.zeros_like(t)
    rt = np.swapaxes(t[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -(rt @ t[..., :3, 3:4])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a quaternion ``(w, x, y, z)`` (normalised here; GraspNet's annotation order)."""
    w, x, y, z = np.asarray(q, np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


TRUST_ANGLE = 0.261
"""The perturbation trust region's rotation bound, rad (thesis §4.3.4: COL's perturbations, U[0, 0.261];
the refinement's tries, §4.3.2)."""
TRUST_TRANSLATION = 0.02
"""The perturbation trust region's translation bound, m (U[0, 0.02])."""
PIVOTS = ("centre", "hand")
"""Where a perturbation turns a grasp: about the grasp centre (midway between the pads) or the hand base."""


def perturbation_motions(poses: np.ndarray, rng: np.random.Generator, max_angle: float = TRUST_ANGLE,
                         max_translation: float = TRUST_TRANSLATION) -> np.ndarray:
    """(n, 4, 4) motions ``M`` (perturbed = ``M @ pose``, the frame of ``poses``) of the trust-region rule.

    Each grasp turns by U[0, ``max_angle``] about a uniform random axis through its centre (midway
    between the finger pads, :data:`~grasplab_core.gripper.PAD_DEPTH` along the approach) and moves by
    U[0, ``max_translation``] in a uniform random direction; so its centre moves at most
    ``max_translation``. Draws, per grasp in order: the axis, the angle, the direction, the length.
    """
    from grasplab_core.sampling import random_rotations

    n = len(poses)
    centre = transform_points(poses, np.array([[0.0, 0.0, PAD_DEPTH]]))[:, 0]
    rot = random_rotations(n, max_angle, rng)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d *= rng.uniform(0.0, max_translation, size=(n, 1))
    m = np.zeros((n, 4, 4))
    m[:, :3, :3] = rot
    m[:, :3, 3] = centre + d - (rot @ centre[:, :, None])[:, :, 0]
    m[:, 3, 3] = 1.0
    return m


def perturb(poses: np.ndarray, rng: np.random.Generator, max_angle: float = TRUST_ANGLE,
            max_translation: float = TRUST_TRANSLATION, pivot: str = "centre") -> np.ndarray:
    """(n, 4, 4) perturbed copies of (n, 4, 4) poses within the trust region.

    ``pivot`` 'centre': :func:`perturbation_motions` applied; 'hand': turned about the hand base
    (``R P, t + d``: the pads swing by up to ~0.1 m x angle), the same draws.
    """
    if pivot not in PIVOTS:
        raise ValueError(f"pivot {pivot!r}: one of {PIVOTS}")
    if pivot == "centre":
        return perturbation_motions(poses, rng, max_angle, max_translation) @ poses
    from grasplab_core.sampling import random_rotations

    n = len(poses)
    rot = random_rotations(n, max_angle, rng)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d *= rng.uniform(0.0, max_translation, size=(n, 1))
    out = np.array(poses, np.float64)
    out[:, :3, :3] = poses[:, :3, :3] @ rot
    out[:, :3, 3] = poses[:, :3, 3] + d
    return out
