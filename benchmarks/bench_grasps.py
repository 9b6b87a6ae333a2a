"""Benchmark: object-grasp sampling and the gripper collision check, per core.

Writes reports/bench_grasps.json (through ``_report.write_report``). CPU time of this process,
on the same object and the same poses:

* collision check (150 sampled poses and the same pushed 2 cm into the object): ours
  (:class:`GripperCollider`: python-fcl, object and gripper BVHs built once) against the best realistic alternative, trimesh's ``CollisionManager`` with the object
  added once and ``in_collision_single(gripper, transform)`` per pose; labels must agree. An
  extra row, labelled naive, rebuilds both BVHs for every pose.
* physics labels: not here; ``bench_physics_fidelity.py`` measures the calibrated physics' labels per
  CPU second on ACRONYM's objects (``reports/physics_fidelity.json``), one world per grasp.
* sampling: antipodal candidates per CPU second (an absolute rate; no alternative sampler is
  measured).

The sampling hours for the embedded library are a projection (rate x 1000 objects x 2000 grasps).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402


def _cpu(f):  # noqa: ANN001, ANN202
    t = time.process_time()
    out = f()
    return out, time.process_time() - t


def main(out: str = "reports/bench_grasps.json") -> None:
    import fcl
    import trimesh
    from grasplab_core import gripper as G
    from grasplab_core.collision import bvh_model
    from grasplab_datagen.grasps.sampling import GripperCollider, sample_antipodal
    from grasplab_datagen.objects.repair import repair_mesh
    from grasplab_datagen.objects.sources import pybullet_data_dir

    m = trimesh.load(pybullet_data_dir() / "random_urdfs/000/000.obj", force="mesh")
    m.apply_scale(0.015)
    mesh, _ = repair_mesh(m)
    rep: dict = {"object": "random_urdfs/000 (x 0.015, repaired)", "vertices": len(mesh.vertices),
                 "timing": "CPU seconds of this process"}

    s, secs = _cpu(lambda: sample_antipodal(mesh.vertices, mesh.faces, 500, seed=0))
    rep["sampling"] = {"candidates": len(s.obj_from_grasp), "per_cpu_second": len(s.obj_from_grasp) / secs,
                       "baseline": "none measured (absolute rate)"}

    # the sampler keeps only collision-free poses: add the same poses pushed 2 cm along their approach
    # (into the object), so that the check sees both answers
    pushed = s.obj_from_grasp[:150].copy()
    pushed[:, :3, 3] += 0.02 * pushed[:, :3, 2]
    poses = np.concatenate([s.obj_from_grasp[:150], pushed])
    grip = G.collision_mesh()
    col, build_s = _cpu(lambda: GripperCollider(mesh.vertices, mesh.faces))
    ours, ours_s = _cpu(lambda: col.collides(poses))
    cm = trimesh.collision.CollisionManager()
    cm.add_object("object", trimesh.Trimesh(mesh.vertices, mesh.faces, process=False))  # built once
    ref, ref_s = _cpu(lambda: np.array([cm.in_collision_single(grip, transform=p) for p in poses]))

    def rebuild_both() -> np.ndarray:
        res = []
        for p in poses:
            o1 = fcl.CollisionObject(bvh_model(mesh.vertices, mesh.faces), fcl.Transform())
            o2 = fcl.CollisionObject(bvh_model(grip.vertices, grip.faces), fcl.Transform(p[:3, :3], p[:3, 3]))
            res.append(fcl.collide(o1, o2, fcl.CollisionRequest(), fcl.CollisionResult()) > 0)
        return np.array(res)

    naive, naive_s = _cpu(rebuild_both)
    rep["collision_check"] = {
        "poses": len(poses), "colliding": int(ours.sum()),
        "ours": "GripperCollider: python-fcl, object and gripper BVHs built once",
        "baseline": "trimesh.collision.CollisionManager, object added once, in_collision_single per pose",
        "ours_checks_per_cpu_second": len(poses) / ours_s, "ours_setup_cpu_s": build_s,
        "baseline_checks_per_cpu_second": len(poses) / ref_s,
        "speedup_vs_baseline": ref_s / ours_s,
        "labels_agree_with_baseline": bool(np.array_equal(ours, ref)),
        "naive_extra_row": {"what": "naive: both BVHs rebuilt for every pose (python-fcl)",
                            "checks_per_cpu_second": len(poses) / naive_s, "speedup": naive_s / ours_s,
                            "labels_agree": bool(np.array_equal(ours, naive))},
    }

    rep["projection_embedded_library_2000_per_object_sampling_cpu_hours"] = 1000 * 2000 / rep["sampling"]["per_cpu_second"] / 3600
    write_report(out, rep)
    print(rep)


if __name__ == "__main__":
    main(*sys.argv[1:])
