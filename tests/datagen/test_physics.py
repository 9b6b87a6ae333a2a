"""The pybullet shake test: placement invariance, coupled fingers, margins, inertia, ACRONYM relabelling."""

import json
from dataclasses import replace

import h5py
import numpy as np
import pytest
import trimesh
from grasplab_core import gripper as G
from grasplab_datagen.grasps.physics import PhysicsConfig, ShakeSimulator, principal_inertia
from grasplab_datagen.grasps.sampling import poses_from_chords, sample_antipodal
from grasplab_datagen.objects.hulls import shrink_hull

BOX = trimesh.creation.box([0.04, 0.03, 0.05])
BOX_MASS = 150 * 0.04 * 0.03 * 0.05
# a short protocol: the properties below are structural and hold for any constants
QUICK = PhysicsConfig(close_seconds=0.35, settle_seconds=0.1, shake_seconds=0.25)


def test_label_is_the_same_in_any_order_chunking_and_batch_of_500_poses():
    s = sample_antipodal(BOX.vertices, BOX.faces, 500, seed=3)
    poses = s.obj_from_grasp
    assert len(poses) == 500
    with ShakeSimulator([BOX.vertices], BOX_MASS, np.zeros(3), 1.0, QUICK) as sim:
        ref = sim.label(poses)
        perm = np.random.default_rng(0).permutation(len(poses))
        shuffled = sim.label(poses[perm])
        chunked = [sim.label(poses[i:i + 7]) for i in range(0, len(poses), 7)]
    back = np.empty(len(poses), dtype=np.int64)
    back[perm] = shuffled.success
    assert 0.05 < ref.success.mean() < 0.95  # both outcomes occur: the comparison is not trivial
    np.testing.assert_array_equal(back, ref.success)
    np.testing.assert_array_equal(np.concatenate([c.success for c in chunked]), ref.success)
    # not just the labels: the whole trajectory is bit-identical
    lin = np.empty(len(poses))
    lin[perm] = shuffled.shaking_linear
    np.testing.assert_array_equal(lin, ref.shaking_linear)
    np.testing.assert_array_equal(np.concatenate([c.shaking_linear for c in chunked]), ref.shaking_linear)


def test_fingers_stay_coupled_when_gravity_pulls_along_the_closing_axis():
    # closing axis vertical: the box's weight pulls box and fingers down along it; uncoupled fingers
    # would slide down together until the lower one hits its stop (4 cm of asymmetry)
    chord = np.array([[0.0, 0.0, -0.015], [0.0, 0.0, 0.015]]), np.array([[0.0, 0.0, 0.015], [0.0, 0.0, -0.015]])
    poses = poses_from_chords(chord[0], chord[1], np.array([0.0, 1.0]), G.PAD_DEPTH)
    heavy = trimesh.creation.box([0.04, 0.04, 0.03])
    # friction 0.5: the shake tilts the closing axis, and at the calibrated 0.18 the 300 g box may slip out
    # sideways (2 mu F = 2.9 N against 2.9 N of weight); what is tested here is the coupling
    with ShakeSimulator([heavy.vertices], 0.3, np.zeros(3), 1.0, replace(QUICK, finger_friction=0.5)) as sim:
        r = sim.label(poses)
    assert r.success.tolist() == [1, 1]
    np.testing.assert_allclose(r.fingers.sum(axis=1), 0.03, atol=4e-3)  # closed on the 3 cm box (a little in it)
    assert np.all(np.abs(r.fingers[:, 0] - r.fingers[:, 1]) < 3e-3), r.fingers  # uncoupled: about 2 cm


def test_a_squarely_held_light_cube_stays_held_at_every_roll_at_the_default_settings():
    # 10 g cube, pads across two faces through its centre, 8 N at effective friction 0.18: 2.9 N of
    # friction against 0.09 N of weight (and < 0.1 N for the shake's accelerations), so every roll
    # about the closing axis must hold through the full default shake. At one solver step per
    # 1/240 s in the shake, Bullet lets the cube spin out at 11 of these 12 rolls (at the previous
    # default, a gentler shake, at 3; docs/physics.md).
    cube = trimesh.creation.box([0.04, 0.04, 0.04])
    rolls = np.linspace(0.0, np.pi, 13)[:-1]
    n = len(rolls)
    poses = poses_from_chords(np.tile([[-0.02, 0.0, 0.0]], (n, 1)), np.tile([[0.02, 0.0, 0.0]], (n, 1)), rolls,
                              np.full(n, G.PAD_DEPTH))
    with ShakeSimulator([cube.vertices], 150 * 0.04 ** 3, np.zeros(3), 1.0, PhysicsConfig()) as sim:
        r = sim.label(poses)
    assert r.success.tolist() == [1] * n
    # held firmly, not caught again after a spin: the cube turns by 0.01-0.05 rad in the hand and moves
    # under 1 mm (at 12 solver iterations one roll creeps 1.3 cm and 0.2 rad); one that spun out
    # turns by 1.5-3 rad
    assert np.all(r.shaking_angular < 0.1), r.shaking_angular
    assert np.all(r.shaking_linear < 0.003), r.shaking_linear


