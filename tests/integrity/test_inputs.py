"""Bad input at the boundary: checkpoints, depth images, options and output paths give one clear line."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from .conftest import assert_refused, leftovers, run


class _Payload:
    """A pickle that creates a file when it is loaded (what a crafted checkpoint could do)."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _crafted(tmp_path):
    import torch

    marker = tmp_path / "pwned"
    run_dir = tmp_path / "evil"
    run_dir.mkdir()
    torch.save({"model": _Payload(marker), "config": {}, "model_type": "contact-graspnet"}, run_dir / "checkpoint.pt")
    return run_dir, marker


def test_a_crafted_checkpoint_runs_no_code(chain, tmp_path):
    ckpt, marker = _crafted(tmp_path)
    for args in (("predict", "--checkpoint", ckpt, "--data", chain.views, "--out", tmp_path / "p"),
                 ("classify", "--checkpoint", ckpt, "--data", chain.views, "--grasps", chain.oracle / "000000.npz",
                  "--out", tmp_path / "c.npz"),
                 ("train", "--model", "contact-graspnet", "--data", chain.views, "--out", ckpt, "--steps", 1)):
        r = run("models", *args)
        assert not marker.exists(), f"loading {ckpt} ran code ({args[0]})"
        assert_refused(r, 1, "refused to load", "nothing in it was run")


@pytest.mark.parametrize("content", [b"", b"\x00" * 64, b"PK\x03\x04 not a zip", pickle.dumps([1, 2, 3]),
                                     pickle.dumps({"model": {}, "config": {}})])
def test_an_empty_or_garbled_checkpoint_is_one_line(chain, tmp_path, content):
    d = tmp_path / "run"
    d.mkdir()
    (d / "checkpoint.pt").write_bytes(content)
    assert_refused(run("models", "predict", "--checkpoint", d, "--data", chain.views, "--out", tmp_path / "p"),
                   1, str(d / "checkpoint.pt"))
    assert_refused(run("models", "train", "--model", "contact-graspnet", "--data", chain.views, "--out", d,
                       "--steps", 1), 1, "checkpoint.pt")


def test_a_checkpoint_of_another_model_names_what_it_is_and_what_is_needed(chain, tmp_path):
    depth = tmp_path / "d.npy"
    np.save(depth, np.full((120, 160), 0.8, np.float32))
    k = tmp_path / "K.txt"
    np.savetxt(k, [[150.0, 0, 79.5], [0, 150, 59.5], [0, 0, 1]])
    for ckpt, got in ((chain.graspnet_ckpt, "GraspNet-baseline"), (chain.collision_ckpt, "Collision-GraspNet")):
        r = run("models", "predict", "--checkpoint", ckpt, "--depth", depth, "--K", k, "--out", tmp_path / "g.npz")
        assert_refused(r, 1, f"a {got} checkpoint", "models predict --depth", "needs a Contact-GraspNet")
    r = run("models", "classify", "--checkpoint", chain.contact_ckpt, "--data", chain.views,
            "--grasps", chain.oracle / "000000.npz", "--out", tmp_path / "c.npz")
    assert_refused(r, 1, "a Contact-GraspNet checkpoint", "models classify", "needs a Collision-GraspNet")
    r = run("models", "predict", "--checkpoint", chain.contact_ckpt, "--data", chain.views, "--collision",
            chain.graspnet_ckpt, "--out", tmp_path / "p")
    assert_refused(r, 1, "--collision", "needs a Collision-GraspNet")
    assert not (tmp_path / "g.npz").exists() and not (tmp_path / "c.npz").exists()


@pytest.mark.parametrize("case", ["64x48", "1280x960", "transposed", "point-cloud", "nan", "negative", "json-size"])
def test_a_depth_image_that_does_not_fit_k_is_refused(chain, tmp_path, case):
    k = tmp_path / "K.txt"
    np.savetxt(k, [[150.0, 0, 79.5], [0, 150, 59.5], [0, 0, 1]])  # a 160 x 120 camera
    shape = {"64x48": (48, 64), "1280x960": (960, 1280), "transposed": (160, 120), "point-cloud": (20000, 3)}
    d = np.full(shape.get(case, (120, 160)), 0.8, np.float32)
    if case == "nan":
        d[5, 5] = np.nan
    if case == "negative":
        d[5, 5] = -0.2
    if case == "json-size":
        k = tmp_path / "K.json"
        k.write_text(json.dumps({"fx": 150.0, "fy": 150, "cx": 79.5, "cy": 59.5, "width": 640, "height": 480}))
    np.save(tmp_path / "d.npy", d)
    r = run("models", "predict", "--checkpoint", chain.contact_ckpt, "--depth", tmp_path / "d.npy", "--K", k,
            "--out", tmp_path / "g.npz")
    assert_refused(r, 1, "--depth", "d.npy")
    assert not (tmp_path / "g.npz").exists()


