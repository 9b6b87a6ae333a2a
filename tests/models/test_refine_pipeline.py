"""The refinement experiment end to end on a real COL store: `models filter` / baseline_scores, the
`models refine` loop, `evaluation recheck` and `evaluation refine` (thesis §5.3, Table 5.9)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from grasplab_core.grasps import pose_to_graspnet
from grasplab_core.reader import ViewReader
from tiny_presets import COLLISION_TINY


@pytest.fixture(scope="module")
def col_views(built):
    """4 COL scenes, 2 views each (tests/datagen_fixtures.py)."""
    return built("views_col_refine")


@pytest.fixture(scope="module")
def run(col_views, tmp_path_factory):
    from grasplab_models.collision.net import PRESETS
    from grasplab_models.collision.train import train

    tiny = COLLISION_TINY.replace(lr=PRESETS["cpu-small"].lr)
    out = tmp_path_factory.mktemp("run") / "tiny"
    train(col_views, out, preset=tiny, steps=2, log_every=1, progress=False, max_test=80)
    return out


def test_baseline_scores_are_mfcm_on_exactly_the_samples_a_training_run_tests_on(col_views, run, tmp_path):
    from grasplab_models.collision.filters import MFCMConfig, mfcm_scores
    from grasplab_models.collision.train import baseline_scores

    m = baseline_scores("mfcm", col_views, tmp_path / "mfcm.npz", max_test=80)
    z, t = np.load(tmp_path / "mfcm.npz"), np.load(run / "test.npz")
    for key in ("view", "grasp", "label", "scene"):  # the same held-out samples, in the same order
        np.testing.assert_array_equal(z[key], t[key], err_msg=key)
    r = ViewReader(col_views)
    held_out = set(np.unique(r.scene_index)[-1:].tolist())  # the last 10 % of 4 scenes: the last one
    assert set(np.unique(z["scene"]).tolist()) == held_out and len(z["label"]) > 10
    poses = np.asarray(r.store["view_grasps"]["cam_from_grasp"][:])
    for v in np.unique(z["view"]):  # the raw score is MFCM's on that view's points, at the 0.08 m opening
        sel = z["view"] == v
        rows = pose_to_graspnet(poses[z["grasp"][sel]].astype(np.float64), 0.08)
        np.testing.assert_allclose(z["raw"][sel], mfcm_scores(r[int(v)]["points"].astype(np.float64), rows))
    colliding = z["raw"] > MFCMConfig().collision_thresh
    np.testing.assert_array_equal(z["score"] >= 0.5, colliding)
    assert m["accuracy"] == pytest.approx(np.mean(colliding == (z["label"] == 1)))


@pytest.mark.needs("evaluation")
def test_refine_loop_then_recheck_on_the_full_meshes_then_the_table_counts(col_views, run, tmp_path, monkeypatch):
    import grasplab_models.collision.net as cn
    import trimesh
    from grasplab_core import gripper as G
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.store import open_store
    from grasplab_evaluation.cli import cli as ecli
    from grasplab_models.cli import cli as mcli
    from grasplab_models.collision.refine import _within, points_between_fingers

    r = ViewReader(col_views)
    x0 = float(np.median(np.asarray(r.store["view_grasps"]["cam_from_grasp"][:])[:, 0, 3]))
    # a stand-in classifier with a known answer: "colliding" iff the grasp's origin lies right of x0
    monkeypatch.setattr(cn, "classify", lambda model, scene, p: (p[:, 0, 3] > x0).astype(float))
    out = tmp_path / "refined.npz"
    res = CliRunner().invoke(mcli, ["refine", "--checkpoint", str(run), "--data", str(col_views), "--tries", "40",
                                    "--search", "random", "--accept", "0.5", "--max-test", "80", "--out", str(out)])
    assert res.exit_code == 0, res.output
    z = read_artefact(out, "refinements")  # core's kind, written by core's writer
    t = np.load(run / "test.npz")
    np.testing.assert_array_equal(z["view"], t["view"])
    np.testing.assert_array_equal(z["grasp"], t["grasp"])
    # exactly the proposals classified colliding are attempted; the others are left as they were
    np.testing.assert_array_equal(z["attempted"], z["original"][:, 0, 3] > x0)
    assert 0 < z["attempted"].sum() < len(z["attempted"]) and z["accepted"].any()
    assert not z["accepted"][~z["attempted"]].any()
    kept = ~z["accepted"]
    np.testing.assert_array_equal(z["pose"][kept], z["original"][kept])
    # an accepted pose is called valid, stays in the trust region, and has observed points between the fingers
    acc = np.flatnonzero(z["accepted"])
    assert (z["pose"][acc, 0, 3] <= x0).all()
    assert _within(z["original"][acc], z["pose"][acc], 0.261, 0.02).all()
    for i in acc:
        pts = r[int(z["view"][i])]["points"].astype(np.float64)
        assert points_between_fingers(pts, z["pose"][i][None])[0] >= 5
    assert (z.attrs["search"], z.attrs["accept"], z.attrs["max_tries"]) == ("random", 0.5, 40)

    checked = tmp_path / "checked.npz"
    res = CliRunner().invoke(ecli, ["recheck", "--data", str(col_views), "--refined", str(out), "--out", str(checked)])
    assert res.exit_code == 0, res.output
    c = read_artefact(checked, "refinement_checks")
    # the originals are the store's own held-out grasps: their full-mesh verdict is the COL label
    np.testing.assert_array_equal(c["original_colliding"], z["label"] == 1)
    # refined poses, against an independent check: trimesh's collision manager on the same scene meshes
    sc = open_store(r.store.header["scenes_store"])
    lib = open_store(f"{sc.header['library']}/library.zarr")
    mesh_of = dict(zip(lib["objects"].strings("name"), lib["objects"].strings("mesh_path"), strict=True))
    grip = G.collision_mesh(G.MAX_OPENING)
    for v in np.unique(z["view"][acc]):
        k = int(r.scene_index[int(v)])
        cm = trimesh.collision.CollisionManager()
        box = trimesh.creation.box(np.asarray(sc["scenes"]["support_extents"][k]))
        box.apply_transform(np.asarray(sc["scenes"]["world_from_support"][k]))
        cm.add_object("support", box)
        os_ = sc.child_slice("scenes", "object_ends", k)
        for j, (name, pose) in enumerate(zip(sc["scene_objects"].strings("object_name")[os_],
                                             np.asarray(sc["scene_objects"]["world_from_object"][os_]), strict=True)):
            m = trimesh.load(f"{sc.header['library']}/{mesh_of[name]}", force="mesh", process=False)
            cm.add_object(str(j), m, transform=pose)
        for i in acc[z["view"][acc] == v]:
            hit = cm.in_collision_single(grip, transform=r.world_from_cam[int(v)] @ z["pose"][i])
            assert c["collision_free"][i] == (not hit)
    res = CliRunner().invoke(ecli, ["refine", "--results", str(checked), "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    rep = json.loads((tmp_path / "rep" / "refine.json").read_text())
    ok = c["accepted"] & c["attempted"]
    assert rep["attempted"] == int(c["attempted"].sum()) and rep["successful"] == int(ok.sum())
    assert rep["fully_valid"] == int((ok & c["collision_free"] & c["grasping"]).sum())
    assert rep["settings"] == {"search": "random", "accept": 0.5, "max_tries": 40, "checkpoint": str(run.resolve()),
                               "preset": "tiny", "steps": 2, "threshold": 0.5, "pivot": "centre", "min_points": 5}
