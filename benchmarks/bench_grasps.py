"""Benchmark: object-grasp sampling and physics labelling per core, and label determinism.

Writes reports/bench_grasps.json. Ratios are measured in this process against baselines run on
the same inputs: the BVH-reusing collision check vs rebuilding the BVHs per pose (what a naive
per-grasp trimesh/fcl check does), and 32 grasps per pybullet world vs one grasp per world.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import trimesh
from grasplab_core import gripper as G
from grasplab_datagen.grasps.physics import PhysicsConfig, ShakeSimulator
from grasplab_datagen.grasps.sampling import GripperCollider, _bvh, sample_antipodal
from grasplab_datagen.objects.repair import repair_mesh
from grasplab_datagen.objects.sources import pybullet_data_dir


def main(out: str = "reports/bench_grasps.json") -> None:
    import fcl

    m = trimesh.load(pybullet_data_dir() / "random_urdfs/000/000.obj", force="mesh")
    m.apply_scale(0.015)
    mesh, _ = repair_mesh(m)
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.objects.library import convex_hulls

    hulls = [h.vertices for h in convex_hulls(mesh, LibraryConfig())]
    rep: dict = {"object": "random_000", "vertices": len(mesh.vertices)}

    t = time.perf_counter()
    s = sample_antipodal(mesh.vertices, mesh.faces, 500, seed=0)
    rep["sampled_per_second"] = len(s.obj_from_grasp) / (time.perf_counter() - t)

    poses = s.obj_from_grasp[:200]
    col = GripperCollider(mesh.vertices, mesh.faces)
    t = time.perf_counter()
    a = col.collides(poses)
    reuse = time.perf_counter() - t
    grip = G.collision_mesh()
    t = time.perf_counter()
    b = []
    for p in poses:  # naive: build both BVHs for every pose
        o1 = fcl.CollisionObject(_bvh(mesh.vertices, mesh.faces), fcl.Transform())
        o2 = fcl.CollisionObject(_bvh(grip.vertices, grip.faces), fcl.Transform(p[:3, :3], p[:3, 3]))
        b.append(fcl.collide(o1, o2, fcl.CollisionRequest(), fcl.CollisionResult()) > 0)
    naive = time.perf_counter() - t
    assert a.tolist() == b
    rep["collision_checks_per_second"] = len(poses) / reuse
    rep["collision_speedup_vs_rebuilding_bvh"] = naive / reuse

    sim_poses = s.obj_from_grasp[:64]
    t = time.perf_counter()
    with ShakeSimulator(hulls, 0.02, mesh.center_mass, 1.0) as sim:
        r1 = sim.label(sim_poses)
    batched = time.perf_counter() - t
    t = time.perf_counter()
    with ShakeSimulator(hulls, 0.02, mesh.center_mass, 1.0, PhysicsConfig(batch=1)) as sim:
        sim.label(sim_poses[:16])
    single = (time.perf_counter() - t) * 4
    with ShakeSimulator(hulls, 0.02, mesh.center_mass, 1.0) as sim:
        r2 = sim.label(sim_poses)
    rep["simulated_per_second"] = len(sim_poses) / batched
    rep["simulation_speedup_batched_vs_one_per_world"] = single / batched
    rep["same_labels_twice"] = bool(np.array_equal(r1.success, r2.success))
    rep["success_rate"] = float(r1.success.mean())
    rep["projected_hours_embedded_library_2000_per_object"] = 1000 * 2000 * (
        1 / rep["sampled_per_second"] + 1 / rep["simulated_per_second"]) / 3600
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(json.dumps(rep, indent=2))
    print(json.dumps(rep, indent=2))


if __name__ == "__main__":
    main(*sys.argv[1:])