def test_box_held_by_friction_only_up_to_its_limit():
    # closing axis horizontal, pads on two vertical faces: only friction (2 mu F) carries the weight
    pose = poses_from_chords(np.array([[-0.02, 0, 0]]), np.array([[0.02, 0, 0]]), np.array([np.pi / 2]),
                             G.PAD_DEPTH)
    cfg = replace(QUICK, close_force=10.0, finger_friction=0.5, shake_seconds=0.0)  # 2 mu F = 10 N
    held = []
    for mass in (0.3, 3.0):  # 2.9 N and 29 N of weight
        with ShakeSimulator([BOX.vertices], mass, np.zeros(3), 1.0, cfg) as sim:
            held.append(int(sim.label(pose).success[0]))
    assert held == [1, 0]


@pytest.mark.parametrize("margin", [0.0005, 0.002])
def test_a_hull_shrunk_by_the_margin_collides_at_its_true_surface(margin):
    import pybullet as pb
    from grasplab_datagen.objects.hulls import write_hull_obj

    cube = np.array([[x, y, z] for x in (-0.01, 0.01) for y in (-0.01, 0.01) for z in (-0.01, 0.01)])
    c = pb.connect(pb.DIRECT)
    try:
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as tmp:
            dist = {}
            for name, verts in (("raw", cube), ("shrunk", shrink_hull(cube, margin))):
                f = Path(tmp) / f"{name}.obj"
                write_hull_obj(f, [verts])
                shape = pb.createCollisionShape(pb.GEOM_MESH, fileName=str(f), physicsClientId=c)
                a = pb.createMultiBody(1, shape, basePosition=[0, 0, 0], physicsClientId=c)
                b = pb.createMultiBody(1, shape, basePosition=[0.03, 0, 0], physicsClientId=c)  # faces 1 cm apart
                for body in (a, b):
                    pb.changeDynamics(body, -1, collisionMargin=margin, physicsClientId=c)
                dist[name] = min(p[8] for p in pb.getClosestPoints(a, b, 0.1, physicsClientId=c))
                pb.resetSimulation(physicsClientId=c)
    finally:
        pb.disconnect(c)
    assert dist["raw"] == pytest.approx(0.01 - 2 * margin, abs=1e-6)  # Bullet grows each hull by the margin
    assert dist["shrunk"] == pytest.approx(0.01, abs=1e-6)


def test_shrink_hull_moves_every_face_in_and_keeps_thin_hulls_alive():
    cube = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 2)], float)
    s = shrink_hull(cube, 0.1)
    np.testing.assert_allclose(s.min(axis=0), [0.1, 0.1, 0.1], atol=1e-9)
    np.testing.assert_allclose(s.max(axis=0), [0.9, 0.9, 1.9], atol=1e-9)
    thin = shrink_hull(cube, 0.7)  # thinner (1) than twice the offset: kept as a small hull inside
    assert np.all(thin > 0) and np.all(thin[:, :2] < 1) and len(thin) >= 4


def test_the_hands_links_get_pybullets_box_inertias_not_the_urdfs():
    """gripper_urdf's docstring: without URDF_USE_INERTIA_FROM_FILE, pybullet replaces the written inertias
    by the box inertia of each link's collision shape (the calibrated physics runs with these)."""
    import pybullet as pb

    with ShakeSimulator([BOX.vertices], BOX_MASS, np.zeros(3), 1.0, QUICK) as sim:
        g = pb.loadURDF(str(sim._urdf), [0, 0, 0], [0, 0, 0, 1], physicsClientId=sim.client)
        got = [pb.getDynamicsInfo(g, j, physicsClientId=sim.client) for j in (-1, 0, 1)]
    written = {-1: QUICK.hand_mass * 2e-3, 0: QUICK.finger_mass * 1e-3, 1: QUICK.finger_mass * 1e-3}
    stated = {-1: [0.87e-3, 3.27e-3, 2.98e-3], 0: [5.4e-6, 5.8e-6, 2.2e-6], 1: [5.4e-6, 5.8e-6, 2.2e-6]}
    for j, info in zip((-1, 0, 1), got, strict=True):
        assert info[0] == pytest.approx(QUICK.hand_mass if j < 0 else QUICK.finger_mass)
        np.testing.assert_allclose(info[2], stated[j], rtol=0.03)
        assert not np.allclose(info[2], written[j], rtol=0.1)


