"""Benchmark: rendering views into shards (``datagen render``) per core, end to end, and its two kernels.

Writes reports/bench_render.json (through ``_report.write_report``). Uses the scenes fixture of
bench_scenes.py (data/bench). CPU time of this process (``time.process_time``: every thread,
Zarr's included), ``workers=1`` (the tasks run in this process, one core):

* end to end: the whole ``render_dataset`` call per view (every task, the first included, and
  the final commit of the store), median of several runs in one warm process; the first run of
  the process (imports, first BVH) is reported on its own. The store's own per-task figure
  (which leaves out each process' first task and the commit) is kept as an extra row, labelled.
* ray casting: ours (Open3D ``RaycastingScene``, one BVH per scene, one thread) against
  trimesh's built-in ray engine (``ray_triangle.RayMeshIntersector``; embree is not installed)
  on the same rays of one view; hits and depths compared.
* contact mapping: ours (two KD-trees, one sparse distance matrix) against scipy KD-tree
  nearest-neighbour queries (a tree of the positive contacts queried by the points, a tree of the
  points queried by the contacts), and the dense distance matrices of Contact-GraspNet's
  formulation as a labelled extra row; outputs compared.

The renderer of commit 6d92a8a (its support kernel visited every pixel, its sampling sorted) runs in turn with
ours, three times each, the stores compared (``interleaved_with_6d92a8a``). The end-to-end figure is
also measured for the earlier renderer (``benchmarks/_previous.py``:
every pixel of the meshes' common window cast against every mesh, the support included) in the
same process, and the two stores are compared: segmentation, point samples and labels identical,
depth and points within float rounding; likewise for the renderer of commit 1bdd361
(``_previous.box_windows``: every pixel of each object's box window cast, not only those inside the
projections of its boxes). The floor: Open3D's cost per ray measured alone (a whole 640x480 image
against one scene), times the rays still cast (the pixels that can see an object).

The 10,000-scene figures are projections (per-view cost x 40,000 views).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

import _previous  # noqa: E402
from _report import write_report  # noqa: E402


def _kd_nearest(points: np.ndarray, contacts: np.ndarray, radius: float,
                positive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Contact mapping by plain scipy KD-tree nearest-neighbour queries (the baseline)."""
    from scipy.spatial import cKDTree

    g = len(contacts)
    flat = contacts.reshape(-1, 3)
    owner = np.repeat(np.arange(g), 2)
    keep = positive[owner]
    point_grasp = np.full(len(points), -1, np.int32)
    if keep.any():
        d, j = cKDTree(flat[keep]).query(points, distance_upper_bound=radius)
        hit = np.isfinite(d)
        point_grasp[hit] = owner[keep][j[hit]]
    d, _ = cKDTree(points).query(flat, distance_upper_bound=radius)
    return point_grasp, np.isfinite(d).reshape(g, 2).any(axis=1)


def _compare_stores(a: Path, b: Path) -> dict:
    """Every view of two stores of the same scenes: identical labels, largest depth / point difference."""
    from grasplab_core.reader import ViewReader

    ra, rb = ViewReader(a, images=True), ViewReader(b, images=True)
    same = {k: True for k in ("segmentation", "point_instance", "point_grasp", "grasps")}
    dd = dp = 0.0
    for i in range(len(ra)):
        x, y = ra[i], rb[i]
        for k in ("segmentation", "point_instance", "point_grasp"):
            same[k] &= bool(np.array_equal(x[k], y[k]))
        same["grasps"] &= all(np.array_equal(x["grasps"][k], y["grasps"][k]) for k in x["grasps"])
        dd = max(dd, float(np.abs(x["depth"].astype(np.float64) - y["depth"]).max()))
        dp = max(dp, float(np.abs(x["points"].astype(np.float64) - y["points"]).max()))
    return {"views": len(ra), **{f"{k}_identical": v for k, v in same.items()}, "max_depth_difference_m": dd,
            "max_point_difference_m": dp}


