"""Collision-GraspNet: PointNet++ ops against brute force, MFCM, training, refinement."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from grasplab_core import gripper as G
from grasplab_core.grasps import perturb, pose_to_graspnet
from grasplab_core.testing import make_tiny_store
from grasplab_models.collision.filters import MFCMConfig, mfcm_scores, occlusion_scores
from grasplab_models.collision.net import PRESETS
from grasplab_models.collision.refine import points_between_fingers
from grasplab_models.collision.train import Samples, balanced_batch, lr_at, train
from grasplab_models.ops.pointnet2 import ball_query, farthest_point_sample, three_nn_interpolate
from tiny_presets import COLLISION_TINY


def test_fps_matches_a_naive_loop(rng):
    x = rng.normal(size=(2, 300, 3))
    got = farthest_point_sample(torch.from_numpy(x), 20).numpy()
    for b in range(2):
        idx, d = [0], np.full(300, np.inf)
        for _ in range(19):
            d = np.minimum(d, ((x[b] - x[b, idx[-1]]) ** 2).sum(1))
            idx.append(int(d.argmax()))
        assert got[b].tolist() == idx


def test_ball_query_takes_the_first_points_in_index_order_and_pads(rng):
    x = torch.from_numpy(rng.uniform(-1, 1, (1, 400, 3)))
    c = torch.cat([x[:, :5], torch.full((1, 1, 3), 9.0, dtype=x.dtype)], 1)  # the last centre is far from all
    got = ball_query(0.5, 8, x, c).numpy()[0]
    for i in range(5):
        inside = np.flatnonzero(((x[0] - c[0, i]) ** 2).sum(1).numpy() < 0.25)[:8]
        ref = np.concatenate([inside, np.full(8 - len(inside), inside[0])])
        assert got[i].tolist() == ref.tolist()
    assert got[5].tolist() == [0] * 8


def test_three_nn_interpolation_matches_brute_force(rng):
    known, unknown = rng.normal(size=(1, 50, 3)), rng.normal(size=(1, 20, 3))
    feats = rng.normal(size=(1, 50, 4))
    got = three_nn_interpolate(torch.from_numpy(unknown), torch.from_numpy(known), torch.from_numpy(feats)).numpy()[0]
    for i in range(20):
        d = ((known[0] - unknown[0, i]) ** 2).sum(1)
        j = np.argsort(d)[:3]
        w = 1 / (d[j] + 1e-8)
        np.testing.assert_allclose(got[i], (feats[0, j] * (w / w.sum())[:, None]).sum(0), rtol=1e-6)


def _down_grasp(x=0.0, y=0.0, z=0.0, yaw=0.0):
    """A Panda pose approaching straight down (camera looking along +z: approach +z here)."""
    c, s = np.cos(yaw), np.sin(yaw)
    p = np.eye(4)
    p[:3, 0] = [c, s, 0]
    p[:3, 2] = [0, 0, 1]
    p[:3, 1] = np.cross(p[:3, 2], p[:3, 0])
    p[:3, 3] = [x, y, z]
    return p


def test_mfcm_flags_a_grasp_through_a_wall():
    # a wall: the plane x = 0.05, y in [-0.2, 0.2], z in [0, 0.3], sampled every 5 mm
    ys, zs = np.meshgrid(np.arange(-0.2, 0.2, 0.005), np.arange(0.0, 0.3, 0.005))
    wall = np.stack([np.full(ys.size, 0.05), ys.ravel(), zs.ravel()], 1)
    free = _down_grasp(x=-0.1)             # 10 cm from the wall: nothing in the gripper
    through = _down_grasp(x=0.05 - 0.04)   # +x finger (at x + 0.04..0.05) sits on the wall
    along = _down_grasp(x=0.05, yaw=np.pi / 2)  # closing along y: the wall runs between the fingers
    rows = pose_to_graspnet(np.stack([free, through, along]), 0.08)
    s = mfcm_scores(wall, rows)
    assert s[0] == 0 and s[1] > MFCMConfig().collision_thresh
    assert s[2] > MFCMConfig().collision_thresh  # the palm and the approach corridor hit the wall's edge... or its face


def test_occlusion_aware_check_sees_into_the_shadow():
    # camera at the origin looking along +z at a plane z = 0.5: everything behind it is hidden
    K = np.array([[100.0, 0, 50], [0, 100, 50], [0, 0, 1]])
    depth = np.full((100, 100), 0.5)
    visible = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, 40), np.linspace(-0.2, 0.2, 40)), -1).reshape(-1, 2)
    pts = np.concatenate([visible, np.full((len(visible), 1), 0.5)], 1)
    in_front = pose_to_graspnet(_down_grasp(z=0.2)[None], 0.08)  # the whole gripper in front of the plane
    behind = pose_to_graspnet(_down_grasp(z=0.6)[None], 0.08)    # entirely in the shadow
    s = occlusion_scores(pts, np.concatenate([in_front, behind]), depth, K)
    assert s[0] == 0 and s[1] > 0.9


def test_balanced_batches_are_balanced(rng):
    s = Samples(np.zeros(100, int), np.arange(100), (np.arange(100) < 10).astype(int), np.zeros(100, int))
    for _ in range(5):
        b = balanced_batch(s, 12, rng)
        assert (b.label == 1).sum() == 6 and (b.label == 0).sum() == 6


def test_lr_schedules():
    c = PRESETS["cgn-baseline"]
    assert lr_at(c, 0, 100) == pytest.approx(1e-3) and lr_at(c, 20000, 10**6) == pytest.approx(7e-4)
    cos = PRESETS["cgn-lr-cosine"]
    assert lr_at(cos, 0, 100) == pytest.approx(0.002) and lr_at(cos, 100, 100) == pytest.approx(0.002 * 0.05)


TINY = COLLISION_TINY


@pytest.mark.parametrize("preset", [TINY, replace(PRESETS["cpu-small-fast"], name="tiny-fast", dropout=0.0)])
def test_a_model_overfits_a_tiny_batch(tmp_path, preset):
    from grasplab_core.reader import ViewReader
    from grasplab_models.collision.net import build_model
    from grasplab_models.collision.train import SampleLoader, col_samples

    torch.manual_seed(0)
    path = make_tiny_store(tmp_path / "v.zarr", "views", n=6, seed=2, dims={"N": 64})
    r = ViewReader(path)
    tr, _ = col_samples(r)
    batch = balanced_batch(tr, 8, np.random.default_rng(0))
    inputs, y = SampleLoader(r, preset).batch(batch, np.random.default_rng(0))
    model = build_model(preset)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(150):
        loss = torch.nn.functional.binary_cross_entropy_with_logits(model(*inputs), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    assert ((model(*inputs) > 0).float() == y).all() and float(loss.detach()) < 0.2


def test_training_writes_its_run_and_resumes_identically(tmp_path):
    path = make_tiny_store(tmp_path / "v.zarr", "views", n=6, seed=2, dims={"N": 64})
    m = train(path, tmp_path / "run", preset=TINY, steps=6, log_every=2, progress=False, max_test=50)
    z = np.load(tmp_path / "run" / "test.npz")  # the reported accuracy is that of the held-out scores it wrote
    assert m["accuracy"] == pytest.approx(np.mean((z["score"] >= 0.5) == (z["label"] == 1)))
    assert m["test_samples"] == len(z["label"]) > 0 and (tmp_path / "run" / "curves.png").exists()
    assert len((tmp_path / "run" / "log.jsonl").read_text().splitlines()) == 3
    train(path, tmp_path / "a", preset=TINY, steps=4, log_every=2, progress=False, max_test=10)
    train(path, tmp_path / "a", preset=TINY, steps=8, log_every=2, progress=False, max_test=10)  # resumes at 4
    train(path, tmp_path / "b", preset=TINY, steps=8, log_every=2, progress=False, max_test=10)
    a = torch.load(tmp_path / "a" / "checkpoint.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "b" / "checkpoint.pt", weights_only=False)["model"]
    assert all(torch.allclose(a[k].float(), b[k].float(), atol=1e-6) for k in a)


def test_refinement_stays_in_the_trust_region(rng, monkeypatch):
    import grasplab_models.collision.net as cn
    from grasplab_models.collision import refine as R

    poses = np.stack([_down_grasp(x=0.01 * i) for i in range(5)])
    cands = perturb(np.repeat(poses, 50, 0), rng)
    c0 = np.repeat(poses, 50, 0)[:, :3, 3] + G.PAD_DEPTH * np.repeat(poses, 50, 0)[:, :3, 2]
    c1 = cands[:, :3, 3] + G.PAD_DEPTH * cands[:, :3, 2]
    assert np.linalg.norm(c1 - c0, axis=1).max() <= 0.02 + 1e-9
    rel = np.einsum("nji,njk->nik", np.repeat(poses, 50, 0)[:, :3, :3], cands[:, :3, :3])
    ang = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    assert ang.max() <= 0.261 + 1e-9
    # a stand-in classifier: valid iff the grasp centre moved towards +y
    monkeypatch.setattr(cn, "classify", lambda model, scene, p: (p[:, 1, 3] < 0.005).astype(float))
    scene = np.random.default_rng(0).uniform(-0.05, 0.2, (5000, 3))
    res = R.refine(None, scene, poses, tries=30, seed=1, min_points=1)
    assert res["accepted"].all() and (res["pose"][:, 1, 3] >= 0.005).all()
    assert (points_between_fingers(scene, res["pose"]) >= 1).all()


def test_greedy_search_stays_in_the_trust_region_and_beats_random_on_a_hard_target(monkeypatch):
    import grasplab_models.collision.net as cn
    from grasplab_models.collision import refine as R

    poses = np.stack([_down_grasp(x=0.01 * i) for i in range(40)])
    c0 = poses[:, :3, 3] + G.PAD_DEPTH * poses[:, :3, 2]
    target = c0 + np.array([0.004, 0.012, -0.006])  # valid only within 4 mm of a point 1.4 cm away

    def score(model, scene, p):  # a stand-in classifier whose score falls towards the pocket
        c = p[:, :3, 3] + G.PAD_DEPTH * p[:, :3, 2]
        i = np.argmin(((c[:, None] - c0[None]) ** 2).sum(-1), axis=1)
        return np.clip(np.linalg.norm(c - target[i], axis=1) / 0.008, 0, 1)

    monkeypatch.setattr(cn, "classify", score)
    scene = np.random.default_rng(0).uniform(-0.05, 0.45, (20000, 3))
    g = R.refine_greedy(None, scene, poses, tries=60, rounds=6, seed=2, min_points=0)
    r = R.refine(None, scene, poses, tries=60, seed=2, min_points=0)
    assert R._within(poses[g["accepted"]], g["pose"][g["accepted"]], 0.261, 0.02).all()
    assert g["accepted"].sum() > r["accepted"].sum()  # same budget, same trust region, more rescued
