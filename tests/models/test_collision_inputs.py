"""Fast Collision-GraspNet inputs beyond the 4 anchors: the whole-hand anchor set and the camera's
position in the hand frame; inference (classify's compiled k-NN path) sees what training sees."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import torch
from grasplab_models.collision.net import (
    HAND_ANCHORS,
    PRESETS,
    build_model,
    camera_in_hand,
    classify,
    query_inputs,
)
from test_collision_fast import _random_poses, _scene


def test_camera_in_hand_maps_back_to_the_camera_origin(rng):
    poses = torch.from_numpy(_random_poses(rng, 50, np.array([0.0, 0.0, 0.6])))
    c = camera_in_hand(poses)
    back = (poses[:, :3, :3] @ c[..., None])[..., 0] + poses[:, :3, 3]  # hand -> camera frame
    np.testing.assert_allclose(back.numpy(), 0, atol=1e-12)


def test_hand_anchor_camera_model_classifies_what_it_trains_on(rng):
    scene = _scene(rng)
    poses = _random_poses(rng, 300, np.array([0.0, 0.0, 0.64]))
    cfg = replace(PRESETS["cpu-small-fast"], anchors="hand", k_neighbours=160, camera_feature=True)
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    g = torch.Generator().manual_seed(3)
    for m in model.modules():  # non-trivial BN statistics
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.copy_(torch.rand(m.num_features, generator=g) - 0.5)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
    got = classify(model, scene, poses, batch=128)
    p = torch.from_numpy(poses.astype(np.float32))
    local = query_inputs(torch.from_numpy(scene), p, cfg.k_neighbours, anchors=HAND_ANCHORS)
    assert local.shape == (300, 160, 3)  # 16 neighbours for each of the 10 anchors
    with torch.no_grad():
        f = model.point_mlp(local.transpose(1, 2) / 0.1).amax(-1)  # the training path, unfolded
        want = torch.sigmoid(model.head(torch.cat([f, camera_in_hand(p)], 1))[:, 0]).numpy()
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5)
    with torch.no_grad():  # the same neighbourhoods seen from elsewhere give other probabilities
        other = torch.sigmoid(model(local, camera_in_hand(p) + torch.tensor([0.5, -0.3, 0.2]))).numpy()
    assert np.abs(other - want).max() > 1e-3
