"""`evaluation label-predictions`: every predicted grasp against the full meshes, on our views and on a
GraspNet-1Billion root; checked against trimesh's collision manager and graspnetAPI's own per-grasp record."""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from grasplab_core import gripper as G
from grasplab_core.grasps import graspnet_to_pose

PARITY = Path(__file__).parent / "fixtures" / "graspnet_parity"


def _run(*args):
    from grasplab_evaluation.cli import cli

    r = CliRunner().invoke(cli, [str(a) for a in args])
    assert r.exit_code == 0, r.output + str(r.exception)
    return r


@pytest.fixture(scope="module")
def views(built):
    """2 FORK01 scenes, 1 view each (tests/datagen_fixtures.py)."""
    return built("views_fork01_label")


def _predictions(views, out):
    """Per view: its collision-free dataset grasps, the same pushed 3 cm into the scene, and copies 0.3 m up."""
    from grasplab_core.reader import ViewReader

    r = ViewReader(views)
    out.mkdir()
    rng = np.random.default_rng(0)
    for i in range(len(r)):
        g = r[i]["grasps"]["cam_from_grasp"].astype(np.float64)[:30]
        pushed = g.copy()
        pushed[:, :3, 3] += 0.03 * pushed[:, :3, 2]
        air = g.copy()
        air[:, 2, 3] -= 0.3  # towards the camera, away from everything
        pose = np.concatenate([g, pushed, air])
        np.savez(out / f"{i:06d}.npz", cam_from_grasp=pose, width=np.full(len(pose), 0.08), score=rng.random(len(pose)))
    return r


def _manager(meshes, box):
    cm = trimesh.collision.CollisionManager()
    b = trimesh.creation.box(box[0])
    b.apply_transform(box[1])
    cm.add_object("support", b)
    for j, (path, pose) in enumerate(meshes):
        cm.add_object(str(j), trimesh.load(path, force="mesh", process=False), transform=np.asarray(pose, np.float64))
    return cm


def test_views_labels_are_the_full_mesh_truth_and_the_protocol_s_verdicts(views, tmp_path):
    from grasplab_evaluation.meshcheck import scene_meshes

    r = _predictions(views, tmp_path / "pred")
    _run("label-predictions", "--data", views, "--predictions", tmp_path / "pred", "--out", tmp_path / "labels.npz")
    z = np.load(tmp_path / "labels.npz")
    assert sorted(set(z["frame"].tolist())) == ["000000", "000001"]
    grip = G.collision_mesh(G.MAX_OPENING)
    scenes = r.store.header["scenes_store"]
    for key in ("000000", "000001"):
        v = int(key)
        sel = z["frame"] == key
        pose = np.load(tmp_path / "pred" / f"{key}.npz")["cam_from_grasp"][z["row"][sel]]
        cm = _manager(*scene_meshes(scenes, int(r.scene_index[v])))
        truth = np.array([cm.in_collision_single(grip, transform=r.world_from_cam[v] @ p) for p in pose])
        np.testing.assert_array_equal(z["colliding"][sel], truth)
        n = len(pose) // 3
        col, grasping = z["colliding"][sel], z["grasping"][sel]
        assert not col[:n].any()  # the dataset's own grasps are collision-free (the same Panda mesh)
        assert col[n:2 * n].mean() > 0.8  # pushed 3 cm into the objects
        assert not col[2 * n:].any() and not grasping[2 * n:].any() and not z["success"][sel][2 * n:].any()
        assert grasping[:n].mean() > 0.8  # the object is between the pads of the dataset's grasps
    np.testing.assert_array_equal(z["label"], z["colliding"].astype(int))
    assert z["scene"].tolist() == r.scene_index[z["frame"].astype(int)].tolist()
    # the protocol's verdicts are those `evaluation ap` gives the rows it evaluates
    _run("ap", "--split", "seen", "--data", views, "--predictions", tmp_path / "pred", "--out", tmp_path / "ap",
         "--details")
    import csv

    with open(tmp_path / "ap" / "details.csv") as f:
        det = [d for d in csv.DictReader(f) if d["stage"] == "evaluated"]
    assert len(det) > 10
    idx = {(f, int(i)): k for k, (f, i) in enumerate(zip(z["frame"], z["row"], strict=True))}
    for d in det:
        k = idx[(d["frame"], int(d["row"]))]
        assert (bool(z["protocol_collision"][k]), bool(z["empty"][k])) == (d["collision"] == "1", d["empty"] == "1")
        assert (d["collision_parts"] != "") == (d["collision"] == "1")  # a colliding grasp names its parts
        assert set(filter(None, d["collision_parts"].split(";"))) <= {"+y finger", "-y finger", "palm"}
        assert z["min_mu"][k] == pytest.approx(float(d["min_mu"]))
    ok = z["success"]
    np.testing.assert_array_equal(ok, ~z["protocol_collision"] & ~z["empty"] & (z["min_mu"] > 0))
    assert ok.any() and (~ok).any()