def test_principal_inertia_reconstructs_a_rotated_tensor():
    rot = trimesh.transformations.rotation_matrix(0.7, [1, 2, 3])[:3, :3]
    tensor = rot @ np.diag([1e-4, 3e-4, 5e-4]) @ rot.T
    moments, axes = principal_inertia(tensor)
    np.testing.assert_allclose(np.sort(moments), [1e-4, 3e-4, 5e-4], rtol=1e-9)
    np.testing.assert_allclose(axes @ np.diag(moments) @ axes.T, tensor, atol=1e-15)
    assert np.linalg.det(axes) == pytest.approx(1.0)
    sim = ShakeSimulator([BOX.vertices], BOX_MASS, np.array([0.001, 0.0, 0.0]), 1.0, QUICK, inertia=tensor)
    try:
        np.testing.assert_allclose(sim.obj_from_inertial[:3, 3], [0.001, 0, 0])
        r = sim.obj_from_inertial[:3, :3]
        np.testing.assert_allclose(r @ np.diag(sim.moments) @ r.T, tensor, atol=1e-15)
    finally:
        sim.close()


def _acronym_root(tmp_path, size=(0.04, 0.03, 0.05), mass=0.05, n=24):
    """A one-object ACRONYM root: a box mesh in 'mm' (scale 0.001), FleX-style labels, its own mass."""
    root = tmp_path / "acronym"
    (root / "grasps").mkdir(parents=True)
    (root / "meshes" / "Box").mkdir(parents=True)
    box = trimesh.creation.box(np.asarray(size) * 1000)
    box.export(root / "meshes" / "Box" / "b1.obj")
    metres = box.copy()
    metres.apply_scale(0.001)
    s = sample_antipodal(metres.vertices, metres.faces, n, seed=0)
    flex = (np.arange(len(s.obj_from_grasp)) % 3 != 0).astype(np.int64)
    with h5py.File(root / "grasps" / "Box_b1_0.001.h5", "w") as h:
        h["object/file"] = b"meshes/Box/b1.obj"
        h["object/scale"] = 0.001
        h["object/mass"] = mass
        h["object/com"] = np.array([0.001, 0.0, 0.0])
        h["grasps/transforms"] = s.obj_from_grasp
        h["grasps/qualities/flex/object_in_gripper"] = flex
    return root, s.obj_from_grasp, flex


def test_acronym_source_keeps_mass_and_com_and_never_drops_big_objects(tmp_path):
    from grasplab_core.store import open_store
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.objects.library import build_library

    root, _, _ = _acronym_root(tmp_path, size=(0.12, 0.09, 0.1), mass=0.05, n=0)  # wider than the Panda opens
    build_library(LibraryConfig(source="acronym", root=str(root), hulls=False), tmp_path / "lib", progress=False)
    o = open_store(tmp_path / "lib" / "library.zarr", kind="library")["objects"]
    assert o["mass"][0] == pytest.approx(0.05)
    np.testing.assert_allclose(o["com"][0], [0.001, 0, 0], atol=1e-12)
    np.testing.assert_allclose(np.sort(o["extents"][0]), [0.09, 0.1, 0.12], atol=1e-6)  # kept, not rescaled
    box = trimesh.creation.box([0.12, 0.09, 0.1])
    box.density = 0.05 / box.volume  # the inertia scales with the given mass, moved to the given COM
    d = np.array([0.001, 0.0, 0.0])
    expected = box.moment_inertia + 0.05 * ((d @ d) * np.eye(3) - np.outer(d, d))
    np.testing.assert_allclose(o["inertia"][0], expected, rtol=1e-6, atol=1e-12)
    # the graspability filter runs only when asked, and names the reason
    from grasplab_core.errors import InputError

    with pytest.raises(InputError, match="too wide for the Panda"):
        build_library(LibraryConfig(source="acronym", root=str(root), hulls=False, graspable_only=True),
                      tmp_path / "lib2", progress=False)


