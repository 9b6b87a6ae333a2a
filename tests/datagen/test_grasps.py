import h5py
import numpy as np
import pytest
import trimesh
from grasplab_core import gripper as G
from grasplab_datagen.grasps.acronym_h5 import ObjectGrasps, read_grasps, write_grasps
from grasplab_datagen.grasps.physics import LOST_DISTANCE, PhysicsConfig, ShakeSimulator
from grasplab_datagen.grasps.sampling import GripperCollider, SamplingConfig, poses_from_chords, sample_antipodal

BOX = trimesh.creation.box([0.04, 0.04, 0.04])
BOX_MASS = 150 * 0.04 ** 3


def _across_faces(roll=0.0, depth=0.0, shift=(0.0, 0.0, 0.0)):
    """The Panda across two faces of BOX, pads' centre line ``depth`` deeper than the box centre."""
    pose = poses_from_chords(np.array([[-0.02, 0, 0]]), np.array([[0.02, 0, 0]]), np.array([roll]),
                             np.array([G.PAD_DEPTH - depth]))[0]
    pose[:3, 3] += shift
    return pose


def test_box_across_faces_succeeds_edge_and_miss_fail():
    poses = np.stack([
        _across_faces(),                       # squarely across two faces
        _across_faces(roll=1.0),               # rolled about the closing axis: same faces
        _across_faces(shift=(0, 0.028, 0)),    # pads only graze an edge (2 mm overlap)
        _across_faces(shift=(0, 0.2, 0)),      # misses the object entirely
        _across_faces(depth=-0.03),            # fingertips stop short of the box
    ])
    with ShakeSimulator([BOX.vertices], BOX_MASS, np.zeros(3), 1.0) as sim:
        r = sim.label(poses)
    assert r.success.tolist() == [1, 1, 0, 0, 0]
    assert r.shaking_linear[0] < 0.01  # held firmly
    assert r.shaking_linear[3] > LOST_DISTANCE  # fell away: the simulation stopped once it was 5 cm away


def test_heavier_and_slipperier_lowers_success():
    s = sample_antipodal(BOX.vertices, BOX.faces, 32, seed=0)
    with ShakeSimulator([BOX.vertices], BOX_MASS, np.zeros(3), 1.0) as sim:
        light = sim.label(s.obj_from_grasp).success.mean()
    with ShakeSimulator([BOX.vertices], 2.0, np.zeros(3), 0.2) as sim:
        heavy = sim.label(s.obj_from_grasp).success.mean()
    assert light > 0.3  # sampled grasps on a light cube: many hold at the calibrated friction (0.18 effective)
    assert heavy < 0.5 * light, (light, heavy)


def test_sampler_box_widths_and_no_collisions():
    s = sample_antipodal(BOX.vertices, BOX.faces, 200, seed=1)
    assert len(s.obj_from_grasp) == 200
    # every chord of a cube through face points along the inward normal is 4 cm
    np.testing.assert_allclose(s.chord_width, 0.04, atol=1e-5)
    # the chord midpoint sits at (0, 0, depth) of the hand frame (ACRONYM: 0.100 m, no jitter);
    # the closing axis runs along the chord
    mid = s.contacts.mean(axis=1)
    local = np.einsum("nji,nj->ni", s.obj_from_grasp[:, :3, :3], mid - s.obj_from_grasp[:, :3, 3])
    np.testing.assert_allclose(local, np.tile([0.0, 0.0, SamplingConfig().depth], (len(local), 1)), atol=1e-9)
    b = s.contacts[:, 1] - s.contacts[:, 0]
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", b / 0.04, s.obj_from_grasp[:, :3, 0])), 1, atol=1e-6)
    # an independent check with trimesh's collision manager agrees: none collide
    cm = trimesh.collision.CollisionManager()
    cm.add_object("box", BOX)
    grip = G.collision_mesh()
    assert not any(cm.in_collision_single(grip, transform=t) for t in s.obj_from_grasp[:50])
    assert s.rejected["collision"] > 0  # the check is exercised: some candidates hit the box


def test_collider_flags_a_grasp_through_the_object():
    c = GripperCollider(BOX.vertices, BOX.faces)
    inside = np.eye(4)
    inside[2, 3] = -0.05  # the palm inside the box
    assert c.collides(np.stack([_across_faces(), inside])).tolist() == [False, True]


def test_too_wide_object_is_never_sampled():
    big = trimesh.creation.box([0.1, 0.1, 0.1])
    s = sample_antipodal(big.vertices, big.faces, 10, seed=0)
    assert len(s.obj_from_grasp) == 0
    assert s.rejected["too_wide"] == s.tries - s.rejected["no_chord"]


def test_same_seed_same_grasps():
    a = sample_antipodal(BOX.vertices, BOX.faces, 20, seed=5)
    b = sample_antipodal(BOX.vertices, BOX.faces, 20, seed=5)
    np.testing.assert_array_equal(a.obj_from_grasp, b.obj_from_grasp)


