"""The issue's cases on a real chain (views -> scenes -> library): a correct result or one clear line."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time

import numpy as np
import zarr

from .conftest import ap_of, assert_refused, chunk_files, damage, leftovers, run


def _predict(chain, out):
    return run("models", "predict", "--checkpoint", chain.contact_ckpt, "--data", chain.views, "--out", out,
               "--grasps", 5)


def test_the_intact_chain_validates_and_scores_the_same_twice(chain, tmp_path):
    r = run("datagen", "validate", chain.views)
    assert r.code == 0 and "valid" in r.out and "scenes" in r.out, r
    r, ap = ap_of(chain, tmp_path)
    assert r.code == 0 and ap == chain.baseline_ap, r
    assert "Warning" not in r.err, r  # no RuntimeWarning / ComplexWarning noise


def test_a_deleted_views_shard_is_an_error_not_zeros(chain, tmp_path):
    shard = chunk_files(chain.views / "views" / "points")[1]
    with damage(shard, "delete"):
        r = run("datagen", "validate", chain.views)
        assert r.code == 1 and "missing" in r.out, r
        assert_refused(_predict(chain, tmp_path / "pred"), 1, "missing", str(chain.views))
        assert not (tmp_path / "pred" / "predict.json").exists()
        assert_refused(run("models", "train", "--model", "contact-graspnet", "--data", chain.views, "--out",
                           tmp_path / "run", "--steps", 1), 1, "missing")
        r, ap = ap_of(chain, tmp_path)
        assert_refused(r, 1, "missing")
        assert ap is None


def test_zeroed_bytes_in_a_points_chunk_are_an_error_not_points_at_1e19_m(chain, tmp_path):
    shard = chunk_files(chain.views / "views" / "points")[0]
    with damage(shard, "zero", offset=0.3, n=8):
        r = run("datagen", "validate", chain.views)
        assert r.code == 1 and "views/points" in r.out, r
        assert_refused(_predict(chain, tmp_path / "pred"), 1, "views/points", "damaged")


def test_random_bytes_in_world_from_cam_are_an_error_not_another_ap(chain, tmp_path):
    chunk = chunk_files(chain.views / "views" / "world_from_cam")[0]
    with damage(chunk, "random", offset=0.5, n=40):
        assert run("datagen", "validate", chain.views).code == 1
        r, ap = ap_of(chain, tmp_path)
        assert_refused(r, 1, "world_from_cam")
        assert ap is None


def test_a_damaged_scenes_store_behind_the_views_is_found_by_validate_and_evaluation(chain, tmp_path):
    chunk = chunk_files(chain.scenes / "scene_objects" / "world_from_object")[0]
    with damage(chunk, "random", offset=0.5, n=40):
        r = run("datagen", "validate", chain.views)
        assert r.code == 1 and "scenes store" in r.out and "scene_objects/world_from_object" in r.out, r
        r, ap = ap_of(chain, tmp_path)
        assert_refused(r, 1, "world_from_object", "damaged")
        assert ap is None
        r = run("datagen", "render", "--dataset", chain.dataset, "--views-per-scene", 1, "--camera", chain.camera,
                "--points", 200, "--out", tmp_path / "v.zarr")
        assert_refused(r, 1, "world_from_object")
        assert not (tmp_path / "v.zarr").exists()


def test_a_changed_library_mesh_is_found_by_validate_and_evaluation(chain, tmp_path):
    mesh = sorted((chain.library / "meshes").glob("*.obj"))[0]
    with damage(mesh, "truncate"):
        r = run("datagen", "validate", chain.views)
        assert r.code == 1 and "library store" in r.out and mesh.name in r.out, r
        r, ap = ap_of(chain, tmp_path)
        assert_refused(r, 1, mesh.name)


def test_rebuilt_scenes_behind_a_views_store_are_detected(chain, tmp_path):
    """Views rendered from scenes that were rebuilt since (other seed) no longer match them."""
    from grasplab_datagen.render.build import RenderConfig, render_dataset
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    def scenes(seed):
        shutil.rmtree(tmp_path / "ds", ignore_errors=True)
        return build_scenes(ScenesConfig(variant="fork01", library=str(chain.library), grasps=str(chain.grasps),
                                         scenes=1, min_objects=3, max_objects=3, seed=seed), tmp_path / "ds",
                            progress=False)

    scenes(1)
    views = render_dataset(RenderConfig(dataset=str(tmp_path / "ds"), views_per_scene=1, camera=str(chain.camera),
                                        points=300, seed=1), tmp_path / "v.zarr", progress=False)
    assert run("evaluation", "oracle", "--data", views, "--out", tmp_path / "pred").code == 0
    r, ap = ap_of(chain, tmp_path, predictions=tmp_path / "pred", views=views)
    assert r.code == 0 and ap is not None, r
    scenes(2)  # rebuilt with another seed: other objects, other poses
    r = run("datagen", "validate", views)
    assert r.code == 1 and "changed since it was built" in r.out, r
    r, ap = ap_of(chain, tmp_path, predictions=tmp_path / "pred", views=views)
    assert_refused(r, 1, "changed since it was built")


def test_invalid_zarr_json_is_one_line(chain, tmp_path):
    with damage(chain.views / "zarr.json", "text"):
        r = run("datagen", "validate", chain.views)
        assert r.code == 1 and "not valid JSON" in r.out and "Traceback" not in r.err, r
        r, _ = ap_of(chain, tmp_path)
        assert_refused(r, 1, "zarr.json", "not valid json")
    with damage(chain.views / "views" / "points" / "zarr.json", "text"):
        r = run("datagen", "validate", chain.views)
        assert r.code == 1 and "views/points/zarr.json" in r.out, r
        assert_refused(_predict(chain, tmp_path / "p"), 1, "zarr.json")


def test_a_singular_world_from_cam_is_one_line(chain, tmp_path):
    arr = chain.views / "views" / "world_from_cam"
    saved = {p: p.read_bytes() for p in [*chunk_files(arr), arr / "zarr.json"]}
    try:
        a = zarr.open_array(str(arr), mode="r+")
        w = a[:]
        w[0, :3, :3] = 0.0  # singular: np.linalg.inv raised LinAlgError inside the evaluation
        a[:] = w
        r, ap = ap_of(chain, tmp_path)
        assert_refused(r, 1, "world_from_cam")
    finally:
        for p, b in saved.items():
            p.write_bytes(b)


def test_render_of_a_damaged_scenes_store_leaves_nothing_and_reruns_cleanly(chain, tmp_path):
    chunk = chunk_files(chain.scenes / "grasps" / "world_from_grasp")[0]
    out = tmp_path / "v.zarr"
    args = ("datagen", "render", "--dataset", chain.dataset, "--views-per-scene", 1, "--camera", chain.camera,
            "--points", 200, "--out", out)
    with damage(chunk, "flip"):
        assert_refused(run(*args), 1, "grasps/world_from_grasp")
    assert not out.exists() and not list(tmp_path.glob("*.lock"))
    r = run(*args)
    assert r.code == 0 and run("datagen", "validate", out).code == 0, r


def test_a_killed_scene_assembly_leaves_nothing_that_blocks_the_rerun(chain, tmp_path):
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    ds = tmp_path / "ds"
    shutil.copytree(chain.dataset, ds)
    (ds / "scenes.zarr").rename(ds / ".tmp-scenes.zarr-0badc0de")  # SIGKILL between writing and the rename
    cfg = json.loads((ds / "config.json").read_text())
    path = build_scenes(ScenesConfig(**cfg), ds, progress=False)
    assert sorted(p.name for p in ds.iterdir()) == ["config.json", "parts", "scenes.zarr"]
    assert run("datagen", "validate", path).code == 0


def test_a_failed_library_build_does_not_block_the_correct_rerun(tmp_path, lib_and_grasps):
    lib, _ = lib_and_grasps
    out = tmp_path / "lib"
    r = run("datagen", "objects", "--source", tmp_path / "no-such-folder", "--no-hulls", "--out", out)
    assert r.code == 1 and len(r.errors) == 1, r
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    for p in sorted((lib / "meshes").glob("*.obj"))[:2]:
        shutil.copy(p, meshes / p.name)
    r = run("datagen", "objects", "--source", meshes, "--no-hulls", "--similar-fraction", 0, "--out", out)
    assert r.code == 0 and "objects kept: 2" in r.out, r


def test_a_nan_mesh_is_dropped_and_named(tmp_path, lib_and_grasps):
    import trimesh

    lib, _ = lib_and_grasps
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    shutil.copy(sorted((lib / "meshes").glob("*.obj"))[0], meshes / "good.obj")
    box = trimesh.creation.box([0.03, 0.04, 0.05])
    v = np.asarray(box.vertices).copy()
    v[0] = np.nan
    trimesh.Trimesh(v, box.faces, process=False).export(meshes / "nan_box.obj")
    r = run("datagen", "objects", "--source", meshes, "--no-hulls", "--similar-fraction", 0, "--out", tmp_path / "lib")
    assert r.code == 0 and "objects kept: 1" in r.out, r
    line = next(x for x in r.out.splitlines() if "dropped    1" in x)
    assert "nan_box" in line and "NaN" in line and "Warning" not in r.err, r


def test_two_renders_into_one_out_the_second_is_refused_at_once(chain, tmp_path):
    out = tmp_path / "v.zarr"
    cmd = [sys.executable, "-m", "grasplab_datagen.cli", "render", "--dataset", str(chain.dataset), "--views-per-scene",
           "6", "--camera", str(chain.camera), "--points", "1500", "--out", str(out)]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        while not (tmp_path / "v.zarr.lock").exists() and first.poll() is None and time.monotonic() - t0 < 60:
            time.sleep(0.05)
        assert first.poll() is None, "the first render ended before the test could start the second"
        second = run("datagen", *cmd[3:])
        assert_refused(second, 1, f"pid {first.pid}", "is being written by")
    finally:
        o, e = first.communicate(timeout=300)
    assert first.returncode == 0, e
    assert run("datagen", "validate", out).code == 0 and not leftovers(tmp_path)
