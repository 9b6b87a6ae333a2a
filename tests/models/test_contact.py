"""Contact-GraspNet: grasp construction, Gram-Schmidt, overfitting one scene, predictions on the cloud."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from grasplab_core import gripper as G
from grasplab_core.grasps import pose_from_contact, transform_points
from grasplab_core.version import SCHEMA_VERSION
from grasplab_models.contact.net import (
    ContactGraspNet,
    centre_labels,
    control_points,
    gram_schmidt_torch,
    losses,
    predict_view,
)
from tiny_presets import CONTACT_TINY

TINY = CONTACT_TINY


def test_gram_schmidt_is_orthonormal(rng):
    a, b = gram_schmidt_torch(torch.from_numpy(rng.normal(size=(100, 3))), torch.from_numpy(rng.normal(size=(100, 3))))
    np.testing.assert_allclose(a.norm(dim=1).numpy(), 1, atol=1e-6)
    np.testing.assert_allclose(b.norm(dim=1).numpy(), 1, atol=1e-6)
    np.testing.assert_allclose((a * b).sum(1).numpy(), 0, atol=1e-6)


def test_control_points_match_the_gripper_module_s_grasp(rng):
    c = rng.normal(size=(20, 3))
    a, b = gram_schmidt_torch(torch.from_numpy(rng.normal(size=(20, 3))), torch.from_numpy(rng.normal(size=(20, 3))))
    w = rng.uniform(0.01, 0.08, 20)
    ours = control_points(torch.from_numpy(c), a, b, torch.from_numpy(w)).numpy()
    pose = pose_from_contact(c, a.numpy(), b.numpy(), w)  # eq. 4.7 in core
    np.testing.assert_allclose(ours, transform_points(pose, G.CONTROL_POINTS), atol=1e-9)


def test_the_model_overfits_one_scene():
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    # a scene whose labels follow local shape (the network sees only relative coordinates):
    # a flat patch (no grasp) and a small ball (contacts of one grasp)
    plane = np.c_[rng.uniform(-0.1, 0.1, (2, 32, 2)), np.zeros((2, 32, 1))]
    ball = rng.normal(size=(2, 32, 3))
    ball = 0.02 * ball / np.linalg.norm(ball, axis=2, keepdims=True) + [0.3, 0.0, 0.02]
    pts = torch.from_numpy(np.concatenate([plane, ball], 1).astype(np.float32))
    pg = torch.cat([torch.full((2, 32), -1), torch.zeros(2, 32, dtype=torch.long)], 1)
    pose = torch.eye(4).repeat(2, 1, 1, 1)
    grasps = {"cam_from_grasp": pose, "contact_width": torch.full((2, 1), 0.04)}
    mask = torch.ones(2, 1, dtype=torch.bool)
    model = ContactGraspNet(TINY)
    for m in model.modules():  # overfitting is about the fit, not the regulariser
        if isinstance(m, torch.nn.Dropout):
            m.p = 0.0
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    history = []
    for _ in range(200):
        pred = model(pts)
        lab = centre_labels(pred["centre_idx"], pg, grasps, mask)
        ls = losses(pred, lab, TINY)
        history.append({k: float(v.detach()) for k, v in ls.items()})
        opt.zero_grad()
        ls["total"].backward()
        opt.step()
    first, last = history[0], history[-1]
    assert lab["positive"].any() and (~lab["positive"]).any()
    assert last["bce"] < 0.3 * first["bce"] and last["adds"] < 0.5 * first["adds"]
    assert ((pred["logit"] > 0) == lab["positive"]).float().mean() > 0.95  # positives found


def test_predicted_contacts_lie_on_the_observed_cloud(rng):
    model = ContactGraspNet(TINY)
    pts = rng.uniform(-0.1, 0.1, (500, 3)) + [0, 0, 0.8]
    g = predict_view(model, pts, n_grasps=10, s_high=0.0, s_low=0.0)
    assert len(g["score"]) == 10
    d = np.linalg.norm(g["contact"][:, None] - pts[None], axis=2).min(1)
    assert d.max() < 1e-5  # every grasp sits on a point of the (re-centred, then restored) cloud
    r = g["cam_from_grasp"][:, :3, :3]
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-5)


@pytest.mark.parametrize("order", ["core (left +x, right -x)", "reversed"])
def test_the_baseline_label_points_from_the_centre_s_contact_to_the_other_in_either_contact_order(order):
    # one grasp turned about its approach by 30 degrees, shifted; contacts where core puts the pads
    # (grasplab_core.gripper.finger_pad_centres: left +x, then right -x), or in the other order
    yaw = np.radians(30.0)
    pose = torch.eye(4, dtype=torch.float64)
    pose[:2, :2] = torch.tensor([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    pose[:3, 3] = torch.tensor([0.1, -0.05, 0.4])
    pads = torch.from_numpy(G.finger_pad_centres(0.04))
    contacts = pads @ pose[:3, :3].T + pose[:3, 3]
    if order == "reversed":
        contacts = contacts.flip(0)
    grasps = {"cam_from_grasp": pose[None, None], "contact_width": torch.tensor([[0.04]], dtype=torch.float64),
              "contacts": contacts[None, None]}
    centres = (contacts + torch.tensor([0.001, 0.0, -0.002], dtype=torch.float64))[None]  # near each contact
    lab = centre_labels(torch.tensor([[0, 1]]), torch.tensor([[0, 0]]), grasps, torch.tensor([[True]]), centres)
    b = lab["baseline"][0]
    for k in range(2):  # each centre's baseline is a unit axis of the grasp pointing at the other contact
        to_other = contacts[1 - k] - contacts[k]
        torch.testing.assert_close(b[k], to_other / to_other.norm())
    # from either contact, c + w/2 b is the grasp centre (between the pads)
    mid = contacts + 0.02 * b
    torch.testing.assert_close(mid[0], mid[1])
    torch.testing.assert_close(mid[0], pose[:3, 3] + G.PAD_DEPTH * pose[:3, 2])


def test_feature_channels_reach_the_prediction():
    """CRV input: labels that depend only on a feature channel (xyz carries no signal) are learnt."""
    torch.manual_seed(0)
    rng = np.random.default_rng(1)
    cfg = replace(TINY, features=3)
    pts = torch.from_numpy(rng.uniform(-0.1, 0.1, (2, 64, 3)).astype(np.float32))
    feats = torch.from_numpy(rng.uniform(-1, 1, (2, 64, 3)).astype(np.float32))
    model = ContactGraspNet(cfg)
    for m in model.modules():
        if isinstance(m, torch.nn.Dropout):
            m.p = 0.0
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(150):
        pred = model(pts, feats)
        idx = pred["centre_idx"]
        target = (torch.gather(feats[..., 0], 1, idx) > 0).float()  # "red" = concave points are positive
        loss = torch.nn.functional.binary_cross_entropy_with_logits(pred["logit"], target)
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    pred = model(pts, feats)
    target = torch.gather(feats[..., 0], 1, pred["centre_idx"]) > 0
    assert ((pred["logit"] > 0) == target).float().mean() > 0.9
    with pytest.raises(ValueError, match="feature channels"):
        predict_view(model, pts[0].numpy(), n_grasps=4)


def test_predict_with_the_mfcm_post_filter_drops_exactly_the_colliding_grasps(tmp_path):
    from grasplab_core.errors import InputError
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_core.testing import make_tiny_store
    from grasplab_models.checkpoints import save_checkpoint
    from grasplab_models.collision.filters import mfcm_filter
    from grasplab_models.contact.train import train_contact
    from grasplab_models.predict import predict_views

    data = make_tiny_store(tmp_path / "v.zarr", "views", n=3, seed=2, dims={"N": 64})
    torch.manual_seed(0)
    save_checkpoint({"model": ContactGraspNet(TINY).state_dict(), "config": TINY.to_dict(), "step": 0,
                     "schema_version": SCHEMA_VERSION, "preset": "tiny"}, tmp_path / "checkpoint.pt")
    kw = {"n_grasps": 20, "progress": False, "s_high": 0.0, "s_low": 0.0}
    a = predict_views(tmp_path / "checkpoint.pt", data, tmp_path / "all", **kw)
    b = predict_views(tmp_path / "checkpoint.pt", data, tmp_path / "mfcm", collision="mfcm", **kw)
    from grasplab_core.reader import ViewReader

    r = ViewReader(data)
    dropped = 0
    for i in range(len(r)):
        full, kept = np.load(tmp_path / "all" / f"{i:06d}.npz"), np.load(tmp_path / "mfcm" / f"{i:06d}.npz")
        col = mfcm_filter(r[i]["points"], pose_to_graspnet(full["cam_from_grasp"], full["opening"]))
        np.testing.assert_array_equal(kept["cam_from_grasp"], full["cam_from_grasp"][~col])
        dropped += int(col.sum())
    assert b["dropped_as_colliding"] == dropped and b["grasps"] == a["grasps"] - dropped
    assert json.loads((tmp_path / "mfcm" / "predict.json").read_text())["collision"] == "mfcm"
    with pytest.raises(InputError, match="no point_features"):
        train_contact(data, tmp_path / "crv", preset=TINY, steps=1, progress=False, features=True)