def test_graspnet_root_labels_agree_with_graspnetapi_s_record_and_trimesh(graspnet_layout, tmp_path):
    from grasplab_core.graspnet import read_annotation
    from grasplab_evaluation.label_predictions import GRASPNET_TABLE
    from grasplab_evaluation.sources import GraspNetSource

    dump = tmp_path / "dump" / "scene_0100" / "realsense"
    dump.mkdir(parents=True)
    for a in (0, 1):  # graspnetAPI recorded these files' grasps (golden.npz)
        shutil.copy(PARITY / "dump" / "scene_0100" / "realsense" / f"{a:04d}.npy", dump / f"{a:04d}.npy")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _run("label-predictions", "--graspnet-root", graspnet_layout, "--split", "seen", "--predictions",
             tmp_path / "dump", "--out", tmp_path / "labels.npz")
        src = GraspNetSource(str(graspnet_layout), "realsense", "seen")
    z = np.load(tmp_path / "labels.npz")
    golden = np.load(PARITY / "golden.npz")["evaluated"]
    idx = {(f, int(i)): k for k, (f, i) in enumerate(zip(z["frame"], z["row"], strict=True))}
    checked = 0
    for f, i, o, coll, empty, mu in golden[golden[:, 0] < 100 * 1000 + 2]:
        k = idx[(f"0100/{int(f) - 100 * 1000:04d}", int(i))]
        assert (z["object"][k], z["protocol_collision"][k], z["empty"][k], z["min_mu"][k]) == (o, bool(coll), bool(empty), mu)
        checked += 1
    assert checked > 20
    grip = G.collision_mesh(G.MAX_OPENING)
    d = graspnet_layout / "scenes" / "scene_0100" / "realsense"
    cam_poses, align = np.load(d / "camera_poses.npy"), np.load(d / "cam0_wrt_table.npy")
    for a in (0, 1):
        key = f"0100/{a:04d}"
        sel = z["frame"] == key
        rows = np.load(dump / f"{a:04d}.npy").astype(np.float64)[z["row"][sel]]
        table = np.linalg.inv(align @ cam_poses[a]) @ trimesh.transformations.translation_matrix([0, 0, -0.025])
        meshes = [(str(graspnet_layout / "models" / f"{oid:03d}" / "textured.obj"), pose)
                  for oid, pose in read_annotation(d / "annotations" / f"{a:04d}.xml")]
        cm = _manager(meshes, (GRASPNET_TABLE[0], table))
        truth = np.array([cm.in_collision_single(grip, transform=p) for p in graspnet_to_pose(rows)[0]])
        np.testing.assert_array_equal(z["colliding"][sel], truth)
        assert truth.any() and (~truth).any()
    assert len(z["row"]) == sum(len(np.load(dump / f"{a:04d}.npy")) for a in (0, 1)) and src.keys() == ["0100/0000", "0100/0001"]


def test_a_prediction_folder_of_another_source_is_refused(views, graspnet_layout, tmp_path):
    from grasplab_evaluation.cli import cli

    _predictions(views, tmp_path / "pred")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = CliRunner().invoke(cli, ["label-predictions", "--graspnet-root", str(graspnet_layout), "--split", "seen",
                                     "--predictions", str(tmp_path / "pred"), "--out", str(tmp_path / "l.npz")])
    assert r.exit_code != 0 and "no prediction file for any of the 2 frames" in str(r.exception)
    assert not (tmp_path / "l.npz").exists()
