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
                 contacts=np.stack([c, c + wd[:, None] * b], 1), contact_width=wd,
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
                 contact_width=rng.uniform(0.01, 0.08, ng), col_label=rng.integers(0, 2, ng),
                 visible=np.ones(ng, bool), scene_grasp=np.arange(ng))
    else:
        raise ValueError(f"unknown kind {kind!r}")
    return w.commit()


BOX_HALF_EXTENTS = {"box_a": (0.02, 0.03, 0.04), "box_b": (0.01, 0.01, 0.05)}
"""Half extents (m) of the two boxes of :func:`make_scene_tree`, centred on their object frames."""


def box_vertices(half: tuple[float, float, float]) -> np.ndarray:
    """(8, 3) corners of the box ``[-h, h]`` per axis (object frame, m), x fastest."""
    h = np.asarray(half, np.float64)
    return np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], np.float64) * h


_BOX_FACES = np.array([[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6], [0, 1, 4], [1, 5, 4],
                       [2, 6, 3], [3, 6, 7], [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]])


def scene_tree_poses() -> list[list[tuple[str, np.ndarray]]]:
    """Per scene of :func:`make_scene_tree`: (object name, world_from_object (4, 4)) of its objects.

    Scene 0: ``box_a`` turned 90 degrees about z at (0.1, 0, 0.04), ``box_b`` unturned at (0, 0.1, 0.05);
    scene 1: ``box_b`` turned 90 degrees about x at (-0.1, 0, 0.01).
    """
    rz = np.eye(4)
    rz[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    rz[:3, 3] = [0.1, 0.0, 0.04]
    t = np.eye(4)
    t[:3, 3] = [0.0, 0.1, 0.05]
    rx = np.eye(4)
    rx[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    rx[:3, 3] = [-0.1, 0.0, 0.01]
    return [[("box_a", rz), ("box_b", t)], [("box_b", rx)]]


def make_library(lib: str | Path, masses: tuple[float, float] = (0.1, 0.2)) -> Path:
    """``lib/library.zarr`` of the two boxes of :data:`BOX_HALF_EXTENTS` (meshes ``lib/meshes/*.obj``,
    their hashes in its manifest); returns the store's path."""
    lib = Path(lib)
    (lib / "meshes").mkdir(parents=True, exist_ok=True)
    names = list(BOX_HALF_EXTENTS)
    for name in names:
        v = box_vertices(BOX_HALF_EXTENTS[name])
        text = "".join(f"v {a:.17g} {b:.17g} {c:.17g}\n" for a, b, c in v) + "".join(f"f {i + 1} {j + 1} {k + 1}\n"
                                                                          for i, j, k in _BOX_FACES)
        (lib / "meshes" / f"{name}.obj").write_text(text)
    n = len(names)
    ext = np.array([2 * np.asarray(BOX_HALF_EXTENTS[k]) for k in names])
    meshes = [f"meshes/{k}.obj" for k in names]
    w = StoreWriter(lib / "library.zarr", "library", overwrite=True, external=meshes)
    w.append("objects", name=names, split=["seen"] * n, source=["test"] * n, mesh_path=meshes, hull_path=[""] * n,
             scale=np.ones(n), mass=np.asarray(masses, np.float64), density=np.full(n, 150.0), friction=np.ones(n),
             volume=ext.prod(1), com=np.zeros((n, 3)), inertia=np.tile(np.eye(3) * 1e-4, (n, 1, 1)), extents=ext,
             n_vertices=np.full(n, 8), n_hulls=np.zeros(n, int), stable_pose_ends=np.arange(1, n + 1))
    w.append("stable_poses", support_from_object=np.tile(np.eye(4), (n, 1, 1)), probability=np.ones(n))
    return w.commit()


def make_scene_tree(root: str | Path) -> dict[str, Path]:
    """A views -> scenes -> library tree as datagen lays it out (``root/lib``, ``root/ds/scenes.zarr``,
    ``root/v.zarr``), with the poses of :func:`scene_tree_poses` and references as datagen records them.

    Returns:
        ``{"library", "scenes", "views"}`` -> store paths.
    """
    from grasplab_core.store import reference

    root = Path(root)
    lib = make_library(root / "lib")
    scenes = scene_tree_poses()
    names = list(BOX_HALF_EXTENTS)
    w = StoreWriter(root / "ds" / "scenes.zarr", "scenes",
                    attrs={"variant": "test", "library": str((root / "lib").resolve()),
                           "references": {"library": reference(lib)}})
    n = len(scenes)
    support = np.tile(np.eye(4), (n, 1, 1))
    support[:, 2, 3] = -0.01
    w.append("scenes", support_extents=np.tile([0.5, 0.4, 0.02], (n, 1)), world_from_support=support,
             seed=np.arange(n), object_ends=np.cumsum([len(s) for s in scenes]), grasp_ends=np.zeros(n, int))
    objs = [o for s in scenes for o in s]
    w.append("scene_objects", object_index=[names.index(k) for k, _ in objs], object_name=[k for k, _ in objs],
             world_from_object=np.stack([p for _, p in objs]))
    sc = w.commit()
    d = {"H": 4, "W": 5, "N": 6}
    w = StoreWriter(root / "v.zarr", "views", dims=d,
                    attrs={"scenes_store": str(sc.resolve()), "references": {"scenes": reference(sc)}})
    cams = np.tile(np.eye(4), (n, 1, 1))
    cams[:, 2, 3] = 0.6
    w.append("views", scene_index=np.arange(n), depth=np.full((n, 4, 5), 0.6), segmentation=np.full((n, 4, 5), -1),
             intrinsics=np.tile(np.array([[5.0, 0, 2], [0, 5, 1.5], [0, 0, 1]]), (n, 1, 1)), world_from_cam=cams,
             points=np.zeros((n, 6, 3)), point_instance=np.full((n, 6), -1), point_grasp=np.full((n, 6), -1),
             grasp_ends=np.zeros(n, int))
    return {"library": lib, "scenes": sc, "views": w.commit()}