def test_folder_source_keeps_its_scale_when_asked(tmp_path):
    from grasplab_core.store import open_store
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.objects.library import build_library

    (tmp_path / "m").mkdir()
    trimesh.creation.box([300, 20, 40]).export(tmp_path / "m" / "long.obj")  # 30 cm at 1 mm units
    for keep, longest in ((False, 0.2), (True, 0.3)):
        out = tmp_path / f"lib{keep}"
        build_library(LibraryConfig(source=str(tmp_path / "m"), units_scale=0.001, keep_scale=keep, hulls=False),
                      out, progress=False)
        ext = open_store(out / "library.zarr", kind="library")["objects"]["extents"][0]
        assert max(ext) == pytest.approx(longest, rel=1e-6)


def test_datagen_label_adds_pybullet_labels_next_to_flex_untouched(tmp_path):
    from click.testing import CliRunner
    from grasplab_datagen.cli import cli
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.acronym_h5 import read_grasps
    from grasplab_datagen.objects.library import build_library

    root, poses, flex = _acronym_root(tmp_path)
    lib = tmp_path / "lib"
    build_library(LibraryConfig(source="acronym", root=str(root)), lib, progress=False)
    out = tmp_path / "labels"
    res = CliRunner().invoke(cli, ["label", "--library", str(lib), "--grasps", str(root / "grasps"), "--out", str(out),
                                   "--physics", "shake_seconds=0.25", "--physics", "close_seconds=0.35"])
    assert res.exit_code == 0, res.output
    f = out / "Box_b1_0.001.h5"
    ours, theirs = read_grasps(f, "pybullet"), read_grasps(f, "flex")
    np.testing.assert_array_equal(theirs.success, flex)  # FleX labels untouched
    np.testing.assert_array_equal(ours.transforms, poses)
    hulls, mass, com, friction, inertia = _lib_object(lib)
    cfg = replace(PhysicsConfig(), shake_seconds=0.25, close_seconds=0.35)
    with ShakeSimulator(hulls, mass, com, friction, cfg, inertia=inertia) as sim:
        np.testing.assert_array_equal(ours.success, sim.label(poses).success)  # the labels of the physics itself
    summary = json.loads((out / "summary.json").read_text())["objects"][0]
    po = float((ours.success == flex).mean())
    assert summary["flex"]["agreement"] == pytest.approx(po)
    assert summary["grasps"] == len(poses) and "flex" in res.output and "kappa" in res.output
    assert not (out / ".parts").exists()
    # an unknown physics constant is a usage error that names the option
    bad = CliRunner().invoke(cli, ["label", "--library", str(lib), "--grasps", str(root / "grasps"),
                                   "--out", str(tmp_path / "x"), "--physics", "frobnicate=1"])
    assert bad.exit_code == 2 and "--physics" in bad.output and "frobnicate" in bad.output


def _lib_object(lib):
    from grasplab_datagen.grasps.label import library_rows
    from grasplab_datagen.objects.hulls import read_hull_obj

    _, rows = library_rows(lib)
    r = rows[0]
    return read_hull_obj(lib / r["hull_path"]), r["mass"], np.asarray(r["com"]), r["friction"], np.asarray(r["inertia"])


def test_a_labelling_folder_refuses_a_resume_with_other_physics_constants_or_from_before_they_were_recorded(tmp_path):
    from grasplab_core.errors import InputError
    from grasplab_datagen.grasps.physics import record_physics

    out = tmp_path / "labels"
    out.mkdir()
    record_physics(out, PhysicsConfig())
    record_physics(out, PhysicsConfig())  # the same constants: a resume goes on
    assert json.loads((out / "physics.json").read_text())["finger_friction"] == PhysicsConfig().finger_friction
    with pytest.raises(InputError, match=r"finger_friction was 0\.18, now 0\.3; 1 differ"):
        record_physics(out, replace(PhysicsConfig(), finger_friction=0.3))
    old = tmp_path / "old"  # a run of a version that did not record them: its defaults are unknown
    old.mkdir()
    (old / "config.json").write_text("{}")
    with pytest.raises(InputError, match="from before their physics constants were recorded"):
        record_physics(old, PhysicsConfig())
    (out / "physics.json").write_text("[1, 2]")
    with pytest.raises(InputError, match="not a physics record"):
        record_physics(out, PhysicsConfig())
