"""`models predict --graspnet-root` for every model, then `evaluation ap --graspnet-root` on the dump, on a
GraspNet-1Billion-layout root (tests/graspnet_layout.py): layout, resumption, settings, CRV images."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from click.testing import CliRunner
from grasplab_core.version import SCHEMA_VERSION
from grasplab_models.checkpoints import save_checkpoint

CONTACT = dict(name="tiny", points=64, npoints=(32, 16, 8), nsamples=((8, 8, 8), (8, 8, 8), (4, 4, 4)),
               mlps=(((8, 16),) * 3, ((16, 16),) * 3, ((16, 32),) * 3), global_mlp=(32, 32),
               fp=((32, 32), (32, 32), (32, 32)), head_channels=16, topk=16, batch=2)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    """Untrained checkpoints as `models train` writes them: Contact-GraspNet, its CRV variant, GraspNet."""
    from grasplab_models.contact.net import PRESETS as CON
    from grasplab_models.contact.net import ContactGraspNet
    from grasplab_models.graspnet.net import PRESETS as GN
    from grasplab_models.graspnet.net import GraspNet

    root = tmp_path_factory.mktemp("ckpt")
    torch.manual_seed(0)
    contact = replace(CON["cpu-small"], **CONTACT)
    crv = replace(contact, name="tiny-crv", features=3)
    graspnet = replace(GN["cpu-small"], name="tiny", points=400, sa_npoints=(128, 64, 32, 16), sa_nsamples=(8, 8, 8, 8),
                       sa_radii=(0.02, 0.05, 0.1, 0.2), sa_mlps=((16, 32), (32, 32), (32, 32), (32, 32)),
                       fp_mlps=((32,), (32,)), crop_nsample=16, crop_mlp=(16, 32), op_mlp=(32,), tol_mlp=(32,),
                       num_view=60)
    gn = GraspNet(graspnet)
    with torch.no_grad():  # every seed an object, so that the untrained baseline decodes grasps
        last = [m for m in gn.approach.modules() if isinstance(m, torch.nn.Conv1d)][-1]
        last.bias[:2] = torch.tensor([-10.0, 10.0])
    out = {}
    for name, cfg, model, kind in (("contact", contact, ContactGraspNet(contact), "contact-graspnet"),
                                   ("crv", crv, ContactGraspNet(crv), "contact-graspnet"),
                                   ("graspnet", graspnet, gn, "graspnet")):
        d = root / name
        d.mkdir()
        save_checkpoint({"model": model.state_dict(), "step": 0, "config": cfg.to_dict(), "model_type": kind,
                         "schema_version": SCHEMA_VERSION, "preset": cfg.name}, d / "checkpoint.pt")
        out[name] = d
    return out


def _predict(root, ckpt, dump, *extra):
    from grasplab_models.cli import cli

    return CliRunner().invoke(cli, ["predict", "--checkpoint", str(ckpt), "--graspnet-root", str(root), "--camera",
                                    "realsense", "--split", "seen", "--out", str(dump), "--s-high", "0.0", "--s-low",
                                    "0.0", "--grasps", "20", "--points", "3000", *extra])


def _msg(r):
    return r.output + str(r.exception or "")


def _ap(root, dump, out):
    import warnings

    from grasplab_evaluation.cli import cli

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "29 scenes of the seen split are missing": the root has one
        r = CliRunner().invoke(cli, ["ap", "--split", "seen", "--graspnet-root", str(root), "--camera", "realsense",
                                     "--predictions", str(dump), "--out", str(out)])
    assert r.exit_code == 0, r.output
    return json.loads((out / "report.json").read_text())


@pytest.mark.needs("evaluation")
@pytest.mark.parametrize("model", ["contact", "crv", "graspnet"])
def test_every_model_dumps_the_split_where_graspnet_ap_reads_it(graspnet_layout, checkpoints, tmp_path, model):
    dump = tmp_path / "dump"
    r = _predict(graspnet_layout, checkpoints[model], dump)
    assert r.exit_code == 0, r.output
    files = sorted(p.relative_to(dump).as_posix() for p in dump.rglob("*.npy"))
    assert files == ["scene_0100/realsense/0000.npy", "scene_0100/realsense/0001.npy"]
    for f in files:
        rows = np.load(dump / f)
        assert rows.dtype == np.float32 and rows.ndim == 2 and rows.shape[1] == 17 and len(rows) > 0
        rot = rows[:, 4:13].reshape(-1, 3, 3).astype(np.float64)
        np.testing.assert_allclose(rot @ np.swapaxes(rot, 1, 2), np.broadcast_to(np.eye(3), rot.shape), atol=1e-5)
    man = json.loads((dump / "predict.json").read_text())
    assert man["frames"] == ["0100/0000", "0100/0001"] and man["complete"] and man["camera"] == "realsense"
    assert not (dump / "predict.progress.json").exists()
    rep = _ap(graspnet_layout, dump, tmp_path / "ap")
    assert rep["frames"] == 2 and rep["dataset"]["split"] == "seen" and 0.0 <= rep["AP"] <= 100.0


def test_a_contact_graspnet_dump_is_the_model_s_prediction_on_the_frame_s_depth(graspnet_layout, checkpoints, tmp_path):
    from grasplab_core.grasps import pose_to_graspnet
    from grasplab_models.contact.train import load_contact
    from grasplab_models.graspnet.root import GraspNetFrames
    from grasplab_models.observe import predict_observation
    from grasplab_models.predict_root import frame_seed

    dump = tmp_path / "dump"
    assert _predict(graspnet_layout, checkpoints["contact"], dump).exit_code == 0
    frames = GraspNetFrames(graspnet_layout, "realsense", "seen")
    obs = frames.observation("0100/0001")
    g = predict_observation(load_contact(checkpoints["contact"]), obs, n_grasps=20, s_high=0.0, s_low=0.0,
                            seed=frame_seed(0, "0100/0001"), points=3000)
    np.testing.assert_allclose(np.load(dump / "scene_0100/realsense/0001.npy"),
                               pose_to_graspnet(g["cam_from_grasp"], 0.08, g["score"]).astype(np.float32), atol=1e-6)
    # the grasps sit on the observed surface: every contact is one of the back-projected depth points
    pts, _ = obs.points(None)
    d = np.min(np.linalg.norm(g["contact"][:, None] - pts[None, ::7], axis=2), axis=1)
    assert np.median(d) < 0.01


def test_an_interrupted_dump_resumes_only_the_missing_frames_and_other_settings_are_refused(graspnet_layout, checkpoints,
                                                                                             tmp_path):
    dump = tmp_path / "dump"
    assert _predict(graspnet_layout, checkpoints["contact"], dump).exit_code == 0
    f0, f1 = dump / "scene_0100/realsense/0000.npy", dump / "scene_0100/realsense/0001.npy"
    first = np.load(f1)
    # an interrupted run: one frame missing, the settings file left, no manifest
    f1.unlink()
    (dump / "predict.json").rename(dump / "predict.progress.json")
    before = f0.stat().st_mtime_ns
    r = _predict(graspnet_layout, checkpoints["contact"], dump)
    assert r.exit_code == 0, r.output
    assert "1 predicted now, 1 already there" in r.output and f0.stat().st_mtime_ns == before
    np.testing.assert_array_equal(np.load(f1), first)  # the same frame seed: the same grasps
    r = _predict(graspnet_layout, checkpoints["contact"], dump, "--opening", "predicted")
    assert r.exit_code != 0 and "other settings (opening" in _msg(r) and "--restart" in _msg(r)
    r = _predict(graspnet_layout, checkpoints["contact"], dump, "--opening", "predicted", "--restart")
    assert r.exit_code == 0 and "2 predicted now" in r.output
    assert json.loads((dump / "predict.json").read_text())["opening"] == "predicted"
    r = _predict(graspnet_layout, checkpoints["graspnet"], dump)
    assert r.exit_code != 0 and "other settings" in _msg(r)


def test_the_crv_model_reads_the_graspnet_crv_images_and_names_the_command_when_they_are_missing(graspnet_layout,
                                                                                                 checkpoints, tmp_path):
    import shutil

    from PIL import Image

    root = tmp_path / "root"
    shutil.copytree(graspnet_layout, root)
    assert _predict(root, checkpoints["crv"], tmp_path / "a").exit_code == 0
    crv = root / "scenes/scene_0100/realsense/crv/0001.png"
    img = np.asarray(Image.open(crv))
    Image.fromarray((255 - img).astype(np.uint8)).save(crv)  # other curvature colours, the same depth
    assert _predict(root, checkpoints["crv"], tmp_path / "b").exit_code == 0
    same = np.load(tmp_path / "a/scene_0100/realsense/0000.npy"), np.load(tmp_path / "b/scene_0100/realsense/0000.npy")
    other = np.load(tmp_path / "a/scene_0100/realsense/0001.npy"), np.load(tmp_path / "b/scene_0100/realsense/0001.npy")
    np.testing.assert_array_equal(*same)
    assert other[0].shape != other[1].shape or not np.array_equal(*other)
    crv.unlink()
    r = _predict(root, checkpoints["crv"], tmp_path / "c")
    assert r.exit_code != 0 and "datagen curvature" in _msg(r) and "0001.png" in _msg(r)


@pytest.mark.needs("evaluation")
def test_graspnet_splits_of_the_models_and_of_the_evaluation_are_the_same_table():
    from grasplab_core.graspnet import SPLITS
    from grasplab_evaluation.sources import GRASPNET_SPLITS

    assert SPLITS == GRASPNET_SPLITS


def test_a_split_without_frames_and_a_wrong_split_name_are_one_clear_error(graspnet_layout, checkpoints, tmp_path):
    from grasplab_models.cli import cli

    r = CliRunner().invoke(cli, ["predict", "--checkpoint", str(checkpoints["contact"]), "--graspnet-root",
                                 str(graspnet_layout), "--split", "novel", "--out", str(tmp_path / "d")])
    assert r.exit_code != 0 and "no frame of the novel split" in _msg(r)
    r = CliRunner().invoke(cli, ["predict", "--checkpoint", str(checkpoints["contact"]), "--graspnet-root",
                                 str(graspnet_layout), "--split", "nope", "--out", str(tmp_path / "d")])
    assert r.exit_code == 2 and "seen, similar, novel, test, train" in _msg(r)


def test_a_crv_model_on_one_depth_image_with_its_curvature_image_predicts_what_the_dump_holds(graspnet_layout, checkpoints,
                                                                                             tmp_path):
    import scipy.io
    from grasplab_models.cli import cli
    from grasplab_models.predict_root import frame_seed

    assert _predict(graspnet_layout, checkpoints["crv"], tmp_path / "dump").exit_code == 0
    d = graspnet_layout / "scenes" / "scene_0100" / "realsense"
    np.savetxt(tmp_path / "K.txt", scipy.io.loadmat(d / "meta" / "0001.mat")["intrinsic_matrix"])
    r = CliRunner().invoke(cli, ["predict", "--checkpoint", str(checkpoints["crv"]), "--depth", str(d / "depth" / "0001.png"),
                                 "--K", str(tmp_path / "K.txt"), "--crv", str(d / "crv" / "0001.png"), "--points", "3000",
                                 "--seed", str(frame_seed(0, "0100/0001")), "--s-high", "0.0", "--s-low", "0.0",
                                 "--grasps", "20", "--out", str(tmp_path / "g.npz")])
    assert r.exit_code == 0, _msg(r)
    np.testing.assert_allclose(np.load(tmp_path / "g.npz")["rows"].astype(np.float32),
                               np.load(tmp_path / "dump" / "scene_0100" / "realsense" / "0001.npy"), atol=1e-6)
    r = CliRunner().invoke(cli, ["predict", "--checkpoint", str(checkpoints["crv"]), "--depth", str(d / "depth" / "0001.png"),
                                 "--K", str(tmp_path / "K.txt"), "--out", str(tmp_path / "h.npz")])
    assert r.exit_code != 0 and "curvature image" in _msg(r)
