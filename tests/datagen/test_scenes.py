"""Scenes (ACRONYM-FORK01 / -COL): composition, collision filtering, COL labels, store, CLI."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from grasplab_core import gripper as G
from grasplab_core.errors import InputError
from grasplab_core.grasps import invert_transform, transform_points
from grasplab_core.store import open_store, validate_store
from grasplab_datagen.grasps.sampling import poses_from_chords
from grasplab_datagen.objects.library import library_index
from grasplab_datagen.scenes.assets import fork_contacts
from grasplab_datagen.scenes.build import ScenesConfig, build_scenes, scenes_summary
from grasplab_datagen.scenes.collide import SceneCollider
from grasplab_datagen.scenes.compose import support_pose
from grasplab_datagen.scenes.label import PerturbConfig, perturbations

EXT = np.array([0.6, 0.6, 0.6])


def _cfg(lib, grasps, **kw):
    base = {"library": str(lib), "grasps": str(grasps), "scenes": 4, "min_objects": 4, "max_objects": 6,
            "scenes_per_part": 2, "seed": 5}
    return ScenesConfig(**{**base, **kw})


@pytest.fixture(scope="module")
def col_store(lib_and_grasps, tmp_path_factory):
    lib, grasps = lib_and_grasps
    return build_scenes(_cfg(lib, grasps, variant="col"), tmp_path_factory.mktemp("col") / "ds", progress=False)


@pytest.fixture(scope="module")
def fork_store(lib_and_grasps, tmp_path_factory):
    lib, grasps = lib_and_grasps
    return build_scenes(_cfg(lib, grasps, variant="fork01"), tmp_path_factory.mktemp("f01") / "ds", progress=False)


def _scene(store_path, i):
    """Meshes in world frame and the grasps of scene i."""
    st = open_store(store_path, kind="scenes")
    lib = st.header["library"]
    index = library_index(lib)
    os_, gs = st.child_slice("scenes", "object_ends", i), st.child_slice("scenes", "grasp_ends", i)
    names = st["scene_objects"].strings("object_name")[os_]
    meshes = []
    for name, pose in zip(names, st["scene_objects"]["world_from_object"][os_], strict=True):
        m = trimesh.load(f"{lib}/{index[name]['mesh_path']}", force="mesh", process=False)
        m.apply_transform(pose)
        meshes.append((name, m, np.asarray(pose)))
    g = {k: np.asarray(st["grasps"][k][gs]) for k in st["grasps"]}
    return st, meshes, g, gs


def _reference_manager(meshes):
    """An independent collision check: trimesh's CollisionManager, support box + every object."""
    cm = trimesh.collision.CollisionManager()
    box = trimesh.creation.box(EXT)
    box.apply_transform(support_pose(EXT))
    cm.add_object("support", box)
    for k, (_, m, _) in enumerate(meshes):
        cm.add_object(f"o{k}", m)
    return cm


# --- analytic cases -------------------------------------------------------------------------------

def test_fork_contacts_of_a_box_grasped_across_its_faces():
    box = trimesh.creation.box([0.05, 0.04, 0.04])
    pose = poses_from_chords(np.array([[-0.025, 0, 0]]), np.array([[0.025, 0, 0]]), np.array([0.3]),
                             np.array([G.PAD_DEPTH]))
    c, ok = fork_contacts(box.vertices, box.faces, pose)
    assert ok[0]
    np.testing.assert_allclose(np.sort(c[0, :, 0]), [-0.025, 0.025], atol=1e-6)
    assert np.abs(c[0, :, 1:]).max() < 1e-6
    far = pose.copy()
    far[0, :3, 3] += [0.0, 0.0, 0.3]  # shift along x would still hit; lift the hand away instead
    far[0, :3, 3] = [0.0, 0.5, 0.0]
    assert not fork_contacts(box.vertices, box.faces, far)[1][0]


def _wall_scene():
    """A 4 cm box at the support centre and a thin wall 4 cm from its +x face."""
    block = trimesh.creation.box([0.04, 0.04, 0.04])
    wall = trimesh.creation.box([0.01, 0.3, 0.2])
    t_block, t_wall = np.eye(4), np.eye(4)
    t_block[2, 3] = 0.021
    t_wall[:3, 3] = [0.065, 0.0, 0.101]
    meshes = []
    for m, t in ((block, t_block), (wall, t_wall)):
        from grasplab_core.collision import bvh_model

        meshes.append((np.asarray(m.vertices), bvh_model(m.vertices, m.faces), t))
    return SceneCollider(EXT, support_pose(EXT), meshes), t_block


