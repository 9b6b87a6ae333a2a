"""Core's GraspNet-1Billion layout reader, on the committed parity root and the rendered test root."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from grasplab_core.errors import InputError
from grasplab_core.graspnet import INTRINSICS, SPLITS, GraspNetLayout, graspnet_pose, read_annotation

PARITY = Path(__file__).resolve().parents[1] / "evaluation" / "fixtures" / "graspnet_parity"


def test_the_layout_lists_scenes_frames_and_reads_poses_as_graspnetapi_composes_them():
    lay = GraspNetLayout(PARITY, "realsense")
    assert lay.split_scenes("seen") == [100] and lay.split_scenes("novel") == []
    frames = lay.frames(100)
    assert frames == sorted(int(p.stem) for p in (PARITY / "scenes/scene_0100/realsense/annotations").glob("*.xml"))
    poses, align = lay.camera_poses(100)
    for a in frames[:3]:  # graspnetAPI: inv(cam0_wrt_table @ camera_poses[a]); the table at z = 0 of its frame
        np.testing.assert_array_equal(lay.cam_from_table(100, a), np.linalg.inv(align @ poses[a]))
    ann = lay.annotation(100, 0)
    assert ann and all(p.dtype == np.float32 and p.shape == (4, 4) for _, p in ann)
    for _, p in ann:  # rigid, float32-accurate
        np.testing.assert_allclose(p[:3, :3] @ p[:3, :3].T, np.eye(3), atol=1e-6)
    assert lay.model_file(ann[0][0]).name == "textured.obj"
    assert lay.dump_path("D", 100, 7) == Path("D/scene_0100/realsense/0007.npy")
    assert set(SPLITS["test"]) == set(SPLITS["seen"]) | set(SPLITS["similar"]) | set(SPLITS["novel"])
    assert INTRINSICS["kinect"][:2] == (1280, 720)


def test_a_pose_is_the_quaternion_s_rotation_to_float32_precision():
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    w, x, y, z = q
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    p = graspnet_pose([0.1, -0.2, 0.3], q)
    np.testing.assert_allclose(p[:3, :3], r, atol=2e-7)
    np.testing.assert_array_equal(p[:3, 3], np.float32([0.1, -0.2, 0.3]))


def test_bad_roots_cameras_splits_and_files_are_one_clear_error(tmp_path):
    with pytest.raises(InputError, match="cameras are realsense, kinect"):
        GraspNetLayout(PARITY, "zed")
    with pytest.raises(InputError, match="no scenes/ folder"):
        GraspNetLayout(tmp_path)
    lay = GraspNetLayout(PARITY)
    with pytest.raises(InputError, match="splits are seen"):
        lay.split_scenes("val")
    with pytest.raises(InputError, match="models/999/textured.obj"):
        lay.model_file(999)
    with pytest.raises(InputError, match="no pose for frame 9999"):
        lay.cam_from_table(100, 9999)
    (tmp_path / "a.xml").write_text("<scene><obj><obj_id>3</obj_id><pos_in_world>1 2</pos_in_world></obj></scene>")
    with pytest.raises(InputError, match="a.xml: an <obj> lacks"):
        read_annotation(tmp_path / "a.xml")
    root = tmp_path / "root"
    shutil.copytree(PARITY / "scenes", root / "scenes")
    (root / "scenes/scene_0100/realsense/camera_poses.npy").write_bytes(b"junk")
    with pytest.raises(InputError, match="needs camera_poses.npy and cam0_wrt_table.npy"):
        GraspNetLayout(root).camera_poses(100)


def test_a_frame_reads_as_its_depth_in_metres_its_meta_intrinsics_and_its_labels(graspnet_layout):
    from PIL import Image

    lay = GraspNetLayout(graspnet_layout)
    assert lay.frames(100, "depth", "meta") == [0, 1]
    obs, meta = lay.read_frame(100, 1)
    raw = np.asarray(Image.open(lay.frame_file(100, "depth", 1)))
    np.testing.assert_array_equal(obs.depth, raw.astype(np.float32) / 1000)
    fx, fy, cx, cy = INTRINSICS["realsense"][2:]
    np.testing.assert_allclose(obs.K, [[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
    ids = set(np.unique(obs.segmentation)) - {0}
    assert ids == {oid + 1 for oid, _ in lay.annotation(100, 1)} == set(meta["cls_indexes"].reshape(-1))
    with pytest.raises(InputError, match="frame 0005 is unreadable"):
        lay.read_frame(100, 5)
