"""The GraspNet baseline: cylinder query, view/angle conventions, labels on a box, overfitting, decoding."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from grasplab_core import gripper as G
from grasplab_core.grasps import graspnet_to_pose, pose_to_graspnet
from grasplab_models.graspnet.net import (
    GraspNet,
    cylinder_query,
    decode,
    grasp_views,
    graspnet_labels,
    graspnet_losses,
    heads_from_labels,
    view_angle_to_matrix,
)
from tiny_presets import GRASPNET_TINY

TINY = GRASPNET_TINY


def test_cylinder_query_matches_brute_force(rng):
    xyz = torch.from_numpy(rng.uniform(-0.1, 0.1, (1, 500, 3)))
    centres = xyz[:, :7]
    rot = view_angle_to_matrix(torch.from_numpy(rng.normal(size=(1, 7, 3))), torch.from_numpy(rng.uniform(0, 3, (1, 7))))
    got = cylinder_query(xyz, centres, rot, 0.03, -0.02, (0.01, 0.04), 16, chunk=3)
    for h, g in zip((0.01, 0.04), got, strict=True):
        for s in range(7):
            local = (xyz[0] - centres[0, s]) @ rot[0, s]
            inside = np.flatnonzero(((local[:, 1] ** 2 + local[:, 2] ** 2 < 0.03 ** 2) & (local[:, 0] > -0.02)
                                     & (local[:, 0] < h)).numpy())[:16]
            ref = np.concatenate([inside, np.full(16 - len(inside), inside[0] if len(inside) else 0)])
            assert g[0, s].tolist() == ref.tolist()


def test_views_and_rotations_follow_graspnet_conventions(rng):
    v = grasp_views(300)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(v[:, 2], (2 * np.arange(300) + 1) / 300 - 1)  # the lattice's evenly spaced heights
    assert abs(v.mean(0)).max() < 0.01  # a uniform covering of the sphere
    towards = torch.from_numpy(rng.normal(size=(50, 3)))
    ang = torch.from_numpy(rng.uniform(0, math.pi, 50))
    r = view_angle_to_matrix(towards, ang)
    np.testing.assert_allclose((r.transpose(-1, -2) @ r).numpy(), np.broadcast_to(np.eye(3), (50, 3, 3)), atol=1e-12)
    np.testing.assert_allclose(torch.det(r).numpy(), 1.0, atol=1e-12)
    np.testing.assert_allclose(r[..., 0].numpy(), torch.nn.functional.normalize(towards, dim=-1).numpy(), atol=1e-12)
    r0 = view_angle_to_matrix(towards, torch.zeros(50))
    assert abs(r0[:, 2, 1]).max() < 1e-12  # at angle 0 the closing axis is horizontal: (-x_y, x_x, 0)
    down = view_angle_to_matrix(torch.tensor([[0.0, 0.0, 1.0]]), torch.zeros(1))[0]
    np.testing.assert_allclose(down[:, 1].numpy(), [0, 1, 0])  # the degenerate case takes y = (0, 1, 0)
    # decoded rows turn into Panda poses that the core's conversion maps back to the same rows
    rows = np.zeros((50, 17))
    rows[:, 1], rows[:, 2], rows[:, 3] = 0.05, 0.02, 0.03
    rows[:, 4:13] = r.numpy().reshape(50, 9)
    rows[:, 13:16] = rng.normal(size=(50, 3))
    pose, width, _ = graspnet_to_pose(rows)
    back = pose_to_graspnet(pose, width, depth=0.03)
    np.testing.assert_allclose(back[:, 4:16], rows[:, 4:16], atol=1e-12)


def _box_grasp(closing: str, centre=(0.0, 0.0), top=0.5, into=0.02):
    """A top-down Panda grasp (camera looks down +z) on a box top at z = ``top``."""
    p = np.eye(4)
    x = np.array([1.0, 0, 0]) if closing == "x" else np.array([0, 1.0, 0])
    p[:3, 0], p[:3, 2] = x, [0, 0, 1]
    p[:3, 1] = np.cross(p[:3, 2], p[:3, 0])
    p[:3, 3] = [centre[0], centre[1], top + into - G.TIP_DEPTH]
    return p


def test_labels_on_a_box_give_the_analytic_view_angle_and_depth():
    cfg = replace(TINY, num_view=300)
    poses = np.stack([_box_grasp("x", (0.0, 0.0)), _box_grasp("y", (0.05, 0.0))])
    grasps = {"cam_from_grasp": torch.from_numpy(poses).float()[None], "contact_width": torch.tensor([[0.04, 0.06]]),
              "col_label": torch.zeros(1, 2, dtype=torch.int8)}
    seeds = torch.tensor([[[0.0, 0.0, 0.5], [0.05, 0.0, 0.5], [0.3, 0.3, 0.6]]])
    inst = torch.tensor([[1, 1, 0]])
    lab = graspnet_labels(cfg, seeds, inst, grasps, torch.ones(1, 2, dtype=torch.bool))
    views = grasp_views(300)
    assert lab["labelled"][0].tolist() == [True, True, False] and lab["objectness"][0].tolist() == [1, 1, 0]
    assert (lab["view"][0, :2] == int(np.argmax(views @ [0, 0, -1.0]))).all()  # the view straight above
    # towards (0, 0, 1) has y = (0, 1, 0), z = (-1, 0, 0): closing along x is 90 degrees (bin 6), along y 0
    assert lab["angle"][0, :2].tolist() == [6, 0]
    assert lab["depth"][0, :2].tolist() == [1, 1]  # the fingertips 2 cm beyond the seed: the 0.02 m bin
    np.testing.assert_allclose(lab["width"][0, :2].numpy(), [0.04, 0.06])
    assert lab["view_target"][0, 0].max() == pytest.approx(np.exp(-np.arccos(views[lab["view"][0, 0]] @ [0, 0, -1.0]) ** 2
                                                                  / (2 * np.radians(8.0) ** 2)), rel=1e-5)
    assert (lab["tolerance"][0, :2] >= 0).all() and lab["tolerance"][0, :2].max() <= 0.05


def test_the_model_overfits_one_scene_and_decodes_its_grasps(rng):
    torch.manual_seed(0)
    table = np.c_[rng.uniform(-0.08, 0.08, (250, 2)), np.full(250, 0.6)]
    box = np.c_[rng.uniform(-0.04, 0.04, (150, 2)), np.full(150, 0.5)]
    pts = torch.from_numpy(np.concatenate([box, table]).astype(np.float32))[None]
    inst = torch.cat([torch.ones(1, 150, dtype=torch.long), torch.zeros(1, 250, dtype=torch.long)], 1)
    centres = [(x, y) for x in np.linspace(-0.03, 0.03, 5) for y in np.linspace(-0.03, 0.03, 5)]
    poses = np.stack([_box_grasp("x", c) for c in centres])
    grasps = {"cam_from_grasp": torch.from_numpy(poses).float()[None], "contact_width": torch.full((1, 25), 0.06),
              "col_label": torch.zeros(1, 25, dtype=torch.int8)}
    mask = torch.ones(1, 25, dtype=torch.bool)
    cfg = replace(TINY, label_radius=0.02)
    model = GraspNet(cfg)
    opt = torch.optim.Adam(model.parameters(), lr=5e-3)
    hist = []
    for _ in range(80):
        s1 = model.stage1(pts)
        lab = graspnet_labels(cfg, s1["seeds"].detach(), torch.gather(inst, 1, s1["seed_idx"]), grasps, mask)
        top, top_rot = model.top_view_rot(s1["view_score"].detach())
        rot = torch.where(lab["labelled"][..., None, None], lab["rot"], top_rot)
        pred = {**s1, "top_view": top, **model.stage2(pts, s1["seeds"], rot)}
        ls = graspnet_losses(pred, lab, cfg)
        hist.append({k: float(v.detach()) for k, v in ls.items()})
        opt.zero_grad()
        ls["total"].backward()
        opt.step()
    assert lab["labelled"].sum() > 5
    assert hist[-1]["objectness"] < 0.3 * hist[0]["objectness"] and hist[-1]["angle"] < 0.3 * hist[0]["angle"]
    model.eval()
    with torch.no_grad():
        pred = model(pts)
    rows = decode(model, pred)[0]
    assert len(rows) > 0 and np.all(rows[:, 1] <= 0.1) and np.all(rows[:, 3] > 0)
    r = rows[:, 4:13].reshape(-1, 3, 3)
    # kept seeds are box seeds, approached from above, closing along x
    assert np.all(rows[:, 15] < 0.55)
    assert np.mean(r[:, 2, 0] > 0.9) > 0.8 and np.mean(np.abs(r[:, 0, 1]) > 0.9) > 0.8


def _graspnet_root(tmp_path):
    """A GraspNet-1Billion root: one frame, one object (id 0, pose = identity) with hand-set labels."""
    import scipy.io
    from PIL import Image

    d = tmp_path / "scenes" / "scene_0000" / "realsense"
    for sub in ("depth", "label", "meta"):
        (d / sub).mkdir(parents=True)
    depth = np.full((120, 160), 700, np.uint16)  # the table at 0.7 m
    label = np.zeros((120, 160), np.uint8)
    depth[40:80, 60:100], label[40:80, 60:100] = 500, 1  # object 0's face at 0.5 m
    Image.fromarray(depth).save(d / "depth" / "0000.png")
    Image.fromarray(label).save(d / "label" / "0000.png")
    K = np.array([[500.0, 0, 80], [0, 500.0, 60], [0, 0, 1]])
    scipy.io.savemat(d / "meta" / "0000.mat", {"poses": np.eye(4)[:3, :, None], "cls_indexes": np.array([[1]]),
                                               "intrinsic_matrix": K, "factor_depth": np.array([[1000]])})
    (tmp_path / "scenes" / "scene_0000" / "object_id_list.txt").write_text("0\n")
    pts = np.array([[0.0, 0.0, 0.5], [0.01, 0.0, 0.5], [0.0, 0.01, 0.5], [0.01, 0.01, 0.5]])
    shape = (4, 300, 12, 4)
    scores, coll = np.full(shape, -1.0), np.zeros(shape, bool)
    offsets = np.zeros((*shape, 3))
    offsets[..., 2] = 0.05
    scores[0, 7, 3, 2], scores[1, 7, 3, 2], scores[2, 11, 5, 1] = 0.2, 0.8, 0.4
    scores[0, 9, 1, 0], coll[0, 9, 1, 0] = 0.1, True  # better, but colliding with its own object
    scores[3, 7, 3, 2] = 0.3  # good, but colliding with the scene (below)
    offsets[2, 11, 5, 1, 2] = 0.07
    (tmp_path / "grasp_label").mkdir()
    np.savez(tmp_path / "grasp_label" / "000_labels.npz", points=pts, offsets=offsets, scores=scores, collision=coll)
    (tmp_path / "collision_label" / "scene_0000").mkdir(parents=True)
    scene_coll = np.zeros(shape, bool)
    scene_coll[3, 7, 3, 2] = True
    np.savez(tmp_path / "collision_label" / "scene_0000" / "collision_labels.npz", arr_0=scene_coll)
    return tmp_path, pts


def test_graspnet_root_labels_follow_the_release(tmp_path):
    from grasplab_models.graspnet.root import GraspNetRoot, root_labels

    root_dir, pts = _graspnet_root(tmp_path)
    root = GraspNetRoot(root_dir, points=500)
    item = root.item(0, np.random.default_rng(0))
    assert set(np.unique(item["point_instance"])) == {0, 1} and item["objects"][0][0] == 0
    seeds = torch.from_numpy(np.concatenate([pts, [[0.2, 0.2, 0.7]]]).astype(np.float32))[None]
    lab = root_labels(replace(TINY, num_view=300), root, [item], seeds, torch.tensor([[1, 1, 1, 1, 0]]))
    # mu 0.2 -> log(0.8 / 0.2); the self-colliding mu 0.1 does not count
    assert lab["labelled"][0].tolist() == [True, False, True, False, False]
    assert (lab["view"][0, 0].item(), lab["angle"][0, 0].item(), lab["depth"][0, 0].item()) == (7, 3, 2)
    assert (lab["view"][0, 2].item(), lab["angle"][0, 2].item(), lab["depth"][0, 2].item()) == (11, 5, 1)
    assert lab["width"][0, 2].item() == pytest.approx(0.07)
    assert lab["view_target"][0, 0, 7].item() == pytest.approx(math.log(4.0), rel=1e-5)
    assert lab["view_target"][0, 1].max().item() == 0.0  # the batch's worst good grasp scores 0 (log(mu_max / mu))
    assert lab["view_target"][0, 3].max().item() == 0.0  # scene collision removes point 3's only grasp
    assert torch.isnan(lab["tolerance"]).all()  # no tolerance labels downloaded: the loss skips them


def test_training_on_a_graspnet_root_logs_every_step_and_reports_its_saved_model_on_the_root_s_frames(tmp_path):
    import json

    from grasplab_models.graspnet.train import _RootData, evaluate_graspnet, load_graspnet, train_graspnet

    root_dir, _ = _graspnet_root(tmp_path / "gn")
    preset = replace(TINY, num_view=300)
    m = train_graspnet(None, tmp_path / "run", preset=preset, steps=2, log_every=1, progress=False,
                       graspnet_root=root_dir)
    log = [json.loads(x) for x in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2] and all(np.isfinite(r["loss"]) for r in log)
    # the held-out figures are those of the checkpoint on the root's own frame (the one frame is also the
    # held-out one), with the labels of the root: recomputed from the saved model, they agree
    rd = _RootData(root_dir, "realsense", preset.points, 0)
    rd.set_epoch(1)  # the loop's last epoch
    train_idx, test_idx = rd.split()
    held = test_idx if len(test_idx) else train_idx[:2]
    again = evaluate_graspnet(load_graspnet(tmp_path / "run"), rd, held, rd.root)
    assert m["steps"] == 2 and m["test_views"] == len(held) == 1
    assert again["test_total"] == pytest.approx(m["test_total"], rel=1e-5)
    assert again["test_objectness_accuracy"] == pytest.approx(m["test_objectness_accuracy"])
    with pytest.raises(Exception, match="either a views store"):
        train_graspnet(None, tmp_path / "run2", preset=TINY, steps=1, progress=False)


def test_labels_decoded_by_perfect_heads_give_back_the_labelled_grasps(rng):
    """The round trip graspnet_labels -> decode -> graspnet_to_pose: each labelled seed's decoded Panda pose
    has its grasp's approach within the view lattice's spacing, its closing axis within half an angle bin
    (modulo the gripper's 180-degree symmetry) and its fingertips within the label radius plus half a depth
    bin; the decoded opening is 1.2 x the contact width."""
    cfg = replace(TINY, num_view=300, label_radius=0.01)
    poses = []
    for k in range(6):  # turned grasps on a slab top at z = 0.5 (the camera looks down +z)
        tilt = rng.uniform(0, 0.5)
        a = np.array([np.sin(tilt) * np.cos(k), np.sin(tilt) * np.sin(k), np.cos(tilt)])
        x = np.cross(a, rng.normal(size=3))
        x /= np.linalg.norm(x)
        p = np.eye(4)
        p[:3, 0], p[:3, 2] = x, a
        p[:3, 1] = np.cross(a, x)
        tips = np.array([0.06 * k - 0.15, 0.0, 0.52])
        p[:3, 3] = tips - G.TIP_DEPTH * a
        poses.append(p)
    poses = np.stack(poses)
    tips = poses[:, :3, 3] + G.TIP_DEPTH * poses[:, :3, 2]
    seeds = torch.from_numpy(tips - 0.02 * poses[:, :3, 2] + rng.uniform(-0.003, 0.003, (6, 3))).float()[None]
    grasps = {"cam_from_grasp": torch.from_numpy(poses).float()[None], "contact_width": torch.full((1, 6), 0.05),
              "col_label": torch.zeros(1, 6, dtype=torch.int8)}
    lab = graspnet_labels(cfg, seeds, torch.ones(1, 6, dtype=torch.long), grasps, torch.ones(1, 6, dtype=torch.bool))
    assert lab["labelled"].all()
    model = GraspNet(cfg)
    rows = decode(model, heads_from_labels(cfg, seeds, lab))[0]
    pose, opening, _ = graspnet_to_pose(rows)
    spacing = np.degrees(np.sqrt(4 * np.pi / 300))  # the lattice's mean spacing, ~11.7 degrees
    approach_err = np.degrees(np.arccos(np.clip((pose[:, :3, 2] * poses[:, :3, 2]).sum(-1), -1, 1)))
    assert approach_err.max() < spacing
    closing_err = np.degrees(np.arccos(np.clip(np.abs((pose[:, :3, 0] * poses[:, :3, 0]).sum(-1)), 0, 1)))
    assert closing_err.max() < 7.5 + spacing  # half a 15-degree bin, plus the view's own turn
    got_tips = pose[:, :3, 3] + G.TIP_DEPTH * pose[:, :3, 2]
    assert np.linalg.norm(got_tips - tips, axis=1).max() < 0.01 + 0.005 + 0.02 * np.radians(spacing)
    np.testing.assert_allclose(opening, 1.2 * 0.05, rtol=1e-6)


def test_graspable_objectness_all_grasp_view_targets_and_their_decoding():
    """objectness='graspable' makes only labelled seeds positive (an unlabelled object seed is negative);
    view_target='all' is the elementwise max of the targets of every grasp within the label radius ('nearest':
    one grasp's); decode with 'graspable' keeps every seed, its score times its graspable probability, where
    the release keeps the objectness-positive seeds only."""
    cfg = replace(TINY, num_view=300, label_radius=0.01)
    up, side = _box_grasp("x", (0.0, 0.0)), _box_grasp("y", (0.0, 0.0))
    turn = np.eye(4)
    turn[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]  # the second grasp approaches along +y (a side grasp)
    side = side.copy()
    side[:3, :3] = turn[:3, :3] @ side[:3, :3]
    seed = up[:3, 3] + (G.TIP_DEPTH - 0.02) * up[:3, 2]  # every grasp's 0.02 m label point is at the seed
    side[:3, 3] = seed - (G.TIP_DEPTH - 0.02) * side[:3, 2]
    tilt = up.copy()  # a third grasp, its approach 10 degrees from the first one's, its 0.02 m label point there too
    c, sn = np.cos(np.radians(10)), np.sin(np.radians(10))
    tilt[:3, :3] = np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]]) @ up[:3, :3]
    tilt[:3, 3] = seed - (G.TIP_DEPTH - 0.02) * tilt[:3, 2]
    poses = np.stack([up, side, tilt])
    grasps = {"cam_from_grasp": torch.from_numpy(poses).float()[None],
              "contact_width": torch.tensor([[0.04, 0.05, 0.04]]), "col_label": torch.zeros(1, 3, dtype=torch.int8)}
    seeds = torch.from_numpy(np.stack([seed, [0.3, 0.3, 0.5]])).float()[None]
    inst, mask = torch.tensor([[1, 1]]), torch.ones(1, 3, dtype=torch.bool)
    views = torch.from_numpy(grasp_views(300)).float()
    v_up, v_side = int(torch.argmax(views @ -torch.from_numpy(up[:3, 2]).float())), \
        int(torch.argmax(views @ -torch.from_numpy(side[:3, 2]).float()))
    near = graspnet_labels(cfg, seeds, inst, grasps, mask)
    both = graspnet_labels(replace(cfg, view_target="all", objectness="graspable"), seeds, inst, grasps, mask)
    assert near["objectness"][0].tolist() == [1, 1] and both["objectness"][0].tolist() == [1, 0]
    assert near["labelled"][0].tolist() == both["labelled"][0].tolist() == [True, False]
    t_near, t_both = near["view_target"][0, 0], both["view_target"][0, 0]
    alone = [graspnet_labels(cfg, seeds, inst, {k: v[:, [g]] for k, v in grasps.items()}, mask[:, :1])["view_target"][0, 0]
             for g in range(3)]  # each grasp's own target at the seed
    np.testing.assert_allclose(t_both.numpy(), np.max([t.numpy() for t in alone], axis=0), atol=1e-7)  # the max, not a sum
    assert (alone[0] * alone[2]).max() > 0.1  # the first and third grasps' targets overlap: a sum would exceed the max
    assert any(np.array_equal(t_near.numpy(), t.numpy()) for t in alone)  # 'nearest': one grasp's target
    assert t_both[v_up] > 0.5 and t_both[v_side] > 0.5  # 'all': a peak at each grasp's view
    # decode: every seed, ranked by P(graspable) x score x tolerance / 0.05
    gcfg = replace(cfg, objectness="graspable")
    model = GraspNet(gcfg)
    pred = heads_from_labels(gcfg, seeds, both)
    pred["objectness"] = torch.tensor([[[0.0, 2.0], [1.0, 0.0]]])
    rows = decode(model, pred)[0]
    p = torch.tensor([[0.0, 2.0], [1.0, 0.0]]).softmax(-1)[:, 1].numpy()
    assert len(rows) == 2
    np.testing.assert_allclose(rows[:, 0], p, atol=1e-6)  # both seeds have score 1 at their depth
    released = decode(GraspNet(cfg), {**pred})[0]
    assert len(released) == 1 and released[0, 0] == pytest.approx(1.0)


def test_predictions_on_a_store_write_the_asked_opening_and_keep_the_width_head(tmp_path):
    """`models predict --data` with a GraspNet checkpoint: a fixed opening (the default, the Panda's 0.08 m, as
    for Contact-GraspNet) in both ``opening`` and the rows' width column, the width head as ``contact_width``;
    'predicted' keeps the release's decoded width (1.2 x the head); 'contact' writes the head itself. The poses
    and scores are the same in all three."""
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.testing import make_tiny_store
    from grasplab_core.version import SCHEMA_VERSION
    from grasplab_models.checkpoints import save_checkpoint
    from grasplab_models.predict import predict_views

    data = make_tiny_store(tmp_path / "v.zarr", "views", n=2, seed=2, dims={"N": 400})
    cfg = replace(TINY, objectness="graspable")  # every seed is decoded: grasps even from an untrained model
    torch.manual_seed(0)
    net = GraspNet(cfg)
    with torch.no_grad():  # width head around 5 cm (untrained it sits at or below 0, where decoding clips to 0)
        net.operation[-1].bias[2 * cfg.num_angle:] = 0.05
    save_checkpoint({"model": net.state_dict(), "config": cfg.to_dict(), "step": 0,
                     "schema_version": SCHEMA_VERSION, "preset": "tiny", "model_type": "graspnet"},
                    tmp_path / "checkpoint.pt")
    got = {}
    for name, opening in (("fixed", G.MAX_OPENING), ("predicted", "predicted"), ("contact", "contact")):
        predict_views(tmp_path / "checkpoint.pt", data, tmp_path / name, progress=False, opening=opening)
        got[name] = read_artefact(tmp_path / name / "000000.npz", "grasps")
    fixed, pred, cont = got["fixed"], got["predicted"], got["contact"]
    n = len(fixed["score"])
    assert n > 0
    # the release's decoding of the same heads: 1.2 x the width head at the chosen angle and depth, in [0, 0.1]
    from grasplab_core.reader import ViewReader
    from grasplab_models.graspnet.train import load_graspnet, predict_graspnet_view

    release = predict_graspnet_view(load_graspnet(tmp_path / "checkpoint.pt"), ViewReader(data)[0]["points"],
                                    seed=0)["opening"]
    np.testing.assert_array_equal(pred["opening"], release)
    assert release.min() > 0 and release.max() <= 0.1
    np.testing.assert_array_equal(fixed["opening"], np.full(n, G.MAX_OPENING))
    np.testing.assert_array_equal(cont["opening"], release / 1.2)
    for other in (fixed, pred, cont):
        np.testing.assert_array_equal(other["rows"][:, 1], other["opening"])
        np.testing.assert_array_equal(other["contact_width"], release / 1.2)
        np.testing.assert_array_equal(other["cam_from_grasp"], fixed["cam_from_grasp"])
        np.testing.assert_array_equal(other["score"], fixed["score"])
    with pytest.raises(ValueError, match="'predicted' or 'contact'"):
        predict_views(tmp_path / "checkpoint.pt", data, tmp_path / "bad", progress=False, opening="open")


def test_floor_depth_labels_never_put_the_fingertips_deeper_than_the_labelled_grasp():
    """A top-down grasp with its fingertips at z = 0.52 (the approach is +z, so deeper is larger z). A seed at
    z = 0.503 is nearest the 0.02 m label point (z = 0.50): 'nearest' labels bin 0.02, whose decoded fingertips
    (0.523) are 3 mm deeper than the grasp's; 'floor' labels 0.01 (0.513). A seed at z = 0.515 lies less than
    the first bin above the fingertips: 'nearest' labels it (tips at 0.525), 'floor' leaves it unlabelled; one at
    z = 0.5105 is within the rule's 1 mm slack and keeps the first bin. The grasp is the store's second one."""
    cfg = replace(TINY, num_view=300, label_radius=0.01)
    assert cfg.hmax == (0.01, 0.02, 0.03, 0.04)
    far = _box_grasp("y", (0.3, 0.3), top=0.5, into=0.02)  # grasp 0, away from the seeds: the tested one is grasp 1
    pose = _box_grasp("x", (0.0, 0.0), top=0.5, into=0.02)
    grasps = {"cam_from_grasp": torch.from_numpy(np.stack([far, pose])).float()[None],
              "contact_width": torch.tensor([[0.05, 0.04]]), "col_label": torch.zeros(1, 2, dtype=torch.int8)}
    # the third seed: 9.5 mm above the tips, within the rule's 1 mm slack of the first bin
    seeds = torch.tensor([[[0.0, 0.0, 0.503], [0.0, 0.002, 0.515], [0.0, 0.0, 0.5105]]])
    inst, mask = torch.ones(1, 3, dtype=torch.long), torch.ones(1, 2, dtype=torch.bool)
    near = graspnet_labels(cfg, seeds, inst, grasps, mask)
    floor = graspnet_labels(replace(cfg, label_depth="floor"), seeds, inst, grasps, mask)
    assert near["labelled"][0].tolist() == [True, True, True] and near["depth"][0].tolist() == [1, 0, 0]
    assert floor["labelled"][0].tolist() == [True, False, True] and floor["depth"][0, [0, 2]].tolist() == [0, 0]
    np.testing.assert_allclose(floor["width"][0, [0, 2]].numpy(), [0.04, 0.04])  # grasp 1's labels, not grasp 0's
    for lab, tips in ((near, [0.523, 0.525]), (floor, [0.513])):
        got = [float(seeds[0, k, 2]) + cfg.hmax[int(lab["depth"][0, k])] for k in range(len(tips))]
        np.testing.assert_allclose(got, tips, atol=1e-6)
    assert floor["view"][0, 0] == near["view"][0, 0] and floor["angle"][0, 0] == near["angle"][0, 0]