def _top_grasp(roll_about_z: float, height: float = 0.0):
    """Hand approaching the block straight down (z_hand = -z_world), closing along world x rotated by roll."""
    c, s = np.cos(roll_about_z), np.sin(roll_about_z)
    b = np.array([c, s, 0.0])
    a = np.array([0.0, 0.0, -1.0])
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = b, np.cross(a, b), a
    centre = np.array([0.0, 0.0, 0.03 + height])
    pose[:3, 3] = centre - G.PAD_DEPTH * a
    return pose


def test_grasp_through_a_wall_and_into_the_table():
    col, _ = _wall_scene()
    across_y = _top_grasp(np.pi / 2)  # fingers at y = +-0.04: clear of the wall
    across_x = _top_grasp(0.0)        # the +x finger lands inside the wall
    lifted = _top_grasp(np.pi / 2, height=0.3)
    sunk = _top_grasp(np.pi / 2, height=-0.05)  # finger tips 3 cm into the support
    got = col.collides(np.stack([across_y, across_x, lifted, sunk]), skip_object=np.array([0, 0, 0, 0]))
    assert got.tolist() == [False, True, False, True]
    # only the object named in skip_object is left out
    assert col.collides(np.stack([across_x] * 3), skip_object=np.array([1, -1, 0])).tolist() == [False, True, True]


def test_collider_agrees_with_trimesh_on_random_poses(rng):
    col, _ = _wall_scene()
    block = trimesh.creation.box([0.04, 0.04, 0.04])
    block.apply_translation([0, 0, 0.021])
    wall = trimesh.creation.box([0.01, 0.3, 0.2])
    wall.apply_translation([0.065, 0, 0.101])
    cm = trimesh.collision.CollisionManager()
    sup = trimesh.creation.box(EXT)
    sup.apply_transform(support_pose(EXT))
    for i, m in enumerate((sup, block, wall)):
        cm.add_object(str(i), m)
    from grasplab_core.sampling import random_rotations

    poses = np.tile(np.eye(4), (300, 1, 1))
    poses[:, :3, :3] = random_rotations(300, np.pi, rng)
    poses[:, :3, 3] = rng.uniform([-0.15, -0.15, -0.05], [0.15, 0.15, 0.25], size=(300, 3))
    ref = np.array([cm.in_collision_single(G.collision_mesh(), transform=p) for p in poses])
    assert 0.2 < ref.mean() < 0.9  # both outcomes are exercised
    np.testing.assert_array_equal(col.collides(poses), ref)


