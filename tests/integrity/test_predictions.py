"""Prediction folders and files: complete, readable and bounded, or one clear line before any scoring."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from .conftest import ap_of, assert_refused


@pytest.fixture
def preds(chain, tmp_path):
    """A private copy of the oracle predictions (4 frames, with predict.json)."""
    return shutil.copytree(chain.oracle, tmp_path / "preds")


def test_a_half_written_folder_is_refused_and_allow_missing_scores_it_exactly(chain, tmp_path, preds):
    rep = json.loads((chain.root / "ap" / "report.json").read_text())
    (preds / "predict.json").unlink()  # a predictor that died after two of its four frames
    for f in ("000002.npz", "000003.npz"):  # the two views of the second scene
        (preds / f).unlink()
    r, ap = ap_of(chain, tmp_path, predictions=preds)
    assert_refused(r, 1, "--allow-missing")
    assert ap is None
    r, ap = ap_of(chain, tmp_path, "--allow-missing", predictions=preds)
    assert r.code == 0, r
    # the two present frames score as before, the two missing ones 0: the mean over four frames
    assert ap == pytest.approx(rep["per_scene"]["scene_000000"]["AP"] * 2 / 4, abs=1e-9)
    assert "2 of 4 frames have no prediction file" in r.out


def test_an_empty_folder_is_refused(chain, tmp_path):
    (tmp_path / "empty").mkdir()
    r, ap = ap_of(chain, tmp_path, predictions=tmp_path / "empty")
    assert_refused(r, 1, "no prediction file for any of the 4 frames")
    assert ap is None


def test_a_failed_rerun_of_predict_leaves_a_folder_that_is_refused_not_a_mix_of_two_runs(chain, tmp_path, preds):
    from .conftest import chunk_files, damage, run

    shard = chunk_files(chain.views / "views" / "points")[1]  # views 2 and 3
    with damage(shard, "zero", offset=0.3):
        r = run("models", "predict", "--checkpoint", chain.contact_ckpt, "--data", chain.views, "--out", preds,
                "--grasps", 5)
        assert r.code == 1, r
    # views 0 and 1 were predicted again; the oracle's files of views 2 and 3 are gone, not kept
    assert sorted(p.name for p in preds.iterdir()) == ["000000.npz", "000001.npz"]
    r, ap = ap_of(chain, tmp_path, predictions=preds)
    assert_refused(r, 1, "2 of 4 frames have no prediction file")


def test_a_damaged_or_foreign_manifest_is_refused(chain, tmp_path, preds):
    m = json.loads((preds / "predict.json").read_text())
    (preds / "predict.json").write_text("{ half a json")
    assert_refused(ap_of(chain, tmp_path, predictions=preds)[0], 1, "predict.json", "damaged")
    (preds / "predict.json").write_text(json.dumps({**m, "frames": m["frames"][:2]}))
    assert_refused(ap_of(chain, tmp_path, predictions=preds)[0], 1, "lists 2 frames")
    other = {**m, "views_store": {"path": "/elsewhere/v.zarr", "content_digest": "0" * 24}}
    (preds / "predict.json").write_text(json.dumps(other))
    assert_refused(ap_of(chain, tmp_path, predictions=preds)[0], 1, "not on this views store")


def _rows(n, rng):
    from grasplab_core.sampling import random_rotations

    r = np.zeros((n, 17))
    r[:, 0], r[:, 1], r[:, 2], r[:, 3] = rng.random(n), 0.05, 0.02, 0.02
    r[:, 4:13] = random_rotations(n, np.pi, rng).reshape(n, 9)
    r[:, 13:16] = rng.uniform(-0.1, 0.1, (n, 3)) + [0, 0, 1.0]
    return r


@pytest.mark.parametrize("case", ["strings", "bytes", "objects", "complex", "1d", "wrong-width", "truncated", "garbage",
                                  "npz-missing-score", "npz-unequal", "npz-strings", "too-many-rows"])
def test_a_malformed_prediction_file_is_refused_naming_it(chain, tmp_path, preds, case):
    rng = np.random.default_rng(0)
    npy = preds / "000001.npy"  # a .npy is read before the .npz of the same frame
    rows = _rows(30, rng)
    if case == "strings":
        np.save(npy, rows.astype(str))
    elif case == "bytes":
        np.save(npy, rows.astype("S8"))
    elif case == "complex":  # cast to float, it lost its imaginary part with a ComplexWarning on stderr
        np.save(npy, rows.astype(complex))
    elif case == "objects":
        np.save(npy, np.array([{"a": 1}] * 17, dtype=object).reshape(1, 17), allow_pickle=True)
    elif case == "1d":
        np.save(npy, rows[:, 0])
    elif case == "wrong-width":
        np.save(npy, rows[:, :16])
    elif case == "truncated":
        np.save(npy, rows)
        npy.write_bytes(npy.read_bytes()[:-100])
    elif case == "garbage":
        npy.write_bytes(b"\x93NUMPY garbage" * 10)
    elif case == "too-many-rows":
        np.save(npy, np.zeros((300_001, 17)))
    else:
        npy = preds / "000001.npz"
        z = dict(np.load(npy))
        if case == "npz-missing-score":
            z.pop("score")
        elif case == "npz-unequal":
            z["opening"] = z["opening"][:-1]
        else:
            z["score"] = z["score"].astype(str)
        np.savez(npy, **z)
    r, ap = ap_of(chain, tmp_path, predictions=preds)
    assert_refused(r, 1, npy.name)
    assert ap is None and "Warning" not in r.err


def test_nan_rows_are_dropped_with_a_warning_and_the_rest_scored(chain, tmp_path, preds):
    """Only the damaged rows go: the frame's other predictions score as before."""
    z = dict(np.load(preds / "000001.npz"))
    n = len(z["score"])
    z["cam_from_grasp"] = np.concatenate([z["cam_from_grasp"], np.full((3, 4, 4), np.nan)])
    z["opening"] = np.concatenate([z["opening"], np.full(3, 0.08)])
    z["score"] = np.concatenate([z["score"], np.full(3, -1.0)])  # lowest scores: no effect on the rest
    np.savez(preds / "000001.npz", **z)
    r, ap = ap_of(chain, tmp_path, predictions=preds)
    assert r.code == 0 and ap == chain.baseline_ap, r
    assert "3 rows with NaN" in (tmp_path / "ap-0" / "report.md").read_text() and n > 0


