"""Antipodal grasp candidates for the Franka Panda, the ACRONYM way (thesis §3.3).

For a random surface point ``p`` with outward normal ``n``, the chord is the whole extent of the
object on the line through ``p`` along ``-n``: ``q`` is the *farthest* surface point on that line
behind ``p`` (ACRONYM's sampler; GraspDataGen's re-implementation of it casts the ray from far
behind the object back towards ``p``). On a mug, a point on the outer wall therefore gives a grasp
across the whole mug, not a pinch of the wall; pinches come from points on the rim and the inside.
The Panda is centred on the chord (closing axis ``b = (q - p) / |q - p|``) with the chord on the
line at depth :attr:`SamplingConfig.depth` of the hand frame (ACRONYM's files: 0.100 m), rolled
about ``b`` by a uniform random angle (the approach ``a`` is any unit vector orthogonal to ``b``).
A candidate is kept when

1. the chord fits the opening (``|q - p| < MAX_OPENING``),
2. the real Panda collision mesh (fingers open at 0.08 m) does not collide with the object
   (python-fcl, both BVHs built once and reused for every pose), and
3. the object reaches into the closing volume between the finger pads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.collision import bvh_model
from grasplab_core.grasps import invert_transform, transform_points
from grasplab_core.sampling import rng_from, sample_triangles


@dataclass(frozen=True)
class SamplingConfig:
    """Constants of the sampler (all lengths in m).

    Attributes:
        max_width: widest chord accepted (the Panda opening).
        depth: hand base to the chord along the approach, m. 0.100 m is where ACRONYM's FleX-labelled
            grasps put the sampled chord: on the mug and the table of ACRONYM's examples the line at
            this depth halves the object's extent for 74-79 % of the grasps, more than at any other
            depth (0.1034 m, the pad centre line: 51 %), and always meets the object.
        depth_jitter: the chord then shifted along the approach by U[-j, j] (ACRONYM: 0).
        min_inside_points: object surface points that must lie in the closing volume.
        batch: candidates drawn per round.
        max_rounds: bound on rounds before giving up (reported).
    """

    max_width: float = G.MAX_OPENING
    depth: float = 0.1
    depth_jitter: float = 0.0
    min_inside_points: int = 5
    batch: int = 1024
    max_rounds: int = 40


class GripperCollider:
    """The Panda collision mesh against one object, with BVHs built once (python-fcl).

    Args:
        vertices: (V, 3) object vertices, object frame, m.
        faces: (F, 3) triangles.
        opening: finger opening of the gripper model, m.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, opening: float = G.MAX_OPENING) -> None:
        import fcl

        grip = G.collision_mesh(opening)
        self._obj = fcl.CollisionObject(bvh_model(vertices, faces), fcl.Transform())
        self._grip_geom = bvh_model(np.asarray(grip.vertices), np.asarray(grip.faces))
        self._grip = fcl.CollisionObject(self._grip_geom, fcl.Transform())
        self._req = fcl.CollisionRequest()

    def collides(self, obj_from_grasp: np.ndarray) -> np.ndarray:
        """(n,) bool: whether the gripper at each (n, 4, 4) pose intersects the object."""
        import fcl

        out = np.zeros(len(obj_from_grasp), dtype=bool)
        for i, t in enumerate(obj_from_grasp):  # fcl has no batched query; the BVHs are reused
            self._grip.setTransform(fcl.Transform(t[:3, :3], t[:3, 3]))
            out[i] = fcl.collide(self._grip, self._obj, self._req, fcl.CollisionResult()) > 0
        return out


