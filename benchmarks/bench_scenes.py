"""Benchmark: scene generation (ACRONYM-FORK01 / -COL) per core against Contact-GraspNet's check.

Writes reports/bench_scenes.json (through ``_report.write_report``). CPU time of this process:

* whole scenes: ``make_scene`` per variant (composition, candidates, collision filter, labels);
* the collision filter on every candidate grasp of a few whole composed scenes: ours,
  :class:`SceneCollider` (vectorised broad phase + python-fcl on prebuilt BVHs), against the
  best realistic alternative, one trimesh ``CollisionManager`` query per grasp with the scene's
  BVHs built once: ``min_distance_single`` (what Contact-GraspNet's generator calls) and the
  cheaper ``in_collision_single``; the share of labels that agree with ours is reported.

"CGN-style seconds per scene" is that filter measured on whole scenes, not a projection.

Whole scenes and the filter are also timed with the previous collider (``benchmarks/_previous.py``:
a float32 box broad phase and python-fcl on every (grasp, object) pair it leaves), and whole scenes
with the first compiled pass (``_previous.first_compiled_pass``: commit 48555fe's kernels, gripper
built per scene, the per-source perturbation loop; timed alternately with ours, the least CPU time
of ``repeats`` runs each), the grasp arrays of every scene compared for identity.

The library is built once into ``data/bench/`` from the embedded pybullet_data objects (no hulls,
which scenes do not need); each object gets 1000 antipodal grasps, all taken as successful (the
number of successful grasps per ACRONYM object: 2000 sampled at about 50 % success).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _report import write_report  # noqa: E402
from bench_fixtures import library_with_grasps  # noqa: E402


def main(out: str = "reports/bench_scenes.json", n_scenes: int = 6, whole_scenes: int = 2, repeats: int = 3) -> None:
    import _previous
    import trimesh
    from grasplab_core import gripper as G
    from grasplab_datagen.scenes import build
    from grasplab_datagen.scenes.build import ScenesConfig, eligible_objects, make_scene
    from grasplab_datagen.scenes.collide import SceneCollider
    from grasplab_datagen.scenes.compose import compose_scene, support_pose
    from grasplab_datagen.scenes.label import candidate_grasps

    lib, grasps = library_with_grasps(Path("data/bench"))
    rep: dict = {"library": str(lib), "timing": "CPU seconds of this process (one core)"}
    ext = np.array([0.6, 0.6, 0.6])
    wfs = support_pose(ext)
    grip = G.collision_mesh()
    per_variant = {}
    for variant in ("fork01", "col"):
        cfg = ScenesConfig(variant=variant, library=str(lib), grasps=str(grasps), scenes=n_scenes)
        names = eligible_objects(cfg)
        make_scene(cfg, names, 0)  # warm the per-process object cache (as a long run does)
        with _previous.first_compiled_pass():
            make_scene(cfg, names, 0)
        cur = first_s = np.inf
        for _ in range(repeats):  # ours and the first compiled pass alternately, the least CPU time of each
            t = time.process_time()
            res = [make_scene(cfg, names, k) for k in range(n_scenes)]
            cur = min(cur, (time.process_time() - t) / n_scenes)
            with _previous.first_compiled_pass():
                t = time.process_time()
                first = [make_scene(cfg, names, k) for k in range(n_scenes)]
                first_s = min(first_s, (time.process_time() - t) / n_scenes)
        with _previous.previous_scene_collider():
            t = time.process_time()
            prev = [make_scene(cfg, names, k) for k in range(n_scenes)]
            prev_s = (time.process_time() - t) / n_scenes
        def identical(xs: list, ys: list) -> bool:
            return all(set(a["grasps"]) == set(b["grasps"]) and all(
                a["grasps"][f].dtype == b["grasps"][f].dtype and np.array_equal(a["grasps"][f], b["grasps"][f])
                for f in a["grasps"]) for a, b in zip(xs, ys, strict=True))

        same = identical(res, prev)
        st = [r["stats"] for r in res]
        per_variant[variant] = {"cpu_seconds_per_scene": cur,
                                "previous_cpu_seconds_per_scene": prev_s, "speedup_vs_previous": prev_s / cur,
                                "grasps_identical_to_previous": bool(same),
                                "first_compiled_pass_cpu_seconds_per_scene": first_s,
                                "speedup_vs_first_compiled_pass": first_s / cur,
                                "grasps_identical_to_first_compiled_pass": identical(res, first),
                                "wall_split_seconds_per_scene": {
                                    k: float(np.median([x[f"{k}_seconds"] for x in st]))
                                    for k in ("compose", "label", "collide")},
                                "fcl_calls_per_scene": float(np.mean([x["fcl_calls"] for x in st])),
                                "previous_fcl_calls_per_scene": float(np.mean([r["stats"]["fcl_calls"] for r in prev])),
                                "grasps_per_scene": float(np.mean([len(r["grasps"]["contact_width"]) for r in res])),
                                "candidates_per_scene": float(np.mean([r["stats"]["candidates"] for r in res]))}
    rep["ours_whole_scene"] = per_variant
    rep["cpu_split_col_seconds_per_scene"] = _cpu_split(ScenesConfig(variant="col", library=str(lib),
                                                                     grasps=str(grasps), scenes=n_scenes), repeats)
    rep["pool_objects"] = len(names)

    # the collision filter alone, ours vs trimesh's CollisionManager (object BVHs built once, one
    # query per grasp), on EVERY candidate of whole composed scenes: min_distance_single is what
    # Contact-GraspNet's generator calls, in_collision_single the cheaper query of the same manager
    pool = build._LazyPool(str(lib), str(grasps), names)
    cpu = {"ours": 0.0, "previous": 0.0, "in_collision_single": 0.0, "min_distance_single_cgn": 0.0}
    agree_prev = 0
    n_checks, agree_in, agree_md, scenes_cand = 0, 0, 0, []
    for k in range(whole_scenes):
        rng, _ = build.scene_streams(0, k)
        comp = compose_scene(pool, int(rng.integers(8, 13)), ext, rng)
        poses = candidate_grasps(comp)["world_from_grasp"]
        t = time.process_time()  # the BVHs and triangle trees (built once per object) inside the timing
        col = SceneCollider(ext, wfs, [(a.vertices, a.bvh, p, a.box_tree)
                                       for a, p in zip(comp.assets, comp.world_from_object, strict=True)])
        ours = col.collides(poses)  # every object checked, as the trimesh query does
        cpu["ours"] += time.process_time() - t
        t = time.process_time()
        old = _previous.SceneCollider(ext, wfs, [(a.vertices, a.bvh, p) for a, p in zip(comp.assets,
                                                                                         comp.world_from_object,
                                                                                         strict=True)]).collides(poses)
        cpu["previous"] += time.process_time() - t
        agree_prev += int((old == ours).sum())
        cm = trimesh.collision.CollisionManager()
        box = trimesh.creation.box(ext)
        box.apply_transform(wfs)
        cm.add_object("support", box)
        for j, (a, p) in enumerate(zip(comp.assets, comp.world_from_object, strict=True)):
            cm.add_object(str(j), trimesh.Trimesh(a.vertices, a.faces, process=False), transform=p)
        t = time.process_time()
        ref = np.array([cm.in_collision_single(grip, transform=p) for p in poses])
        cpu["in_collision_single"] += time.process_time() - t
        t = time.process_time()
        md = np.array([cm.min_distance_single(grip, transform=p) for p in poses])
        cpu["min_distance_single_cgn"] += time.process_time() - t
        n_checks += len(poses)
        scenes_cand.append(len(poses))
        agree_in += int((ref == ours).sum())
        agree_md += int(((md < 1e-6) == ours).sum())
    rep["filter_whole_scenes"] = {
        "scenes": whole_scenes, "candidates": scenes_cand,
        "ours": "SceneCollider: compiled pass (part boxes down each object's triangle tree, fcl's triangle test "
                "with a 1 um guard band) + python-fcl for the close calls",
        "previous": "the previous SceneCollider: float32 box broad phase + python-fcl on every pair left",
        "baseline": "trimesh CollisionManager (objects added once): min_distance_single per grasp, as "
                    "Contact-GraspNet's generator; in_collision_single as the cheaper query",
        "checks_per_cpu_second": {k: n_checks / v for k, v in cpu.items()},
        "cpu_seconds_per_scene": {k: v / whole_scenes for k, v in cpu.items()},
        "speedup_vs_min_distance_single_cgn": cpu["min_distance_single_cgn"] / cpu["ours"],
        "speedup_vs_in_collision_single": cpu["in_collision_single"] / cpu["ours"],
        "speedup_vs_previous": cpu["previous"] / cpu["ours"],
        "labels_agreeing_with_previous": agree_prev / n_checks,
        "labels_agreeing_with_in_collision_single": agree_in / n_checks,
        "labels_agreeing_with_min_distance_single": agree_md / n_checks,
    }
    cgn_scene = cpu["min_distance_single_cgn"] / whole_scenes  # measured on whole scenes
    rep["scene_speedup_vs_cgn_filter"] = {
        "what": "CGN-style filter alone on whole scenes (measured) / our whole scene generation",
        "cgn_style_filter_cpu_seconds_per_scene": cgn_scene,
        **{v: cgn_scene / d["cpu_seconds_per_scene"] for v, d in per_variant.items()},
    }
    rep["projection_10000_scenes_cpu_hours"] = {v: 10000 * d["cpu_seconds_per_scene"] / 3600
                                                for v, d in per_variant.items()}
    write_report(out, rep)
    print(rep)


def _cpu_split(cfg: object, repeats: int) -> dict[str, float]:
    """CPU seconds per COL scene of each stage of ``make_scene`` (the run of least total CPU time)."""
    from grasplab_datagen.scenes import _collide_kernels, collide, compose, label
    from grasplab_datagen.scenes.build import eligible_objects, make_scene

    stages = {"compiled_pass": (_collide_kernels, "scene_pass"), "fcl_close_calls": (collide.SceneCollider, "_collide"),
              "perturbation_draws": (label, "perturbations"), "compose": (compose, "compose_scene"),
              "candidates": (label, "candidate_grasps"), "collider_setup": (label, "SceneCollider"),
              "col_rows": (label, "_col_rows")}
    acc: dict[str, float] = {}
    saved = {k: getattr(o, n) for k, (o, n) in stages.items()}

    def timed(key: str, f: object) -> object:
        def g(*a: object, **kw: object) -> object:
            t = time.process_time()
            try:
                return f(*a, **kw)
            finally:
                acc[key] = acc.get(key, 0.0) + time.process_time() - t
        return g

    names = eligible_objects(cfg)
    n = cfg.scenes
    best: tuple[float, dict[str, float]] = (np.inf, {})
    try:
        for k, (o, name) in stages.items():
            setattr(o, name, timed(k, saved[k]))
        for _ in range(repeats):
            acc.clear()
            t = time.process_time()
            for j in range(n):
                make_scene(cfg, names, j)
            total = (time.process_time() - t) / n
            if total < best[0]:
                best = (total, {k: v / n for k, v in acc.items()})
    finally:
        for k, (o, name) in stages.items():
            setattr(o, name, saved[k])
    out = {"total": best[0], **best[1]}
    out["rest"] = best[0] - sum(best[1].values())
    return out


if __name__ == "__main__":
    main(*sys.argv[1:])
