"""The compiled MFCM gives the previous vectorised implementation's scores bit for bit, and the
faster voxel down-sampling the previous one's points bit for bit."""

from __future__ import annotations

import numpy as np
from grasplab_core.grasps import pose_to_graspnet
from grasplab_core.sampling import voxel_downsample
from grasplab_models.collision.filters import MFCMConfig, _mfcm_scores_numpy, mfcm_scores


def _previous_voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """The replaced implementation (np.unique over rows, np.add.at), kept as the reference."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    origin = points.min(axis=0) - voxel / 2
    key = np.floor((points - origin) / voxel).astype(np.int64)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    out = np.zeros((len(counts), 3))
    np.add.at(out, inv.reshape(-1), points)
    return out / counts[:, None]


def test_voxel_downsample_equals_the_previous_implementation_bit_for_bit(rng):
    for pts in (rng.normal(size=(20000, 3)) * 0.2, rng.uniform(-1, 1, (3000, 3)) * 50.0, rng.normal(size=(1, 3))):
        for voxel in (0.005, 0.01, 0.3):
            assert np.array_equal(voxel_downsample(pts, voxel), _previous_voxel_downsample(pts, voxel))


def _scene_and_grasps(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    table = np.c_[rng.uniform(-0.3, 0.3, (8000, 2)), np.full(8000, 0.7)]
    s = rng.normal(size=(4000, 3))
    box = np.clip(s, -1, 1) * [0.03, 0.05, 0.04] + [0.0, 0.0, 0.64]
    pts = np.concatenate([table, box])
    poses = np.tile(np.eye(4), (n, 1, 1))
    q = rng.normal(size=(n, 3, 3))
    poses[:, :3, :3] = np.linalg.qr(q)[0]
    poses[:, :3, 3] = [0.0, 0.0, 0.64] + rng.normal(0, 0.06, (n, 3))
    return pts, pose_to_graspnet(poses, 0.08)


def test_compiled_mfcm_equals_the_previous_implementation_bit_for_bit(rng):
    pts, rows = _scene_and_grasps(rng, 1500)
    rows[::3, 1] = rng.uniform(0.02, 0.1, len(rows[::3]))  # several widths
    for cfg in (MFCMConfig(), MFCMConfig(voxel=0.005, approach_dist=0.02)):
        got = mfcm_scores(pts, rows, cfg)
        want = _mfcm_scores_numpy(pts, rows, cfg)
        assert np.array_equal(got, want)
        colliding = got > cfg.collision_thresh
        assert 0.05 < colliding.mean() < 0.95  # both decisions occur: the comparison is not vacuous
    assert mfcm_scores(pts, rows[:0]).shape == (0,)
