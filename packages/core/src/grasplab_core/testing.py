"""Tiny synthetic stores for tests of any package (no datagen needed), seeded and a few KB.

The content is geometrically consistent (rigid transforms, ends that add up) but not physical.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from grasplab_core.grasps import pose_from_contact
from grasplab_core.sampling import random_rotations, rng_from
from grasplab_core.store import StoreWriter


def _poses(n: int, rng: np.random.Generator) -> np.ndarray:
    out = np.tile(np.eye(4), (n, 1, 1))
    out[:, :3, :3] = random_rotations(n, np.pi, rng)
    out[:, :3, 3] = rng.uniform(-0.3, 0.3, size=(n, 3))
    return out


def make_tiny_store(path: str | Path, kind: str, seed: int = 0, n: int = 3,
                    dims: dict[str, int] | None = None) -> Path:
    """Write a small valid store of ``kind`` with ``n`` top-level rows and return its path."""
    rng = rng_from(seed)
    if kind == "library":
        w = StoreWriter(path, "library")
        counts = rng.integers(1, 4, size=n)
        w.append("objects", name=[f"obj_{i}" for i in range(n)], split=["seen"] * n,
                 source=["test"] * n, mesh_path=[f"meshes/obj_{i}.obj" for i in range(n)],
                 hull_path=[""] * n, scale=np.ones(n), mass=rng.uniform(0.05, 0.5, n),
                 density=np.full(n, 150.0), friction=np.ones(n), volume=rng.uniform(1e-5, 1e-4, n),
                 com=rng.normal(size=(n, 3)) * 0.01, inertia=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
                 extents=rng.uniform(0.02, 0.1, (n, 3)), n_vertices=np.full(n, 100),
                 n_hulls=np.zeros(n, int), stable_pose_ends=np.cumsum(counts))
        p = int(counts.sum())
        w.append("stable_poses", support_from_object=_poses(p, rng), probability=np.full(p, 1.0))
    elif kind == "scenes":
        w = StoreWriter(path, "scenes")
        k = rng.integers(2, 4, size=n)
        g = rng.integers(2, 6, size=n)
        w.append("scenes", support_extents=np.tile([0.6, 0.6, 0.6], (n, 1)),
                 world_from_support=np.tile(np.eye(4), (n, 1, 1)), seed=np.arange(n),
                 object_ends=np.cumsum(k), grasp_ends=np.cumsum(g))
        nk, ng = int(k.sum()), int(g.sum())
        w.append("scene_objects", object_index=rng.integers(0, 3, nk), object_name=["obj"] * nk,
                 world_from_object=_poses(nk, rng))
        c = rng.uniform(-0.2, 0.2, (ng, 3))
        a = np.tile([0, 0, -1.0], (ng, 1))
        b = np.tile([1.0, 0, 0], (ng, 1))
        wd = rng.uniform(0.01, 0.08, ng)
        lab = rng.integers(0, 2, ng)
        w.append("grasps", world_from_grasp=pose_from_contact(c, a, b, wd),
                 contacts=np.stack([c, c + wd[:, None] * b], 1), width=wd,
                 scene_object=np.zeros(ng, int), object_grasp=np.arange(ng),
                 physics_success=np.ones(ng, bool), collision_free=lab == 0, col_label=lab,
                 col_kind=lab, source_grasp=np.full(ng, -1))
    elif kind == "views":
        d = {"H": 8, "W": 10, "N": 16, **(dims or {})}
        w = StoreWriter(path, "views", dims=d)
        g = rng.integers(1, 4, size=n)
        ng = int(g.sum())
        w.append("views", scene_index=np.arange(n), depth=rng.uniform(0.5, 1.0, (n, d["H"], d["W"])),
                 segmentation=rng.integers(-1, 3, (n, d["H"], d["W"])),
                 intrinsics=np.tile(np.array([[10.0, 0, 5], [0, 10, 4], [0, 0, 1]]), (n, 1, 1)),
                 world_from_cam=_poses(n, rng), points=rng.normal(size=(n, d["N"], 3)),
                 point_instance=rng.integers(-1, 3, (n, d["N"])),
                 point_grasp=np.stack([rng.integers(-1, gi, d["N"]) for gi in g]), grasp_ends=np.cumsum(g))
        w.append("view_grasps", cam_from_grasp=_poses(ng, rng), contacts=rng.normal(size=(ng, 2, 3)),
                 width=rng.uniform(0.01, 0.08, ng), col_label=rng.integers(0, 2, ng),
                 visible=np.ones(ng, bool), scene_grasp=np.arange(ng))
    else:
        raise ValueError(f"unknown kind {kind!r}")
    return w.commit()