def _cast_floor(r, scenes, K) -> dict:  # noqa: ANN001
    """Open3D's CPU cost per ray (a whole image against one scene's BVH, built outside the timing) and
    the share of the image the renderer still casts (the union of the objects' box windows)."""
    import open3d as o3d
    from grasplab_datagen.render.build import scene_geometries
    from grasplab_datagen.render.raycast import SceneRaycaster

    v0 = r[0]
    meshes, _, _ = scene_geometries(scenes, range(int(v0["scene_index"]), int(v0["scene_index"]) + 1))[0]
    rc = SceneRaycaster(meshes, threads=1)
    wfc = v0["world_from_cam"]
    to_rays = np.zeros((4, 6), np.float32)
    to_rays[3, :3] = wfc[:3, 3]
    to_rays[:3, 3:] = wfc[:3, :3].T
    rays = o3d.core.Tensor((rc._cam_pixels(K).reshape(-1, 4) @ to_rays).astype(np.float32))
    rc.scene.cast_rays(rays[:10], nthreads=1)  # BVH built
    t = time.process_time()
    rc.scene.cast_rays(rays, nthreads=1)
    per_ray = (time.process_time() - t) / rays.shape[0]
    share, box_share = [], []
    for i in range(0, len(r), 4):
        v = r[i]
        m, _, _ = scene_geometries(scenes, range(int(v["scene_index"]), int(v["scene_index"]) + 1))[0]
        c = SceneRaycaster(m, threads=1)
        w = np.zeros((K.height, K.width), bool)
        for corners in c._obj_corners.reshape(-1, 8, 3):
            rows, cols = c.image_window(K, v["world_from_cam"], corners)
            w[rows, cols] = True
        box_share.append(w.mean())
        share.append(c.object_pixels(K, v["world_from_cam"], np.zeros((K.height, K.width), bool)).mean())
    return {"open3d_cpu_ns_per_ray": 1e9 * per_ray, "share_of_pixels_cast": float(np.mean(share)),
            "share_of_pixels_in_box_windows": float(np.mean(box_share)),
            "cast_cpu_ms_per_view": 1e3 * per_ray * K.height * K.width * float(np.mean(share)),
            "what": "Open3D RaycastingScene.cast_rays alone, one thread, on the whole image; times the share "
                    "of pixels that can see an object (inside the projections of its boxes), the rays that "
                    "still need it (the support's close calls not counted)"}


