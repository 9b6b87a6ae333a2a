"""Rendering and shards: cameras, ray-cast depth, points, contact mapping, resumable Zarr views."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import trimesh
from grasplab_core.cameras import Intrinsics
from grasplab_core.errors import InputError
from grasplab_core.grasps import transform_points
from grasplab_core.reader import ViewReader
from grasplab_core.store import open_store, validate_store
from grasplab_datagen.render import build as render_build
from grasplab_datagen.render.build import RenderConfig, render_dataset, views_summary
from grasplab_datagen.render.cameras import look_at, sample_camera_poses
from grasplab_datagen.render.points import (
    DepthNoise,
    augment_depth,
    backproject,
    map_contacts,
    map_contacts_brute_force,
    project,
    sample_pixels,
)
from grasplab_datagen.render.raycast import NO_HIT, SceneRaycaster
from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

K = Intrinsics(160, 120, 150.0, 150.0, 79.5, 59.5)


def _box_scene():
    """A 0.2 m cube centred at the origin (label 1) on nothing; a camera 1 m above looking down."""
    box = trimesh.creation.box([0.2, 0.2, 0.2])
    rc = SceneRaycaster([(box.vertices, box.faces, 1)])
    world_from_cam = look_at(np.array([[0.0, 0.0, 1.1]]), np.zeros(3))[0]
    return rc, world_from_cam


def test_a_box_at_a_known_distance_renders_the_right_depth():
    rc, world_from_cam = _box_scene()
    depth, seg = rc.render(K, world_from_cam)
    # the top face (z = 0.1) is 1.0 m in front of the camera; it spans +-0.1 m -> +-15 px around the centre
    centre = depth[50:70, 70:90]
    np.testing.assert_allclose(centre, 1.0, atol=1e-5)
    assert (seg[50:70, 70:90] == 1).all()
    assert depth[0, 0] == 0 and seg[0, 0] == NO_HIT  # corners see nothing
    assert 0.03 < (depth > 0).mean() < 0.06  # (31 px)^2 of 160 x 120


def _two_meshes():
    """A 0.6 m slab (label 0) with a sphere (label 1) and a box (label 2) standing on it."""
    slab = trimesh.creation.box([0.6, 0.6, 0.04])
    slab.apply_translation([0, 0, -0.02])
    ball = trimesh.creation.icosphere(2, 0.05)
    ball.apply_translation([0.1, 0.05, 0.05])
    cube = trimesh.creation.box([0.08, 0.08, 0.12])
    cube.apply_translation([-0.12, -0.1, 0.06])
    return [(m.vertices, m.faces, label) for label, m in enumerate([slab, ball, cube])]


def test_only_the_window_is_cast_and_nothing_outside_it_could_be_hit(rng):
    meshes = _two_meshes()
    rc = SceneRaycaster(meshes)
    full = SceneRaycaster(meshes)
    rc._box = full._box = None  # the triangle cast of every mesh (the analytic support: test_render_fast.py)
    full.image_window = lambda K, pose: (slice(0, K.height), slice(0, K.width))  # cast every pixel
    poses = sample_camera_poses(12, rng, (0.7, 1.3), (30.0, 90.0), (0.0, 360.0))
    smaller = 0
    for pose in poses:
        rows, cols = rc.image_window(K, pose)
        smaller += (rows.stop - rows.start) * (cols.stop - cols.start) < K.height * K.width
        d, s = rc.render(K, pose)
        d_full, s_full = full.render(K, pose)
        np.testing.assert_array_equal(s, s_full)
        np.testing.assert_array_equal(d, d_full)
    assert smaller >= 6  # the window does cut the image for most of these cameras
    behind = look_at(np.array([[0.0, 0.0, 0.01]]), np.array([0.0, 0.0, -1.0]))[0]  # inside the slab's box
    assert rc.image_window(K, behind) == (slice(0, K.height), slice(0, K.width))


def test_hits_name_each_mesh_and_its_own_triangle(rng):
    meshes = _two_meshes()
    rc = SceneRaycaster(meshes)
    pose = look_at(np.array([[0.3, -0.2, 0.8]]), np.zeros(3))[0]
    depth, seg, hit = rc.render(K, pose, hits=True)
    ok = hit["geometry"] >= 0
    assert set(np.unique(seg[seg >= 0])) == {0, 1, 2}
    np.testing.assert_array_equal(ok, seg.reshape(-1) >= 0)
    np.testing.assert_array_equal(hit["geometry"][ok], seg.reshape(-1)[ok])  # labels equal mesh order here
    # the hit rebuilt from (mesh, triangle, uv) is the back-projected depth pixel
    g, tri, uv = hit["geometry"][ok], hit["triangle"][ok], hit["uv"][ok]
    pts = np.zeros((ok.sum(), 3))
    for m, (v, f, _) in enumerate(meshes):
        sel = g == m
        abc = np.asarray(v)[np.asarray(f)[tri[sel]]]
        u, w = uv[sel, :1], uv[sel, 1:]
        pts[sel] = (1 - u - w) * abc[:, 0] + u * abc[:, 1] + w * abc[:, 2]
    cam = transform_points(np.linalg.inv(pose), pts)
    np.testing.assert_allclose(cam, backproject(depth, K), atol=2e-4)  # valid pixels, in flat order


def test_backprojection_then_projection_is_the_identity(rng):
    depth = rng.uniform(0.5, 1.5, (K.height, K.width)).astype(np.float32)
    pix = sample_pixels(depth, 500, rng)
    pts = backproject(depth, K, pix)
    uv = project(pts, K)
    v, u = np.divmod(pix, K.width)
    np.testing.assert_allclose(uv, np.stack([u, v], 1), atol=1e-4)
    np.testing.assert_allclose(pts[:, 2], depth.reshape(-1)[pix], rtol=1e-6)


def test_sampled_pixels_are_the_generators_picks_of_valid_pixels_in_sorted_order(rng):
    """Without repeats: the sorted valid pixels at the generator's distinct picks (the mask that
    sorts them gives exactly ``np.sort``); with more points than valid pixels: every pick kept,
    repeats included, sorted; never an invalid pixel."""
    depth = np.where(rng.uniform(size=(K.height, K.width)) < 0.3, 0.0, 1.0).astype(np.float32)
    valid = np.flatnonzero(depth.reshape(-1) > 0)
    for n in (5000, len(valid), 2 * len(valid)):
        seed = int(rng.integers(1 << 30))
        pix = sample_pixels(depth, n, np.random.default_rng(seed))
        picks = np.random.default_rng(seed).choice(len(valid), size=n, replace=n > len(valid))
        np.testing.assert_array_equal(pix, np.sort(valid[picks]))
        assert len(pix) == n and (depth.reshape(-1)[pix] > 0).all()
        assert (len(np.unique(pix)) == n) == (n <= len(valid))


def test_contact_on_a_visible_face_maps_and_one_on_a_hidden_face_does_not(rng):
    rc, world_from_cam = _box_scene()
    depth, _ = rc.render(K, world_from_cam)
    pts = backproject(depth, K)  # every visible pixel
    cam_from_world = np.linalg.inv(world_from_cam)
    top = transform_points(cam_from_world, np.array([[0.02, -0.03, 0.1], [0.02, -0.03, 0.1]]))
    bottom = transform_points(cam_from_world, np.array([[0.0, 0.0, -0.1], [0.05, 0.0, -0.1]]))
    contacts = np.stack([bottom, top])  # grasp 0 hidden, grasp 1 visible
    pg, visible = map_contacts(pts, contacts, radius=0.005)
    assert visible.tolist() == [False, True]
    near = np.linalg.norm(pts - top[0], axis=1) <= 0.005
    assert near.sum() >= 1
    np.testing.assert_array_equal(pg >= 0, near)
    assert (pg[near] == 1).all()
    # a grasp that may not label points (not collision-free) is still visible but labels nothing
    pg2, vis2 = map_contacts(pts, contacts, radius=0.005, positive=np.array([True, False]))
    assert vis2.tolist() == [False, True] and (pg2 < 0).all()


def test_kd_tree_mapping_equals_brute_force(rng):
    pts = rng.uniform(-0.1, 0.1, (3000, 3))
    contacts = rng.uniform(-0.1, 0.1, (400, 2, 3))
    positive = rng.random(400) < 0.6
    a = map_contacts(pts, contacts, 0.01, positive)
    b = map_contacts_brute_force(pts, contacts, 0.01, positive, chunk=500)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert 0 < (a[0] >= 0).sum() < len(pts)


def test_depth_noise_is_clipped_smoothed_and_keeps_holes(rng):
    depth = np.full((60, 80), 1.0, np.float32)
    depth[:, :10] = 0.0
    raw = augment_depth(depth, np.random.default_rng(0), DepthNoise(smooth=False))
    smooth = augment_depth(depth, np.random.default_rng(0), DepthNoise())
    valid = depth > 0
    assert (raw[~valid] == 0).all() and (smooth[~valid] == 0).all()
    assert np.abs(raw[valid] - 1).max() <= 0.005 + 1e-6
    assert 0.0008 < np.std(raw[valid]) < 0.0012
    assert np.std(smooth[:, 12:]) < 0.6 * np.std(raw[:, 12:])  # the 3x3 blur averages the noise down
    # only the rectangle around the valid pixels is touched: the same noise gives the same result
    # as blurring the whole image
    from grasplab_datagen.render.points import _augment

    scene = np.zeros((60, 80), np.float32)
    scene[20:40, 30:70] = rng.uniform(0.5, 1.0, (20, 40))
    scene[25:30, 40:45] = 0.0  # a hole inside
    whole = _augment(scene, np.random.default_rng(5), DepthNoise())  # noise is drawn per valid pixel
    np.testing.assert_allclose(augment_depth(scene, np.random.default_rng(5)), whole, atol=1e-7)


def test_cameras_on_the_quarter_sphere_look_at_the_support_centre(rng):
    poses = sample_camera_poses(2000, rng)
    eye = poses[:, :3, 3]
    d = np.linalg.norm(eye, axis=1)
    assert d.min() >= 0.7 and d.max() <= 1.3
    el = np.degrees(np.arcsin(eye[:, 2] / d))
    assert el.min() >= 30 - 1e-9 and el.max() <= 90
    # uniform by area: half of the cap's area lies above sin(el) = 0.75
    assert abs((np.sin(np.radians(el)) > 0.75).mean() - 0.5) < 0.05
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", poses[:, :3, :3], poses[:, :3, :3]),
                               np.broadcast_to(np.eye(3), (2000, 3, 3)), atol=1e-9)
    np.testing.assert_allclose(poses[:, :3, 2], -eye / d[:, None], atol=1e-9)  # optical axis at the origin
    assert (poses[:, 2, 1] < 0).all()  # image "down" (+y) points down in the world


# --- shards -----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def col_dataset(lib_and_grasps, tmp_path_factory):
    lib, grasps = lib_and_grasps
    out = tmp_path_factory.mktemp("rcol") / "ds"
    build_scenes(ScenesConfig(variant="col", library=str(lib), grasps=str(grasps), scenes=3, min_objects=4,
                              max_objects=6, seed=2), out, progress=False)
    return out


@pytest.fixture(scope="module")
def camera_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("cam") / "cam.json"
    p.write_text(json.dumps(K.to_dict()))
    return p


def _rcfg(dataset, camera_file, **kw):
    return RenderConfig(**{"dataset": str(dataset), "views_per_scene": 2, "camera": str(camera_file),
                           "points": 1500, "scenes_per_task": 1, "seed": 4, **kw})


@pytest.fixture(scope="module")
def shards(col_dataset, camera_file, tmp_path_factory):
    return render_dataset(_rcfg(col_dataset, camera_file), tmp_path_factory.mktemp("sh") / "v.zarr", progress=False)


def test_shards_are_valid_and_consistent_with_their_scenes(shards, col_dataset):
    assert validate_store(shards) == []
    r = ViewReader(shards, images=True)
    scenes = open_store(col_dataset / "scenes.zarr")
    assert len(r) == 6 and r.scene_index.tolist() == [0, 0, 1, 1, 2, 2]
    for i in range(len(r)):
        v = r[i]
        assert v["points"].shape == (1500, 3) and v["depth"].shape == (K.height, K.width)
        # every point lies on a rendered pixel, and carries that pixel's instance
        uv = np.rint(project(v["points"].astype(np.float64), K)).astype(int)
        np.testing.assert_array_equal(v["segmentation"][uv[:, 1], uv[:, 0]], v["point_instance"])
        assert (v["point_instance"] >= 0).all()
        g = v["grasps"]
        assert g["visible"].all()  # only visible grasps are kept by default
        # positives inherit a collision-free grasp with a contact within 5 mm
        pos = np.flatnonzero(v["point_grasp"] >= 0)
        assert len(pos) > 0
        j = v["point_grasp"][pos]
        assert (g["col_label"][j] == 0).all()
        d = np.linalg.norm(g["contacts"][j] - v["points"][pos, None], axis=2).min(axis=1)
        assert d.max() <= 0.005 + 1e-6
        # grasps are the scene's, moved into the camera frame
        sg = g["scene_grasp"]
        w = np.asarray(scenes["grasps"]["world_from_grasp"][:])[sg]
        np.testing.assert_allclose(v["world_from_cam"] @ g["cam_from_grasp"], w, atol=1e-4)


def _interrupted_render(col_dataset, camera_file, out, monkeypatch, finished: int):
    """Start a render of ``out`` that is killed (KeyboardInterrupt) when its task ``finished + 1``
    begins, so ``finished`` task files are left; restore the real task function."""
    real = render_build.render_task
    calls = []

    def dies(args):
        calls.append(args[2])
        if len(calls) == finished + 1:
            raise KeyboardInterrupt
        return real(args)

    monkeypatch.setattr(render_build, "render_task", dies)
    with pytest.raises(KeyboardInterrupt):
        render_dataset(_rcfg(col_dataset, camera_file), out, progress=False)
    monkeypatch.setattr(render_build, "render_task", real)


def _data_files(store) -> dict:
    """Every file of a store but the zarr.json metadata (the root's holds the run's timing), by relative path."""
    return {p.relative_to(store): p.read_bytes() for p in Path(store).rglob("*") if p.is_file() and p.name != "zarr.json"}


def test_same_seed_same_shards_and_a_killed_run_resumes_to_the_same_bytes(shards, col_dataset, camera_file,
                                                                          tmp_path, monkeypatch):
    out = tmp_path / "v.zarr"
    _interrupted_render(col_dataset, camera_file, out, monkeypatch, finished=1)
    assert not out.exists() and (tmp_path / "v.zarr.partial").exists()
    assert len(list((tmp_path / "v.zarr.tasks").glob("task-*.npz"))) == 1
    render_dataset(_rcfg(col_dataset, camera_file), out, progress=False)
    assert not (tmp_path / "v.zarr.tasks").exists() and not (tmp_path / "v.zarr.partial").exists()
    # byte for byte: every chunk / shard file and every array's metadata; the root header differs
    # only in its timing (seconds measured by the run) and the digest that covers it
    files_a = {p.relative_to(shards): p.read_bytes() for p in Path(shards).rglob("*") if p.is_file()}
    files_b = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert files_a.keys() == files_b.keys() and len(files_a) > 10
    root = Path("zarr.json")
    assert [k for k in files_a if k != root and files_a[k] != files_b[k]] == []
    ha, hb = (json.loads(f[root]) for f in (files_a, files_b))
    for h in (ha, hb):  # the header's digest hashes the header, its timing included
        h["attributes"]["grasplab"].pop("timing")
        h["attributes"]["grasplab"].pop("content_digest", None)
    assert ha == hb
    with pytest.raises(InputError, match="already exists"):
        render_dataset(_rcfg(col_dataset, camera_file, points=1000), out, progress=False)


def test_a_task_file_of_another_schema_in_an_interrupted_render_is_done_again(shards, col_dataset, camera_file,
                                                                              tmp_path, monkeypatch):
    """An interrupted render whose finished task file carries no schema stamp (written by an older
    grasplab) redoes that task: the resumed store has the uninterrupted run's bytes."""
    out = tmp_path / "v.zarr"
    _interrupted_render(col_dataset, camera_file, out, monkeypatch, finished=1)
    (task,) = (tmp_path / "v.zarr.tasks").glob("task-*.npz")
    with np.load(task, allow_pickle=False) as z:
        old = {k: z[k] for k in z.files if k != "schema_version"}
    old["grasps/width"] = old.pop("grasps/contact_width")  # its name before schema 2.0
    with open(task, "wb") as f:
        np.savez(f, **old)
    redone, real = [], render_build.render_task
    monkeypatch.setattr(render_build, "render_task", lambda args: redone.append(args[2]) or real(args))
    render_dataset(_rcfg(col_dataset, camera_file), out, progress=False)
    assert int(task.stem.split("-")[1]) in redone
    a, b = _data_files(shards), _data_files(out)
    assert a.keys() == b.keys() and all(a[k] == b[k] for k in a)