def test_a_depth_image_that_fits_k_gives_grasps(chain, tmp_path):
    k = tmp_path / "K.txt"
    np.savetxt(k, [[150.0, 0, 79.5], [0, 150, 59.5], [0, 0, 1]])
    d = np.zeros((120, 160), np.float32)
    d[30:90, 40:120] = 0.8
    np.save(tmp_path / "d.npy", d)
    r = run("models", "predict", "--checkpoint", chain.contact_ckpt, "--depth", tmp_path / "d.npy", "--K", k,
            "--out", tmp_path / "g.npz", "--grasps", 5, "--s-high", 0, "--s-low", 0)
    assert r.code == 0, r
    assert set(np.load(tmp_path / "g.npz").files) >= {"cam_from_grasp", "opening", "score"}


USAGE = [
    ("datagen", "render", "--scenes", "0"),
    ("datagen", "render", "--views-per-scene", "0"),
    ("datagen", "render", "--points", "0"),
    ("datagen", "render", "--workers", "0"),
    ("datagen", "scenes", "--workers", "-1"),
    ("datagen", "objects", "--workers", "0"),
    ("models", "predict", "--grasps", "-5"),
    ("models", "train", "--steps", "-3"),
    ("models", "refine", "--tries", "0"),
    ("models", "classify", "--threshold", "1.5"),
    ("evaluation", "ap", "--workers", "0"),
    ("evaluation", "ap", "--split", "bogus"),
]


@pytest.mark.parametrize("argv", USAGE, ids=[" ".join(a[1:]) for a in USAGE])
def test_an_option_out_of_range_is_a_usage_error_naming_it(chain, tmp_path, argv):
    tool, cmd, opt, value = argv
    base = {
        "render": ["--dataset", chain.dataset, "--camera", chain.camera, "--out", tmp_path / "v.zarr"],
        "scenes": ["--library", chain.library, "--grasps", chain.grasps, "--out", tmp_path / "ds"],
        "objects": ["--out", tmp_path / "lib"],
        "predict": ["--checkpoint", chain.contact_ckpt, "--data", chain.views, "--out", tmp_path / "p"],
        "train": ["--data", chain.views, "--out", tmp_path / "run"],
        "refine": ["--checkpoint", chain.collision_ckpt, "--data", chain.views, "--out", tmp_path / "r.npz"],
        "classify": ["--checkpoint", chain.collision_ckpt, "--data", chain.views, "--grasps",
                     chain.oracle / "000000.npz", "--out", tmp_path / "c.npz"],
        "ap": ["--split", "seen", "--data", chain.views, "--predictions", chain.oracle, "--out", tmp_path / "ap"],
    }[cmd]
    r = run(tool, cmd, *base, opt, value)
    assert_refused(r, 2, opt)
    if opt == "--split":
        assert "seen, similar, novel" in r.errors[0]
    assert not leftovers(tmp_path) and sorted(p.name for p in tmp_path.iterdir()) == []


def test_an_unwritable_out_is_refused_before_any_work(chain, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")  # a path under a file cannot be created (whoever runs the tests)
    bad = blocker / "out"
    for tool, *args in (
            ("evaluation", "ap", "--split", "seen", "--data", chain.views, "--predictions", chain.oracle, "--out", bad),
            ("datagen", "render", "--dataset", chain.dataset, "--camera", chain.camera, "--points", 200,
             "--views-per-scene", 1, "--out", bad / "v.zarr"),
            ("models", "predict", "--checkpoint", chain.contact_ckpt, "--data", chain.views, "--out", bad),
            ("models", "train", "--model", "contact-graspnet", "--data", chain.views, "--out", bad, "--steps", 1)):
        r = run(tool, *args)
        assert_refused(r, 1, str(bad))
        assert "timing" not in r.out  # refused before the work, not after it