def _perpendicular(b: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Unit vectors orthogonal to each unit ``b`` (n, 3), rotated by ``angle`` (n,) about ``b``."""
    helper = np.where(np.abs(b[:, [0]]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    u = np.cross(b, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(b, u)
    return np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * v


def poses_from_chords(p: np.ndarray, q: np.ndarray, roll: np.ndarray, depth: np.ndarray | float) -> np.ndarray:
    """Panda poses centred on chords ``p -> q``.

    Args:
        p, q: (n, 3) chord ends, object frame.
        roll: (n,) rotation of the approach about the closing axis, rad.
        depth: (n,) or scalar hand base to chord midpoint along the approach, m.

    Returns:
        (n, 4, 4) ``obj_from_grasp``: x along ``q - p``, the chord midpoint at ``(0, 0, depth)``
        of the hand frame.
    """
    b = q - p
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    a = _perpendicular(b, roll)
    mid = 0.5 * (p + q)
    out = np.zeros((len(p), 4, 4))
    out[:, :3, 0] = b
    out[:, :3, 1] = np.cross(a, b)
    out[:, :3, 2] = a
    out[:, :3, 3] = mid - np.broadcast_to(np.asarray(depth, np.float64), (len(p),))[:, None] * a
    out[:, 3, 3] = 1.0
    return out


@dataclass
class SampleResult:
    """Antipodal candidates of one object.

    Attributes:
        obj_from_grasp: (n, 4, 4) hand-base poses, object frame.
        chord_width: (n,) chord length (object width between the contacts), m.
        contacts: (n, 2, 3) chord ends, object frame.
        tries: candidates drawn in total.
        rejected: counts by reason ('too_wide', 'no_chord', 'collision', 'empty').
    """

    obj_from_grasp: np.ndarray
    chord_width: np.ndarray
    contacts: np.ndarray
    tries: int
    rejected: dict[str, int]


def sample_antipodal(vertices: np.ndarray, faces: np.ndarray, n: int, seed: int | np.random.Generator | None = 0,
                     cfg: SamplingConfig | None = None) -> SampleResult:
    """Sample up to ``n`` collision-free antipodal Panda grasps on a watertight mesh.

    Args:
        vertices: (V, 3) vertices, object frame, m.
        faces: (F, 3) triangles with outward normals.
        n: candidates wanted.
        seed: seed or generator.
        cfg: sampler constants.

    Returns:
        A :class:`SampleResult` with at most ``n`` grasps (fewer when ``max_rounds`` ran out).
    """
    import open3d as o3d

    cfg = cfg or SamplingConfig()
    rng = rng_from(seed)
    v = np.asarray(vertices, np.float64)
    f = np.asarray(faces, np.int64)
    tri = v[f]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(normals, axis=1)
    normals /= np.maximum(2 * area, 1e-30)[:, None]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
    collider = GripperCollider(v, f)
    surf, _ = sample_triangles(tri, 4000, rng)
    reach = 2.0 * float(np.linalg.norm(np.ptp(v, axis=0))) + 1.0
    region = G.closing_region(G.MAX_OPENING)
    kept_pose, kept_w, kept_c = [], [], []
    rejected = {"no_chord": 0, "too_wide": 0, "collision": 0, "empty": 0}
    tries, have = 0, 0
    for _ in range(cfg.max_rounds):
        if have >= n:
            break
        m = cfg.batch
        tries += m
        p, fi = sample_triangles(tri, m, rng)
        nrm = normals[fi]
        # from far behind p back along +n: the first hit is the farthest surface behind p
        origin = p - reach * nrm
        rays = np.concatenate([origin, nrm], axis=1).astype(np.float32)
        hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(np.float64)
        width = reach - hit
        ok = np.isfinite(hit) & (width > 1e-4)
        rejected["no_chord"] += int((~ok).sum())
        q = p - np.where(ok, width, 0)[:, None] * nrm
        wide = ok & (width >= cfg.max_width)
        rejected["too_wide"] += int(wide.sum())
        ok &= ~wide
        if not ok.any():
            continue
        p, q, width = p[ok], q[ok], width[ok]
        k = len(p)
        roll = rng.uniform(0, 2 * np.pi, k)
        depth = cfg.depth + (rng.uniform(-cfg.depth_jitter, cfg.depth_jitter, k) if cfg.depth_jitter else 0.0)
        poses = poses_from_chords(p, q, roll, depth)
        inside = _count_inside(poses, surf, region)
        empty = inside < cfg.min_inside_points
        rejected["empty"] += int(empty.sum())
        sel = np.flatnonzero(~empty)
        coll = collider.collides(poses[sel])
        rejected["collision"] += int(coll.sum())
        sel = sel[~coll]
        kept_pose.append(poses[sel])
        kept_w.append(width[sel])
        kept_c.append(np.stack([p[sel], q[sel]], axis=1))
        have += len(sel)
    pose = np.concatenate(kept_pose)[:n] if kept_pose else np.zeros((0, 4, 4))
    return SampleResult(pose, np.concatenate(kept_w)[:n] if kept_w else np.zeros(0),
                        np.concatenate(kept_c)[:n] if kept_c else np.zeros((0, 2, 3)), tries, rejected)


def _count_inside(obj_from_grasp: np.ndarray, points: np.ndarray, region: np.ndarray, chunk: int = 256) -> np.ndarray:
    """(n,) number of ``points`` inside the closing box of each pose (vectorised, chunked)."""
    out = np.zeros(len(obj_from_grasp), dtype=np.int64)
    for s in range(0, len(obj_from_grasp), chunk):
        local = transform_points(invert_transform(obj_from_grasp[s:s + chunk]), points)
        inside = np.all((local >= region[0]) & (local <= region[1]), axis=2)
        out[s:s + chunk] = inside.sum(axis=1)
    return out
