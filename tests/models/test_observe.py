"""Real depth images: reading, back-projection, local-region predictions, pictures, classify."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from grasplab_core.cameras import load_intrinsics
from grasplab_core.errors import InputError
from grasplab_core.observation import load_observation
from grasplab_core.version import SCHEMA_VERSION
from grasplab_models.checkpoints import save_checkpoint
from grasplab_models.cli import cli
from grasplab_models.contact.net import PRESETS, ContactGraspNet
from tiny_presets import CONTACT_TINY

K = np.array([[500.0, 0, 80], [0, 500.0, 60], [0, 0, 1]])
TINY = CONTACT_TINY.replace(points=256, lr=PRESETS["cpu-small"].lr)


def _scene(tmp_path):
    """A table at 1.0 m and a 'box' whose face is at 0.9 m (segment 1), 160 x 120 pixels."""
    depth = np.full((120, 160), 1.0, np.float32)
    seg = np.zeros((120, 160), np.uint8)
    depth[40:80, 60:100] = 0.9
    seg[40:80, 60:100] = 1
    depth[:5] = 0.0  # no return
    np.save(tmp_path / "depth.npy", depth)
    from PIL import Image

    Image.fromarray(np.round(depth * 1000).astype(np.uint16)).save(tmp_path / "depth.png")
    Image.fromarray(seg).save(tmp_path / "seg.png")
    np.savetxt(tmp_path / "K.txt", K)
    (tmp_path / "K.json").write_text(json.dumps({"fx": 500.0, "fy": 500.0, "cx": 80, "cy": 60}))
    return depth, seg


def test_depth_files_back_project_to_the_known_geometry(tmp_path):
    depth, _ = _scene(tmp_path)
    size = (160, 120)  # a bare matrix takes the depth image's size
    assert load_intrinsics(tmp_path / "K.txt", "--K", size) == load_intrinsics(tmp_path / "K.json", "--K", size)
    a = load_observation(tmp_path / "depth.npy", tmp_path / "K.txt", tmp_path / "seg.png")
    b = load_observation(tmp_path / "depth.png", tmp_path / "K.json")  # 16-bit millimetres
    np.testing.assert_allclose(a.depth, b.depth, atol=1e-6)
    pts, lab = a.points()
    assert len(pts) == (depth > 0).sum()
    # pixel (u=70, v=50) sees the box face at z = 0.9: x = (70 - 80) * 0.9 / 500
    i = np.flatnonzero((np.abs(pts[:, 0] - (70 - 80) * 0.9 / 500) < 1e-6) & (np.abs(pts[:, 1] - (50 - 60) * 0.9 / 500) < 1e-6))
    assert len(i) == 1 and pts[i[0], 2] == pytest.approx(0.9) and lab[i[0]] == 1
    assert set(np.unique(lab[pts[:, 2] > 0.95])) == {0}
    np.save(tmp_path / "rgb.npy", np.zeros((120, 160, 3)))
    with pytest.raises(InputError, match="single-channel"):
        load_observation(tmp_path / "rgb.npy", tmp_path / "K.txt")
    np.save(tmp_path / "small.npy", np.zeros((10, 10), np.uint8))
    with pytest.raises(InputError, match="differs from the depth"):
        load_observation(tmp_path / "depth.npy", tmp_path / "K.txt", tmp_path / "small.npy")
    np.save(tmp_path / "empty.npy", np.zeros((120, 160), np.float32))
    with pytest.raises(InputError, match="no valid pixels"):
        load_observation(tmp_path / "empty.npy", tmp_path / "K.txt").points()
    (tmp_path / "bad.txt").write_text("1 2 3")
    with pytest.raises(InputError, match="3x3 pinhole"):
        load_intrinsics(tmp_path / "bad.txt", "--K", (160, 120))


def test_local_regions_keep_grasps_on_their_segment_and_cli_round_trip(tmp_path):
    from grasplab_models.observe import predict_observation, region_boxes

    _scene(tmp_path)
    obs = load_observation(tmp_path / "depth.npy", tmp_path / "K.txt", tmp_path / "seg.png")
    pts, lab = obs.points()
    (c, edge), = region_boxes(pts, lab).values()
    assert c[2] == pytest.approx(0.9, abs=1e-4) and edge == pytest.approx(0.3)  # 2 x 0.072 m clamps to the 0.3 m floor
    torch.manual_seed(0)
    model = ContactGraspNet(TINY)
    g = predict_observation(model, obs, n_grasps=20, local_regions=True, s_high=0.0, s_low=0.0, points=3000)
    assert len(g["score"]) > 0 and (g["segment"] == 1).all()
    on_box = np.abs(g["contact"][:, 2] - 0.9) < 1e-4  # contacts are cloud points of the box face
    assert on_box.all()
    with pytest.raises(InputError, match="needs --segmap"):
        predict_observation(model, load_observation(tmp_path / "depth.npy", tmp_path / "K.txt"), local_regions=True)
    save_checkpoint({"model": model.state_dict(), "config": TINY.to_dict(), "step": 0, "schema_version": SCHEMA_VERSION,
                     "preset": "tiny"}, tmp_path / "checkpoint.pt")
    run = CliRunner()
    r = run.invoke(cli, ["predict", "--checkpoint", str(tmp_path / "checkpoint.pt"), "--depth", str(tmp_path / "depth.npy"),
                         "--K", str(tmp_path / "K.txt"), "--segmap", str(tmp_path / "seg.png"), "--local-regions",
                         "--s-high", "0", "--s-low", "0", "--grasps", "10", "--out", str(tmp_path / "g.npz")])
    assert r.exit_code == 0, r.output
    z = np.load(tmp_path / "g.npz")
    assert {"cam_from_grasp", "opening", "contact_width", "score", "contact", "segment"} <= set(z.files)
    r = run.invoke(cli, ["show", "--grasps", str(tmp_path / "g.npz"), "--depth", str(tmp_path / "depth.npy"),
                         "--K", str(tmp_path / "K.txt"), "--out", str(tmp_path / "g.png")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"
    r = run.invoke(cli, ["predict", "--checkpoint", str(tmp_path / "checkpoint.pt"), "--out", str(tmp_path / "x")])
    assert r.exit_code != 0 and "either --data" in r.output


def test_classify_labels_proposals_against_a_depth_image(tmp_path):
    from grasplab_models.collision.net import PRESETS as COL
    from grasplab_models.collision.net import build_model

    _scene(tmp_path)
    cfg = replace(COL["cpu-small-fast"], name="tiny-fast")
    torch.manual_seed(0)
    net = build_model(cfg)
    save_checkpoint({"model": net.state_dict(), "config": cfg.to_dict(), "step": 0, "schema_version": SCHEMA_VERSION,
                     "preset": "tiny-fast"}, tmp_path / "checkpoint.pt")
    pose = np.tile(np.eye(4), (5, 1, 1))
    pose[:, :3, 3] = [[0, 0, 0.8 - 0.02 * i] for i in range(5)]
    np.savez(tmp_path / "p.npz", cam_from_grasp=pose, width=np.full(5, 0.05))
    r = CliRunner().invoke(cli, ["classify", "--checkpoint", str(tmp_path / "checkpoint.pt"), "--depth",
                                 str(tmp_path / "depth.npy"), "--K", str(tmp_path / "K.txt"), "--grasps",
                                 str(tmp_path / "p.npz"), "--out", str(tmp_path / "l.npz")])
    assert r.exit_code == 0, r.output
    z = np.load(tmp_path / "l.npz")
    from grasplab_models.collision.net import classify

    pts, _ = load_observation(tmp_path / "depth.npy", tmp_path / "K.txt").points(20000)
    net.eval()
    np.testing.assert_allclose(z["score"], classify(net, pts, pose), atol=1e-6)
    assert z["colliding"].tolist() == (z["score"] >= 0.5).tolist()
