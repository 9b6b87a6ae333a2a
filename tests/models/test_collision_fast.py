"""The fast Collision-GraspNet check gives the previous implementation's probabilities.

The previous ``classify`` of the fast model (scipy cKDTree k-NN around the anchors, a torch gather
and batched matmul into the gripper frame, the conv-BN point MLP) is kept here as the reference.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from grasplab_models.collision.net import ANCHORS, PRESETS, anchor_points, build_model, classify
from grasplab_models.ops.pointnet2 import knn, points_in_frames
from scipy.spatial import cKDTree


def _random_poses(rng: np.random.Generator, n: int, centre: np.ndarray) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    r = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                  np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                  np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)
    p = np.tile(np.eye(4), (n, 1, 1))
    p[:, :3, :3] = r
    p[:, :3, 3] = centre + rng.normal(0, 0.08, (n, 3))
    return p


def _scene(rng: np.random.Generator, n: int = 6000) -> np.ndarray:
    table = np.c_[rng.uniform(-0.3, 0.3, (n // 2, 2)), np.full(n // 2, 0.7)]
    s = rng.normal(size=(n - n // 2, 3))
    ball = 0.06 * s / np.linalg.norm(s, axis=1, keepdims=True) + [0.0, 0.0, 0.64]
    return np.concatenate([table, ball]).astype(np.float32)


def _previous_classify(model: torch.nn.Module, scene: np.ndarray, poses_np: np.ndarray) -> np.ndarray:
    """The replaced implementation: cKDTree, torch gather + matmul, conv-BN MLP (autograd off)."""
    s = torch.from_numpy(np.asarray(scene, np.float32))
    poses = torch.from_numpy(np.asarray(poses_np, np.float32))
    per = min(max(1, model.cfg.k_neighbours // len(ANCHORS)), len(s))
    _, idx = cKDTree(np.asarray(scene, np.float32)).query(anchor_points(poses).numpy().reshape(-1, 3), k=per)
    idx = torch.from_numpy(np.asarray(idx, np.int64).reshape(len(poses), -1))
    local = (s[idx] - poses[:, None, :3, 3]) @ poses[:, :3, :3]
    with torch.no_grad():
        f = model.point_mlp(local.transpose(1, 2) / 0.1).amax(-1)
        return torch.sigmoid(model.head(f)[:, 0]).numpy()


@pytest.mark.parametrize("k", [1, 16, 40])
def test_grid_knn_finds_the_kd_tree_s_neighbour_sets(rng, k):
    pts = _scene(rng)
    q = np.concatenate([pts[:50] + rng.normal(0, 0.01, (50, 3)), rng.uniform(-1, 2, (300, 3))]).astype(np.float32)
    d, want = cKDTree(pts).query(q, k=k)
    got = knn(pts, q, k)
    want = want.reshape(len(q), k)
    assert np.array_equal(np.sort(got, 1), np.sort(want, 1))
    dist = np.linalg.norm(pts[got].astype(np.float64) - q[:, None], axis=-1)
    assert np.all(np.diff(dist, axis=1) >= 0)  # nearest first
    assert knn(pts[:5], q[:3], 9).shape == (3, 5)  # k capped at the number of points


def test_points_in_frames_is_r_transpose_times_the_offset(rng):
    pts = _scene(rng, 500)
    poses = _random_poses(rng, 7, np.zeros(3)).astype(np.float32)
    idx = rng.integers(0, 500, (7, 11))
    want = np.einsum("pji,pkj->pki", poses[:, :3, :3].astype(np.float64),
                     pts[idx].astype(np.float64) - poses[:, None, :3, 3])
    np.testing.assert_allclose(points_in_frames(pts, idx, poses), want, atol=1e-6)


def test_fast_classify_matches_the_previous_implementation(rng):
    scene = _scene(rng)
    poses = _random_poses(rng, 700, np.array([0.0, 0.0, 0.64]))
    torch.manual_seed(0)
    model = build_model(PRESETS["cpu-small-fast"]).eval()
    g = torch.Generator().manual_seed(3)
    for m in model.modules():  # non-trivial BN statistics, so that folding them is exercised
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.copy_(torch.rand(m.num_features, generator=g) - 0.5)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
    got = classify(model, scene, poses, batch=256)
    want = _previous_classify(model, scene, poses)
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-6)
    assert want.std() > 1e-3  # the probabilities differ between poses: the comparison is not vacuous