def test_h5_roundtrip_and_acronym_fixture(tmp_path):
    rng = np.random.default_rng(0)
    t = np.tile(np.eye(4), (5, 1, 1))
    t[:, :3, 3] = rng.normal(size=(5, 3))
    g = ObjectGrasps(t, np.array([1, 0, 1, 1, 0]), "pybullet", "meshes/box.obj", 1.0, mass=0.01, density=150,
                     friction=1.0, volume=6.4e-5, motion={"shaking_linear": np.arange(5.0)},
                     extra={"chord_width": np.full(5, 0.04)}, attrs={"summary": {"n": 5}})
    back = read_grasps(write_grasps(tmp_path / "box.h5", g))
    np.testing.assert_array_equal(back.transforms, t)
    assert back.success.tolist() == [1, 0, 1, 1, 0] and back.simulator == "pybullet"
    assert back.attrs["summary"]["n"] == 5 and back.extra["chord_width"].shape == (5,)
    # a file with exactly ACRONYM's keys and dtypes (as in the released Mug file)
    f = tmp_path / "Mug_10f6e09036350e92b3f21f1137c3c347_0.0002682457830986903.h5"
    with h5py.File(f, "w") as h:
        h["grasps/transforms"] = np.tile(np.eye(4), (3, 1, 1)).astype(np.float64)
        h["grasps/qualities/flex/object_in_gripper"] = np.array([1, 1, 0], dtype=np.int64)
        for k in ("closing_linear", "closing_angular", "shaking_linear", "shaking_angular"):
            h[f"grasps/qualities/flex/object_motion_during_{k}"] = np.zeros(3)
        h["gripper/type"] = np.bytes_("panda")
        h["gripper/configuration"] = np.array([0.04])
        h["object/file"] = np.bytes_("meshes/Mug/10f6e09036350e92b3f21f1137c3c347.obj")
        h["object/scale"] = 0.0002682457830986903
        h["object/mass"] = 0.01309
        h["object/density"] = 150.0
        h["object/friction"] = 1.0
        h["object/volume"] = 8.7e-5
        h["object/com"] = np.zeros(3)
        h["object/inertia"] = np.eye(3) * 1e-6
    a = read_grasps(f)
    assert a.simulator == "flex" and a.success.tolist() == [1, 1, 0]
    assert a.object_file.endswith("10f6e09036350e92b3f21f1137c3c347.obj")
    assert a.object_scale == pytest.approx(0.0002682457830986903) and a.density == 150.0
    assert set(a.motion) == {"closing_linear", "closing_angular", "shaking_linear", "shaking_angular"}
    from click.testing import CliRunner
    from grasplab_datagen.cli import cli
    from grasplab_datagen.grasps.register import GraspsIndex

    acronym = tmp_path / "acronym"
    acronym.mkdir()
    f.rename(acronym / f.name)  # a folder of real ACRONYM files registers through the CLI
    r = CliRunner().invoke(cli, ["register-grasps", str(acronym)])
    assert r.exit_code == 0, r.output
    idx = GraspsIndex(acronym)
    assert idx.names == [f.stem] and idx.splits == ["unknown"] and idx.n_success(f.stem) == 2
    (tmp_path / "bad.h5").write_bytes(b"nope")
    with pytest.raises(Exception, match="not an HDF5 file"):
        read_grasps(tmp_path / "bad.h5")


def test_label_library_end_to_end(tmp_path):
    from click.testing import CliRunner
    from grasplab_datagen.cli import cli
    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.grasps.label import GraspsConfig, grasps_summary, label_library
    from grasplab_datagen.objects.library import build_library

    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.box([0.04, 0.05, 0.06]).export(meshes / "block.obj")
    trimesh.creation.box([0.2, 0.2, 0.2]).export(meshes / "crate.obj")  # rescaled to 7 cm by the library
    lib = tmp_path / "lib"
    build_library(LibraryConfig(source=str(meshes), similar_fraction=0.0), lib, progress=False)
    out = tmp_path / "grasps"
    cfg = GraspsConfig(library=str(lib), grasps_per_object=16, seed=3)
    res = label_library(cfg, out, progress=False)
    assert {r["name"] for r in res} == {"block", "crate"}
    g = read_grasps(out / "block.h5")
    assert len(g.success) == 16 and g.simulator == "pybullet"
    assert g.attrs["physics"]["close_force"] == PhysicsConfig().close_force
    stamp = (out / "block.h5").stat().st_mtime_ns
    again = label_library(cfg, out, progress=False)  # resumes: nothing redone, same labels
    assert (out / "block.h5").stat().st_mtime_ns == stamp and all(r.get("resumed") for r in again)
    s = grasps_summary(out)
    assert s["objects"] == 2 and s["grasps"] == 32
    # the summary's success rate is the mean over objects of each file's own rate
    rates = [np.mean(read_grasps(out / f"{n}.h5").success) for n in ("block", "crate")]
    assert s["success_rate"]["mean"] == pytest.approx(np.mean(rates))
    png = tmp_path / "block.png"
    r = CliRunner().invoke(cli, ["show-grasps", str(out), "block", "--out", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:4] == b"\x89PNG"
    r = CliRunner().invoke(cli, ["inspect", str(out)])
    assert "grasps: 32 on 2 objects" in r.output and "grasps.zarr up to date" in r.output
    from grasplab_datagen.grasps.register import GraspsIndex

    idx = GraspsIndex(out)  # registered with the shared schema by the run itself
    assert sorted(idx.names) == ["block", "crate"]
    t, ok = idx.grasps("block")
    np.testing.assert_array_equal(t, g.transforms)
    np.testing.assert_array_equal(ok, g.success > 0)
    assert idx.success_rate[idx.names.index("block")] == pytest.approx(np.mean(g.success > 0))