def test_damaged_task_files_are_done_again_and_batched_grasp_appends_give_the_same_bytes(
        shards, col_dataset, camera_file, tmp_path, monkeypatch):
    """An interrupted render whose finished task files are empty or cut short redoes those tasks;
    the commit's view grasps appended in many small batches (every 20 rows, in batches of 7-row
    chunks) give the bytes of one run with the defaults."""
    out = tmp_path / "v.zarr"
    _interrupted_render(col_dataset, camera_file, out, monkeypatch, finished=2)
    done = sorted((tmp_path / "v.zarr.tasks").glob("task-*.npz"))
    assert len(done) == 2
    done[0].write_bytes(b"")  # empty
    done[1].write_bytes(done[1].read_bytes()[: len(done[1].read_bytes()) // 2])  # cut short
    import grasplab_core.spec

    monkeypatch.setattr(render_build, "APPEND_ROWS", 20)
    monkeypatch.setattr(grasplab_core.spec, "chunk_rows", lambda group, name: 7 if group == "view_grasps" else
                        grasplab_core.spec.GROUPS[group].by_name[name].chunk_rows or grasplab_core.spec.GROUPS[group].chunk_rows)
    from grasplab_core.store import RegionWriter

    appends, append = [], RegionWriter.append
    monkeypatch.setattr(RegionWriter, "append", lambda self, group, **a: appends.append(group) or append(self, group, **a))
    render_dataset(_rcfg(col_dataset, camera_file), out, progress=False)
    assert appends.count("view_grasps") >= 3
    assert validate_store(out) == []
    a, b = _data_files(shards), _data_files(out)
    assert a.keys() == b.keys() and all(a[k] == b[k] for k in a)


def test_mapping_through_the_image_refuses_pixels_that_do_not_match_the_points():
    pts = np.zeros((3, 3))
    contacts = np.zeros((1, 2, 3))
    for bad in ([100, 2000, 100], [1, 2], [-1, 0, 1], [0, 1, K.height * K.width]):
        with pytest.raises(ValueError, match="sorted flat indices"):
            map_contacts(pts, contacts, 0.005, pixels=np.array(bad), K=K)


def test_a_corrupted_chunk_is_reported(shards, tmp_path):
    import shutil

    copy = tmp_path / "copy.zarr"
    shutil.copytree(shards, copy)
    chunk = next(p for p in (copy / "views" / "points").rglob("*") if p.is_file() and p.name != "zarr.json")
    chunk.write_bytes(b"not zstd at all")
    problems = validate_store(copy)
    assert any("views/points" in p and "corrupted" in p for p in problems)


def test_reader_pickles_and_streams_in_a_seeded_order(shards):
    r = ViewReader(shards)
    r2 = pickle.loads(pickle.dumps(r))
    np.testing.assert_array_equal(r[3]["points"], r2[3]["points"])
    order = [v["view_index"] for v in r.iterate(shuffle=True, seed=1)]
    assert sorted(order) == list(range(6)) and order == [v["view_index"] for v in r2.iterate(shuffle=True, seed=1)]
    with pytest.raises(IndexError):
        r[6]


def test_cli_render_inspect_show_view(col_dataset, camera_file, tmp_path):
    from click.testing import CliRunner
    from grasplab_datagen.cli import cli

    out = tmp_path / "v.zarr"
    r = CliRunner().invoke(cli, ["render", "--dataset", str(col_dataset), "--scenes", "2", "--views-per-scene", "1",
                                 "--camera", str(camera_file), "--points", "800", "--depth-noise", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "views 2 of 2 scenes" in r.output
    s = json.loads(CliRunner().invoke(cli, ["inspect", str(out), "--json"]).output)
    assert s == views_summary(out) and s["views"] == 2 and s["chunks"]["depth"] == [1, K.height, K.width]
    assert CliRunner().invoke(cli, ["validate", str(out)]).exit_code == 0
    png = tmp_path / "v.png"
    r = CliRunner().invoke(cli, ["show-view", str(out), "1", "--out", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:4] == b"\x89PNG"
    r = CliRunner().invoke(cli, ["render", "--dataset", str(col_dataset), "--scenes", "9", "--out", str(tmp_path / "x.zarr")])
    assert r.exit_code != 0 and "holds only 3 scenes" in str(r.exception)
    r = CliRunner().invoke(cli, ["render", "--dataset", str(col_dataset), "--camera", "nosuch", "--out", str(tmp_path / "y.zarr")])
    assert r.exit_code != 0 and "not a preset" in str(r.exception)


def test_curvature_rides_with_the_points(col_dataset, camera_file, tmp_path):
    from grasplab_datagen.curvature.scene import scene_curvature

    out = render_dataset(_rcfg(col_dataset, camera_file, features="curvature", scenes=1, views_per_scene=1),
                         tmp_path / "c.zarr", progress=False)
    r = ViewReader(out)
    v = r[0]
    f = v["point_features"]
    assert f.shape == (1500, 3) and r.feature_names[1] == "crv_g_convexity"
    assert f.min() >= 0 and f.max() <= 1 and (f[:, 1] > 0).any()  # box-like solids: convex edges somewhere
    assert (f[v["point_instance"] == 0] == 0).all()  # the support carries no curvature colour
    # a point's colour is a convex combination of its object's vertex colours
    parts = scene_curvature(col_dataset / "scenes.zarr", 0)
    for k in np.unique(v["point_instance"][v["point_instance"] > 0]):
        col = parts[k - 1][2]
        sel = v["point_instance"] == k
        assert (f[sel].max(0) <= col.max(0) + 1e-6).all()


def test_mapping_through_the_image_equals_the_kd_tree_mapping_on_rendered_views(rng):
    """map_contacts with the view's pixels (the compiled image-window kernel) gives the KD-tree
    path's labels and visibility exactly: contacts on and near the surfaces, far from them, at
    the camera (within r of its plane: every point is measured), shared by two grasps (the
    lower grasp wins a tie), with and without repeated pixels (more points than valid pixels)."""
    rc = SceneRaycaster(_two_meshes())
    poses = sample_camera_poses(3, rng, (0.6, 1.0), (30.0, 90.0), (0.0, 360.0))
    checked = 0
    for pose in poses:
        depth, _ = rc.render(K, pose)
        for n in (800, 2 * int((depth > 0).sum())):  # without, then with repeats
            pix = sample_pixels(depth, n, rng)
            pts = backproject(depth, K, pix)
            on = pts[rng.choice(len(pts), 150)] + rng.normal(0, 0.004, (150, 3))
            far = rng.uniform(-0.3, 0.3, (40, 3)) + [0, 0, 0.8]
            at_camera = np.array([[0.001, 0.0, 0.002], [0.0, 0.001, 0.004]])
            flat = np.concatenate([on, far, at_camera])
            if len(flat) % 2:
                flat = flat[:-1]
            contacts = flat.reshape(-1, 2, 3)
            contacts = np.concatenate([contacts, contacts[:5]])  # grasps sharing both contacts: ties
            positive = rng.random(len(contacts)) < 0.7
            positive[-5:] = True
            positive[:5] = True
            a = map_contacts(pts, contacts, 0.005, positive)
            b = map_contacts(pts, contacts, 0.005, positive, pixels=pix, K=K)
            np.testing.assert_array_equal(a[0], b[0])
            np.testing.assert_array_equal(a[1], b[1])
            assert 0 < (a[0] >= 0).sum() < len(pts) and a[1].any() and not a[1].all()
            assert not np.isin(a[0], np.arange(len(contacts) - 5, len(contacts))).any()  # ties: the lower grasp
            checked += 1
    assert checked == 6
