"""The support-plane input frame of the grasp generators: predictions come back in the camera frame.

A rotation about the camera's x axis plus a translation moves the support plane's frame with the
cloud (its x axis is the camera's x projected onto the plane), so a plane-frame model's grasps on the
moved cloud must be the moved grasps; without the map back to the camera frame they would not be.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch


def _scene():
    from test_data import _tabletop

    pts, _, _, _ = _tabletop(3)
    return pts


def _motion(angle=0.4, t=(0.05, -0.02, 0.1)):
    c, s = np.cos(angle), np.sin(angle)
    m = np.eye(4)
    m[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    m[:3, 3] = t
    return m


def test_contact_graspnet_plane_frame_predictions_move_with_the_camera():
    from grasplab_models.contact.net import PRESETS, ContactGraspNet, predict_view

    torch.manual_seed(0)
    cfg = replace(PRESETS["cpu-small"], points=1024, frame="plane", support_share=0.2, drop_below=True)
    model = ContactGraspNet(cfg).eval()
    pts, m = _scene(), _motion()
    a = predict_view(model, pts, 64, s_high=0.0, s_low=0.0, seed=5)
    b = predict_view(model, pts @ m[:3, :3].T + m[:3, 3], 64, s_high=0.0, s_low=0.0, seed=5)
    assert len(a["score"]) == 64
    assert np.allclose(b["score"], a["score"], atol=1e-4)
    assert np.allclose(b["cam_from_grasp"], m @ a["cam_from_grasp"], atol=1e-4)
    assert np.allclose(b["contact"], a["contact"] @ m[:3, :3].T + m[:3, 3], atol=1e-4)
    # the grasps' contacts sit on the cloud it was given (camera frame), not in the input frame
    d = np.linalg.norm(a["contact"][:, None] - pts[None], axis=-1).min(1)
    assert d.max() < 1e-4


@pytest.mark.parametrize("frame", ["camera", "plane"])
def test_graspnet_rows_come_back_in_the_camera_frame(frame):
    from grasplab_core.grasps import graspnet_to_pose
    from grasplab_models.graspnet.net import PRESETS, GraspNet
    from grasplab_models.graspnet.train import predict_graspnet_view

    torch.manual_seed(1)
    cfg = replace(PRESETS["cpu-small"], points=1024, sa_npoints=(256, 128, 64, 32), frame=frame)
    model = GraspNet(cfg).eval()
    pts, m = _scene(), _motion()
    a = predict_graspnet_view(model, pts, seed=2)
    b = predict_graspnet_view(model, pts @ m[:3, :3].T + m[:3, 3], seed=2)
    assert len(a["rows"]) > 0
    pa, _, _ = graspnet_to_pose(a["rows"])
    pb, _, _ = graspnet_to_pose(b["rows"])
    d = np.linalg.norm(a["rows"][:, 13:16][:, None] - pts[None], axis=-1).min(1)
    assert d.max() < 1e-4  # grasp points are input (seed) points of the camera-frame cloud
    if frame == "plane":  # the frame moves with the cloud, so the grasps do too
        assert len(b["rows"]) == len(a["rows"]) and np.allclose(pb, m @ pa, atol=1e-4)