def main(out: str = "reports/bench_render.json", n_scenes: int = 24, repeats: int = 5) -> None:
    import shutil

    import trimesh
    from bench_fixtures import library_with_grasps
    from grasplab_core.cameras import load_intrinsics
    from grasplab_core.grasps import invert_transform, transform_points
    from grasplab_core.reader import ViewReader
    from grasplab_core.scenes import SceneReader
    from grasplab_datagen.render.build import RenderConfig, render_dataset, scene_geometries, views_summary
    from grasplab_datagen.render.points import map_contacts, map_contacts_brute_force
    from grasplab_datagen.render.raycast import SceneRaycaster
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes
    from trimesh.ray.ray_triangle import RayMeshIntersector

    lib, grasps = library_with_grasps(Path("data/bench"))
    ds = Path("data/bench/col")
    build_scenes(ScenesConfig(variant="col", library=str(lib), grasps=str(grasps), scenes=n_scenes), ds,
                 progress=False)
    rep: dict = {"scenes": n_scenes, "views_per_scene": 4, "camera": "realsense 640x480", "points": 20000,
                 "timing": "CPU seconds of this process (all threads), workers=1 (one core)"}

    def render(path: Path, **kw) -> tuple[float, dict]:  # noqa: ANN003
        shutil.rmtree(path, ignore_errors=True)
        t = time.process_time()
        render_dataset(RenderConfig(dataset=str(ds), views_per_scene=4, **kw), path, workers=1, progress=False)
        return time.process_time() - t, views_summary(path)

    runs = [render(Path(f"data/bench/col-views-run{i}.zarr")) for i in range(repeats)]
    n = runs[0][1]["views"]
    rates = [n / c for c, _ in runs]
    warm = rates[1:] or rates
    rep["end_to_end"] = {
        "what": "whole render_dataset call per view: every task, the first included, and the final commit",
        "views_per_cpu_second": float(np.median(warm)), "views_per_cpu_second_runs": rates,
        "first_run_of_the_process_views_per_cpu_second": rates[0],
        "bytes_per_view": runs[0][1]["bytes_per_view"]}
    tm = [s["timing"] for _, s in runs[1:] or runs]
    rep["per_task_steady_state_extra_row"] = {
        "what": "the store's own figure: per task, each process' first task and the final commit left out",
        "views_per_second_per_core": float(np.median([t["views_per_second_per_core"] for t in tm])),
        "stage_ms_per_view": {k.replace("_seconds_per_view", ""): 1e3 * float(np.median([t[k] for t in tm]))
                              for k in tm[0] if k.endswith("_seconds_per_view") and tm[0][k] is not None}}
    ours = Path(f"data/bench/col-views-run{repeats - 1}.zarr")
    # the renderer of commit 6d92a8a (its support kernel visits every pixel, its sampling sorts), in turn with ours run by
    # run: the change is a few ms per view, less than this machine's drift between minutes
    pair_ours, pair_prev = [], []
    for i in range(3):
        pair_ours.append(n / render(Path(f"data/bench/col-views-pair{i}.zarr"))[0])
        with _previous.renderer_of_6d92a8a():
            pair_prev.append(n / render(Path(f"data/bench/col-views-6d92a8a{i}.zarr"))[0])
    rep["end_to_end"]["interleaved_with_6d92a8a"] = {
        "what": "ours and the renderer of commit 6d92a8a (its support kernel visiting every pixel, its pixel "
                "sampling sorting the picks) in turn, three runs each, views per CPU second",
        "ours_runs": pair_ours, "previous_runs": pair_prev,
        "speedup_median": float(np.median(pair_ours) / np.median(pair_prev)),
        "same_as_previous": _compare_stores(Path("data/bench/col-views-pair2.zarr"),
                                            Path("data/bench/col-views-6d92a8a2.zarr"))}
    for i in range(3):
        shutil.rmtree(f"data/bench/col-views-pair{i}.zarr", ignore_errors=True)
        shutil.rmtree(f"data/bench/col-views-6d92a8a{i}.zarr", ignore_errors=True)
    for key, tag, variant in (("previous", "prev", _previous.previous_and_box_projections),
                              ("box_projections", "boxproj", _previous.box_projections)):
        with variant():  # the same run, one earlier renderer in place of ours
            other = [n / c for c, _ in (render(Path(f"data/bench/col-views-{tag}{i}.zarr")) for i in range(3))]
        rep["end_to_end"].update({f"{key}_views_per_cpu_second": float(np.median(other)),
                                  f"{key}_views_per_cpu_second_runs": other,
                                  f"speedup_vs_{key}": float(np.median(warm)) / float(np.median(other)),
                                  f"same_as_{key}": _compare_stores(ours, Path(f"data/bench/col-views-{tag}2.zarr"))})
        for i in range(3):
            shutil.rmtree(f"data/bench/col-views-{tag}{i}.zarr", ignore_errors=True)
    noisy = [render(Path(f"data/bench/col-views-noise{i}.zarr"), depth_noise=True) for i in range(3)]
    rep["end_to_end_depth_noise"] = {"views_per_cpu_second": float(np.median([n / c for c, _ in noisy])),
                                     "views_per_cpu_second_runs": [n / c for c, _ in noisy],
                                     "bytes_per_view": noisy[0][1]["bytes_per_view"]}
    for i in range(3):
        shutil.rmtree(f"data/bench/col-views-noise{i}.zarr", ignore_errors=True)
    views = Path("data/bench/col-views.zarr")  # one run's store, for bench_collision.py
    shutil.rmtree(views, ignore_errors=True)
    Path(f"data/bench/col-views-run{repeats - 1}.zarr").rename(views)
    for i in range(repeats - 1):
        shutil.rmtree(f"data/bench/col-views-run{i}.zarr", ignore_errors=True)

    # ray casting: Open3D vs trimesh's ray engine on the same rays of view 0
    r = ViewReader(views)
    scenes = SceneReader(ds / "scenes.zarr")
    sc = scenes.store
    v0 = r[0]
    meshes, _, _ = scene_geometries(scenes, range(int(v0["scene_index"]), int(v0["scene_index"]) + 1))[0]
    K = load_intrinsics("realsense")
    wfc = v0["world_from_cam"]
    depth, _ = SceneRaycaster(meshes).render(K, wfc)
    rng = np.random.default_rng(0)
    pix = rng.choice(K.height * K.width, 10000, replace=False)
    u, v = pix % K.width, pix // K.width
    d_cam = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones(len(pix))], 1)
    dirs, origins = d_cam @ wfc[:3, :3].T, np.repeat(wfc[None, :3, 3], len(pix), 0)

    def o3d_cast() -> np.ndarray:
        import open3d as o3d

        rc = SceneRaycaster(meshes, threads=1)  # scene (BVH) built inside the timing, as per scene in a task
        rays = np.concatenate([origins, dirs], 1).astype(np.float32)
        hit = rc.scene.cast_rays(o3d.core.Tensor(rays), nthreads=1)["t_hit"].numpy()
        return np.where(np.isfinite(hit), hit, 0.0)

    def trimesh_cast() -> np.ndarray:
        allm = trimesh.util.concatenate([trimesh.Trimesh(mv, mf, process=False) for mv, mf, _ in meshes])
        engine = RayMeshIntersector(allm)
        t_hit = np.zeros(len(pix))
        for s in range(0, len(pix), 100):  # its candidate arrays grow with the rays per call: 100 at a time
            o, dd = origins[s:s + 100], dirs[s:s + 100]
            loc, ray_i, _ = engine.intersects_location(o, dd, multiple_hits=False)
            t_hit[s + ray_i] = np.einsum("ij,ij->i", loc - o[ray_i], dd[ray_i]) / np.einsum("ij,ij->i", dd[ray_i],
                                                                                             dd[ray_i])
        return t_hit

    t = time.process_time()
    a = o3d_cast()
    o3d_s = time.process_time() - t
    t = time.process_time()
    b = trimesh_cast()
    tri_s = time.process_time() - t
    both = (a > 0) & (b > 0)
    rep["ray_casting"] = {
        "rays": len(pix), "ours": "Open3D RaycastingScene, one BVH per scene (built inside the timing), one thread",
        "baseline": f"trimesh {trimesh.__version__} ray_triangle.RayMeshIntersector (trimesh's engine without embree)",
        "ours_rays_per_cpu_second": len(pix) / o3d_s, "baseline_rays_per_cpu_second": len(pix) / tri_s,
        "speedup_vs_baseline": tri_s / o3d_s,
        "same_hit_or_miss": float(np.mean((a > 0) == (b > 0))),
        "depth_within_0_1_mm_where_both_hit": float(np.mean(np.abs(a[both] - b[both]) < 1e-4)),
        "matches_rendered_depth": float(np.mean(np.abs(depth.reshape(-1)[pix] - a) < 1e-5))}

    # contact mapping: ours vs scipy KD-tree queries vs dense matrices, same points and contacts
    cpu = {"ours": 0.0, "previous_two_trees": 0.0, "kdtree_queries": 0.0, "dense_extra_row": 0.0}
    agree_kd = agree_dense = agree_prev = n_pts = 0
    vis_kd = vis_dense = vis_prev = n_g = 0
    for i in range(0, n, 4):
        v = r[i]
        gs = sc.child_slice("scenes", "grasp_ends", v["scene_index"])
        c = transform_points(invert_transform(v["world_from_cam"]), np.asarray(sc["grasps"]["contacts"][gs], np.float64))
        free = np.asarray(sc["grasps"]["collision_free"][gs]).astype(bool)
        pts = v["points"].astype(np.float64)
        # the pixels the points came from (they project back onto them; the store keeps the points)
        pix = (np.rint(K.fy * pts[:, 1] / pts[:, 2] + K.cy).astype(np.int64) * K.width
               + np.rint(K.fx * pts[:, 0] / pts[:, 2] + K.cx).astype(np.int64))
        map_contacts(pts[:10], c, 0.005, free, pixels=pix[:10], K=K)  # compiled (numba cache) outside the timing
        res = {}
        for key, fn in (("ours", lambda p, cc, rr, f, px=pix: map_contacts(p, cc, rr, f, pixels=px, K=K)),
                        ("previous_two_trees", map_contacts), ("kdtree_queries", _kd_nearest),
                        ("dense_extra_row", map_contacts_brute_force)):
            t = time.process_time()
            res[key] = fn(pts, c, 0.005, free)
            cpu[key] += time.process_time() - t
        n_pts += len(pts)
        n_g += len(c)
        agree_prev += int((res["ours"][0] == res["previous_two_trees"][0]).sum())
        agree_kd += int((res["ours"][0] == res["kdtree_queries"][0]).sum())
        agree_dense += int((res["ours"][0] == res["dense_extra_row"][0]).sum())
        vis_prev += int((res["ours"][1] == res["previous_two_trees"][1]).sum())
        vis_kd += int((res["ours"][1] == res["kdtree_queries"][1]).sum())
        vis_dense += int((res["ours"][1] == res["dense_extra_row"][1]).sum())
    m = len(range(0, n, 4))
    rep["contact_mapping"] = {
        "views": m, "radius_m": 0.005,
        "ours": "the image as the spatial index: per contact, the sampled points of the pixels it can reach "
                "within r (a compiled kernel, map_contacts(pixels=..., K=...))",
        "previous_two_trees": "map_contacts before: scipy cKDTree of contacts and of points, one sparse_distance_matrix",
        "speedup_vs_previous_two_trees": cpu["previous_two_trees"] / cpu["ours"],
        "point_labels_agreeing_with_previous": agree_prev / n_pts,
        "visibility_agreeing_with_previous": vis_prev / n_g,
        "baseline": "scipy cKDTree nearest-neighbour queries (positive contacts <- points; points <- contacts)",
        "cpu_ms_per_view": {k: 1e3 * s / m for k, s in cpu.items()},
        "speedup_vs_baseline": cpu["kdtree_queries"] / cpu["ours"],
        "dense_extra_row": "naive: dense point x contact distance matrices (Contact-GraspNet's formulation, numpy)",
        "speedup_vs_dense_extra_row": cpu["dense_extra_row"] / cpu["ours"],
        "point_labels_agreeing_with_baseline": agree_kd / n_pts,
        "point_labels_agreeing_with_dense": agree_dense / n_pts,
        "visibility_agreeing_with_baseline": vis_kd / n_g, "visibility_agreeing_with_dense": vis_dense / n_g}
    rep["floor"] = _cast_floor(r, scenes, K)
    e2e = rep["end_to_end"]["views_per_cpu_second"]
    rep["projection_10000_scenes_4_views"] = {"cpu_hours": 40000 / e2e / 3600,
                                              "bytes": 40000 * rep["end_to_end"]["bytes_per_view"]}
    write_report(out, rep)
    print(rep)


if __name__ == "__main__":
    main(*sys.argv[1:])