def test_perturbations_rotate_about_the_grasp_centre_within_bounds(rng):
    poses = np.tile(_top_grasp(0.3), (500, 1, 1))
    cfg = PerturbConfig()
    m = perturbations(poses, rng, cfg)
    moved = m @ poses
    centre = transform_points(poses, np.array([[0, 0, G.PAD_DEPTH]]))[:, 0]
    centre_new = transform_points(moved, np.array([[0, 0, G.PAD_DEPTH]]))[:, 0]
    shift = np.linalg.norm(centre_new - centre, axis=1)
    angle = np.arccos(np.clip((np.trace(m[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert shift.max() <= cfg.max_translation + 1e-9 and shift.max() > 0.8 * cfg.max_translation
    assert angle.max() <= cfg.max_angle + 1e-9 and angle.max() > 0.8 * cfg.max_angle


# --- scenes on a small library --------------------------------------------------------------------

def test_objects_rest_on_the_support_apart_in_stable_poses(col_store):
    st = open_store(col_store, kind="scenes")
    index = library_index(st.header["library"])
    cfg = ScenesConfig(**st.header["config"])
    for i in range(st.n("scenes")):
        _, meshes, _, _ = _scene(col_store, i)
        assert cfg.min_objects <= len(meshes) <= cfg.max_objects
        assert len({n for n, _, _ in meshes}) == len(meshes)  # distinct objects
        cm = trimesh.collision.CollisionManager()
        for k, (name, m, pose) in enumerate(meshes):
            lo, hi = m.bounds
            assert abs(lo[2] - cfg.gap) < 1e-6  # resting on the top, lifted by the gap
            assert np.all(np.abs([lo[:2], hi[:2]]) <= EXT[0] / 2 - cfg.margin + 1e-9)
            # the object's up direction is one of its stable poses' (yaw is free)
            up = pose[:3, :3].T @ [0, 0, 1]
            ups = np.einsum("pji,j->pi", index[name]["stable_poses"][:, :3, :3], [0, 0, 1])
            assert np.min(np.linalg.norm(ups - up, axis=1)) < 1e-9
            cm.add_object(str(k), m)
        assert not cm.in_collision_internal()


def test_fork01_grasps_are_collision_free_under_an_independent_check(fork_store):
    grip = G.collision_mesh()
    for i in range(2):
        _, meshes, g, _ = _scene(fork_store, i)
        assert len(g["contact_width"]) > 20 and g["collision_free"].all() and (g["col_label"] == -1).all()
        cm = _reference_manager(meshes)
        hits = [cm.in_collision_single(grip, transform=p.astype(np.float64)) for p in g["world_from_grasp"]]
        assert not any(hits)


def test_contacts_lie_on_the_grasped_object_surface(fork_store):
    _, meshes, g, _ = _scene(fork_store, 0)
    for k, (_, m, _) in enumerate(meshes):
        sel = g["scene_object"] == k
        if not sel.any():
            continue
        c = g["contacts"][sel].reshape(-1, 3).astype(np.float64)
        import open3d as o3d

        rs = o3d.t.geometry.RaycastingScene()
        rs.add_triangles(o3d.core.Tensor(m.vertices.astype(np.float32)), o3d.core.Tensor(m.faces.astype(np.uint32)))
        dist = rs.compute_distance(o3d.core.Tensor(c.astype(np.float32))).numpy()
        assert dist.max() < 1e-3
        np.testing.assert_allclose(g["contact_width"][sel], np.linalg.norm(g["contacts"][sel, 0] - g["contacts"][sel, 1], axis=1),
                                   atol=1e-6)


def test_col_labels_ratio_and_independent_check(col_store):
    grip = G.collision_mesh()
    st = open_store(col_store, kind="scenes")
    for i in range(st.n("scenes")):
        _, meshes, g, gs = _scene(col_store, i)
        kind, label = g["col_kind"], g["col_label"]
        n_valid, n1, n2 = (kind == 0).sum(), (kind == 1).sum(), (kind == 2).sum()
        assert n_valid > 0 and n_valid == n1 + n2 and n1 == n2  # 1:1 and half/half, per scene
        np.testing.assert_array_equal(label, (kind > 0).astype(np.int8))
        assert np.all(np.diff(g["scene_object"]) >= 0)  # each object's grasps contiguous
        cm = _reference_manager(meshes)
        rng = np.random.default_rng(i)
        sample = rng.permutation(len(kind))[:120]
        hits = np.array([cm.in_collision_single(grip, transform=g["world_from_grasp"][j].astype(np.float64))
                         for j in sample])
        np.testing.assert_array_equal(hits, label[sample] == 1)
        # perturbed grasps come from a stored valid grasp of this scene, within the perturbation bounds
        src = g["source_grasp"][kind == 2]
        assert np.all((src >= gs.start) & (src < gs.stop))
        assert np.all(kind[src - gs.start] == 0)
        m = g["world_from_grasp"][kind == 2].astype(np.float64) @ invert_transform(g["world_from_grasp"][src - gs.start])
        angle = np.arccos(np.clip((np.trace(m[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1, 1))
        assert angle.max() <= 0.261 + 1e-3
        assert (g["object_grasp"][kind == 2] == -1).all() and (g["object_grasp"][kind < 2] >= 0).all()


def test_same_seed_same_scenes_whatever_the_part_size_and_variant(lib_and_grasps, col_store, fork_store, tmp_path):
    lib, grasps = lib_and_grasps
    other = build_scenes(_cfg(lib, grasps, variant="col", scenes_per_part=3), tmp_path / "p3", progress=False)
    a, b = open_store(col_store), open_store(other)
    for group in ("scenes", "scene_objects", "grasps"):
        for key in a[group]:
            np.testing.assert_array_equal(a[group][key][:], b[group][key][:], err_msg=f"{group}/{key}")
    f = open_store(fork_store)
    np.testing.assert_array_equal(a["scene_objects"]["world_from_object"][:], f["scene_objects"]["world_from_object"][:])


def test_resume_after_a_lost_part_and_more_scenes(lib_and_grasps, col_store, tmp_path):
    lib, grasps = lib_and_grasps
    cfg = _cfg(lib, grasps, variant="col", scenes=3)
    out = tmp_path / "ds"
    build_scenes(cfg, out, progress=False)
    (out / "parts" / "part-0000000.npz").unlink()      # as if killed before this part was written
    (out / "parts" / ".tmp-123-part-0000000.npz").write_bytes(b"half")  # a dead writer's leftover
    keep = (out / "parts" / "part-0000001.npz").stat().st_mtime_ns
    path = build_scenes(cfg.replace(scenes=4), out, progress=False)
    assert validate_store(path) == []
    a, b = open_store(col_store), open_store(path)
    np.testing.assert_array_equal(a["grasps"]["world_from_grasp"][:], b["grasps"]["world_from_grasp"][:])
    assert (out / "parts" / "part-0000001.npz").stat().st_mtime_ns != keep  # the short part was redone
    with pytest.raises(InputError, match="another configuration"):
        build_scenes(cfg.replace(min_objects=5), out, progress=False)


def test_a_part_left_by_a_grasplab_of_another_schema_is_made_again(lib_and_grasps, col_store, tmp_path):
    """A part file from before schema 2.0 (``grasps/width``, no stamp) in a resumed folder is remade,
    not assembled (which failed with a traceback on the unknown array): the store equals a fresh one."""
    lib, grasps = lib_and_grasps
    cfg = _cfg(lib, grasps, variant="col", scenes=4)  # col_store's scenes
    out = tmp_path / "ds"
    build_scenes(cfg, out, progress=False)
    part = out / "parts" / "part-0000000.npz"
    with np.load(part, allow_pickle=False) as z:
        old = {("grasps/width" if k == "grasps/contact_width" else k): z[k] for k in z.files if k != "schema_version"}
    with open(part, "wb") as f:
        np.savez(f, **old)
    path = build_scenes(cfg, out, progress=False)
    assert validate_store(path) == []
    with np.load(part, allow_pickle=False) as z:
        assert "grasps/contact_width" in z.files and str(z["schema_version"]) == "2.0"
    a, b = open_store(col_store), open_store(path)
    for key in a["grasps"]:
        np.testing.assert_array_equal(a["grasps"][key][:], b["grasps"][key][:], err_msg=key)


def test_bad_input_is_refused_before_any_work(lib_and_grasps, tmp_path):
    lib, grasps = lib_and_grasps
    empty = tmp_path / "nograsps"
    empty.mkdir()
    with pytest.raises(InputError, match="no grasp files"):
        build_scenes(_cfg(lib, empty), tmp_path / "a", progress=False)
    with pytest.raises(InputError, match="too small: 10 objects"):
        build_scenes(_cfg(lib, grasps, min_objects=11, max_objects=12), tmp_path / "b", progress=False)
    with pytest.raises(InputError, match="support too small"):
        build_scenes(_cfg(lib, grasps, support_extents=(0.12, 0.12, 0.1)), tmp_path / "c", progress=False)
    with pytest.raises(InputError, match="no library.zarr"):
        build_scenes(_cfg(tmp_path, grasps), tmp_path / "d", progress=False)
    assert not any((tmp_path / x).exists() for x in "abcd")


def test_cli_scenes_inspect_show_export(lib_and_grasps, tmp_path):
    from click.testing import CliRunner
    from grasplab_datagen.cli import cli

    lib, grasps = lib_and_grasps
    out = tmp_path / "ds"
    r = CliRunner().invoke(cli, ["scenes", "--variant", "col", "--scenes", "2", "--library", str(lib), "--grasps",
                                 str(grasps), "--out", str(out), "--min-objects", "4", "--max-objects", "5"])
    assert r.exit_code == 0, r.output
    assert "scenes with 1:1 2/2" in r.output
    r = CliRunner().invoke(cli, ["inspect", str(out), "--json"])
    import json

    s = json.loads(r.output)
    assert s["scenes"] == 2 and s["col"]["valid_fraction"] == 0.5 and s == scenes_summary(out)
    assert CliRunner().invoke(cli, ["validate", str(out)]).exit_code == 0
    png = tmp_path / "s.png"
    r = CliRunner().invoke(cli, ["show-scene", str(out), "1", "--out", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:4] == b"\x89PNG"
    r = CliRunner().invoke(cli, ["show-scene", str(out), "7", "--out", str(png)])
    assert r.exit_code != 0 and "out of range" in str(r.exception)
    r = CliRunner().invoke(cli, ["scenes", "--library", str(lib), "--grasps", str(grasps), "--out", str(out),
                                 "--min-objects", "6", "--max-objects", "5"])
    assert r.exit_code != 0 and "max_objects 5 < min_objects 6" in str(r.exception)


def test_export_cgn_places_centred_meshes_like_our_poses(fork_store, tmp_path):
    from grasplab_datagen.scenes.export import export_cgn

    assert export_cgn(fork_store, tmp_path, progress=False) == 4
    st, meshes, g, _ = _scene(fork_store, 1)
    z = np.load(tmp_path / "scene_contacts" / "000001.npz")
    assert set(z.files) == {"obj_paths", "obj_scales", "obj_transforms", "grasp_transforms",
                            "scene_contact_points", "obj_grasp_idcs"}
    lib = st.header["library"]
    lift = np.eye(4)
    lift[2, 3] = EXT[2] / 2  # Contact-GraspNet's support sits at the identity
    for path, t, (_, m, _) in zip(z["obj_paths"], z["obj_transforms"], meshes, strict=True):
        raw = trimesh.load(f"{lib}/{path}", force="mesh", process=False)
        raw.apply_translation(-raw.vertices.mean(axis=0))  # what Contact-GraspNet's loader does
        np.testing.assert_allclose(transform_points(t, raw.vertices), transform_points(lift, m.vertices), atol=1e-9)
    assert z["obj_grasp_idcs"][-1] == len(z["grasp_transforms"]) == len(g["contact_width"])
    counts = np.diff(np.concatenate([[0], z["obj_grasp_idcs"]]))
    np.testing.assert_array_equal(counts, np.bincount(g["scene_object"], minlength=len(meshes)))
    np.testing.assert_allclose(z["scene_contact_points"], transform_points(lift, g["contacts"].reshape(-1, 3)).reshape(-1, 2, 3),
                               atol=1e-6)


def test_registered_grasps_store_gives_the_same_scenes(lib_and_grasps, col_store, tmp_path):
    """Scenes read from grasps.zarr (the shared-schema registration) equal scenes read from the .h5 files."""
    import shutil

    from grasplab_core.store import validate_store
    from grasplab_datagen.grasps.acronym_h5 import read_grasps
    from grasplab_datagen.grasps.register import GraspsIndex, is_registered, register_grasps

    lib, grasps = lib_and_grasps
    copy = tmp_path / "grasps"
    shutil.copytree(grasps, copy)
    assert not is_registered(copy)
    path = register_grasps(copy, library=lib)
    assert is_registered(copy) and validate_store(path) == []
    idx = GraspsIndex(copy)
    name = idx.names[3]
    t, s = idx.grasps(name)
    g = read_grasps(copy / f"{name}.h5")
    np.testing.assert_array_equal(t, g.transforms)
    np.testing.assert_array_equal(s, g.success > 0)
    assert idx.splits[3] == "seen" and idx.n_success(name) == int((g.success > 0).sum())
    other = build_scenes(_cfg(lib, copy, variant="col"), tmp_path / "ds", progress=False)
    a, b = open_store(col_store), open_store(other)
    for group in ("scenes", "scene_objects", "grasps"):
        for key in a[group]:
            np.testing.assert_array_equal(a[group][key][:], b[group][key][:], err_msg=f"{group}/{key}")
    # a newer .h5 makes the registration stale: readers fall back to the files until it is redone
    (copy / f"{name}.h5").touch()
    assert not is_registered(copy)