def _naive_nms(rows, translation, rotation):
    """The reference's greedy NMS, one grasp at a time (quadratic: for small inputs only)."""
    order = np.argsort(-rows[:, 0], kind="stable")
    keep = []
    for i in order:
        ok = True
        for j in keep:
            d = np.linalg.norm(rows[i, 13:16] - rows[j, 13:16])
            ri, rj = rows[i, 4:13].reshape(3, 3), rows[j, 4:13].reshape(3, 3)
            ang = np.arccos(np.clip((np.trace(ri @ rj.T) - 1) / 2, -1, 1))
            if d < translation and ang < rotation:
                ok = False
                break
        if ok:
            keep.append(i)
    return np.array(keep, np.int64)


@pytest.mark.parametrize(("n", "spread", "seed"), [(1, 0.1, 0), (40, 0.02, 1), (400, 0.1, 2), (700, 0.05, 3)])
def test_nms_keeps_exactly_the_grasps_of_the_greedy_reference(n, spread, seed):
    from grasplab_evaluation.geometry import grasp_nms

    rng = np.random.default_rng(seed)
    rows = _rows(n, rng)
    rows[:, 13:16] = rng.uniform(-spread, spread, (n, 3))
    rows[: n // 4, 0] = 0.5  # ties are broken by row order
    if n > 10:
        rows[-5:] = rows[0]  # exact duplicates
    expect = _naive_nms(rows, 0.03, np.pi / 6)
    got = grasp_nms(rows, 0.03, np.pi / 6, block=64)  # small blocks: the kept-grasp trees are crossed often
    np.testing.assert_array_equal(got, expect)
