"""GraspNet-1Billion AP: hand-built cases with known answers, the arithmetic, and both input layouts."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from grasplab_core.sampling import voxel_downsample
from grasplab_evaluation.ap import Frame, FrameObject, eval_frame, precision_at_k
from grasplab_evaluation.geometry import (
    PART_MINUS_Y,
    PART_PALM,
    PART_PLUS_Y,
    ForceClosure,
    collision_and_empty,
    grasp_nms,
    min_friction,
    table_points,
)
from grasplab_evaluation.protocol import Protocol
from grasplab_evaluation.sources import GraspNetSource, load_rows

P = Protocol()
BOX = trimesh.creation.box([0.04, 0.04, 0.04])  # centred at the origin


def row(t, approach, width_axis, width=0.06, depth=0.03, score=1.0):
    """A GraspNet row: R columns = approach, width axis, height = approach x width."""
    a = np.asarray(approach, float) / np.linalg.norm(approach)
    b = np.asarray(width_axis, float) / np.linalg.norm(width_axis)
    r = np.stack([a, b, np.cross(a, b)], axis=1)
    out = np.zeros(17)
    out[0], out[1], out[2], out[3] = score, width, 0.02, depth
    out[4:13] = r.reshape(-1)
    out[13:16] = t
    out[16] = -1
    return out


def top_grasp(z_point=0.02, width=0.06, score=1.0, yaw=0.0):
    """Approach straight down onto the box, closing along x rotated by ``yaw``."""
    return row([0, 0, z_point], [0, 0, -1], [np.cos(yaw), np.sin(yaw), 0], width=width, score=score)


def box_frame(table_z=-0.02):
    """The box resting on a table whose top is at z = table_z (camera frame = box frame here)."""
    pts = voxel_downsample(trimesh.sample.sample_surface_even(BOX, 4000, seed=0)[0], P.model_voxel)
    table = table_points(1.0, 1.0, P.table_thickness, P.table_grid) + [0, 0, table_z]
    return Frame("f", [FrameObject("box", pts, np.eye(4), ForceClosure(BOX.vertices, BOX.faces))], table)


def test_antipodal_grasp_on_a_box_passes_at_every_mu():
    fc = ForceClosure(BOX.vertices, BOX.faces)
    a1, a2, found = fc.contact_alphas(np.stack([top_grasp()]), np.eye(4))
    assert found[0] and a1[0] < 1e-6 and a2[0] < 1e-6
    assert min_friction(a1, a2, found, P.frictions)[0] == 0.2


@pytest.mark.parametrize(("yaw_deg", "expected"), [(44.0, 1.0), (46.0, 1.2), (50.0, 1.2), (52.0, -1.0), (20.0, 0.4)])
def test_contact_normals_at_an_angle_need_mu_of_at_least_its_tangent(yaw_deg, expected):
    # a long bar turned by yaw about the approach: the closing line meets its long faces at yaw degrees
    m = trimesh.creation.box([0.04, 0.2, 0.04])
    m.apply_transform(trimesh.transformations.rotation_matrix(np.radians(yaw_deg), [0, 0, 1]))
    fc = ForceClosure(m.vertices, m.faces)
    a1, a2, found = fc.contact_alphas(np.stack([top_grasp(width=0.09)]), np.eye(4))
    np.testing.assert_allclose(np.degrees([a1[0], a2[0]]), yaw_deg, atol=1e-3)
    assert min_friction(a1, a2, found, P.frictions)[0] == expected


def test_table_collision_and_empty_grasp():
    f = box_frame()
    scene = np.concatenate([f.objects[0].model_points, f.table])
    good = top_grasp(z_point=0.02)            # fingertips 1 cm above the table, box between the fingers
    through_table = top_grasp(z_point=0.0)    # fingertips 1 cm into the table
    in_the_air = top_grasp(z_point=0.25)
    through_box = top_grasp(z_point=0.02, width=0.02)  # fingers inside the box
    coll, empty = collision_and_empty(np.stack([good, through_table, in_the_air, through_box]), scene)
    assert coll.tolist() == [False, True, False, True]
    # fingers sunk into the box close on its hollow inside: model points lie on the surface, so it is empty too
    assert empty.tolist() == [False, False, True, True]


def test_collision_parts_name_the_finger_or_palm_that_holds_the_point():
    # top_grasp: approach -z, closing axis (the rows' y) +x, grasp point at z = 0.02, width 0.06
    g = top_grasp(z_point=0.02)
    y_finger = 0.03 + P.finger_width / 2                     # inside a finger, 1 cm deep along the approach
    palm_z = 0.02 + P.depth_base + P.finger_width / 2        # behind the grasp point by depth_base + fw / 2
    cases = {"+y finger": ([y_finger, 0, 0.01], PART_PLUS_Y), "-y finger": ([-y_finger, 0, 0.01], PART_MINUS_Y),
             "palm": ([0, 0, palm_z], PART_PALM), "between the fingers": ([0, 0, 0.01], 0),
             "beside the gripper": ([0, 0.05, 0.01], 0)}
    for name, (point, bits) in cases.items():
        coll, empty, part = collision_and_empty(g[None], np.asarray([point], float), P, parts=True)
        assert part.tolist() == [bits], name
        assert coll.tolist() == [bits != 0], name
        assert collision_and_empty(g[None], np.asarray([point], float), P)[0].tolist() == coll.tolist()
    # one scene holding the +y finger's point and the palm's: both bits
    both = np.asarray([cases["+y finger"][0], cases["palm"][0]], float)
    assert collision_and_empty(g[None], both, P, parts=True)[2].tolist() == [PART_PLUS_Y | PART_PALM]


def test_eval_frame_records_the_colliding_parts_of_exactly_the_colliding_evaluated_grasps():
    f = box_frame()
    good = top_grasp(z_point=0.02, score=0.9)
    through_box = top_grasp(z_point=0.02, width=0.02, score=0.8, yaw=np.radians(60))  # both fingers in the box's top
    d = eval_frame(np.stack([good, through_box]), f, P).details
    assert d["rank"].tolist() == [0, 1]
    assert d["collision"].tolist() == [False, True]
    assert d["collision_parts"].tolist() == [0, PART_PLUS_Y | PART_MINUS_Y]


def test_nms_merges_near_duplicates_and_keeps_the_flipped_twin():
    a = top_grasp(score=0.9)
    near = top_grasp(z_point=0.03, score=0.8, yaw=np.radians(10))      # 1 cm, 10 degrees away: merged
    turned = top_grasp(score=0.7, yaw=np.radians(40))                  # 40 degrees away: kept
    flipped = top_grasp(score=0.6, yaw=np.pi)                          # the 180-degree twin: kept
    far = top_grasp(score=0.95)
    far[13:16] = [0.1, 0, 0.02]                                        # 10 cm away: kept
    keep = grasp_nms(np.stack([a, near, turned, flipped, far]), P.nms_translation, P.nms_rotation)
    assert keep.tolist() == [4, 0, 2, 3]


def test_precision_arithmetic_on_a_hand_computed_example():
    p = precision_at_k(np.array([0.2, -1.0, 0.8]), P)
    k = np.arange(1, 51)
    mu = list(P.frictions)
    np.testing.assert_allclose(p[:, mu.index(0.2)], 1 / k)
    expected_08 = np.where(k >= 3, 2 / k, 1 / k)
    np.testing.assert_allclose(p[:, mu.index(0.8)], expected_08)
    np.testing.assert_allclose(p[:, mu.index(1.2)], expected_08)


def test_frame_protocol_cuts_and_scores():
    f = box_frame()
    rows = [top_grasp(score=1.0), top_grasp(z_point=0.0, score=0.99)]   # a good one and one into the table
    rows += [top_grasp(score=0.5 - 0.01 * i, yaw=np.radians(35 * (i + 1))) for i in range(3)]  # distinct rotations
    r = eval_frame(np.stack(rows), f)
    # the 1 cm-lower duplicate survives NMS only if 1 cm >= 3 cm: it does not, it is merged into the first
    assert r.counts["after_nms"] == 4 and r.counts["evaluated"] == 4
    assert r.scores[0] == 0.2
    assert r.precision[0].tolist() == [1.0] * 6  # the top grasp succeeds at every mu
    with_many = np.stack([top_grasp(score=1 - 0.001 * i, yaw=np.radians(31 * i)) for i in range(12)])
    assert eval_frame(with_many, f).counts["evaluated"] == P.per_object  # at most 10 per object
    assert eval_frame(np.zeros((0, 17)), f).precision.sum() == 0


def test_bad_prediction_files_score_zero_with_a_warning(tmp_path):
    (tmp_path / "a.npy").write_bytes(b"garbage")
    np.save(tmp_path / "b.npy", np.zeros((4, 3)))
    good = np.stack([top_grasp(), top_grasp(score=0.5)])
    good[1, 4] = np.nan
    np.save(tmp_path / "c.npy", good)
    squashed = np.stack([top_grasp()])
    squashed[0, 4:13] *= 2
    np.save(tmp_path / "d.npy", squashed)
    for name, msg in (("a.npy", "unreadable"), ("b.npy", "shape (4, 3)"), ("x.npy", "missing")):
        rows, _, warn = load_rows(tmp_path / name)
        assert len(rows) == 0 and msg in warn[0]
    rows, ids, warn = load_rows(tmp_path / "c.npy")
    assert len(rows) == 1 and ids.tolist() == [0] and "NaN" in warn[0] and "rows [1]" in warn[0]
    rows, _, warn = load_rows(tmp_path / "d.npy")
    assert len(rows) == 0 and "non-orthonormal" in warn[0]


# --- a GraspNet-1Billion root in its published layout ---------------------------------------------

def _quat(m):
    return trimesh.transformations.quaternion_from_matrix(m)  # w x y z


def make_graspnet_root(root, scene=160, frames=2):
    """One scene, one box model on the table, ``frames`` camera views; a dump with known answers."""
    d = root / "scenes" / f"scene_{scene:04d}" / "realsense"
    (d / "annotations").mkdir(parents=True)
    models = root / "models" / "000"
    models.mkdir(parents=True)
    BOX.export(models / "textured.obj")
    trimesh.PointCloud(trimesh.sample.sample_surface_even(BOX, 5000, seed=1)[0]).export(models / "nontextured.ply")
    table_from_obj = trimesh.transformations.translation_matrix([0.05, -0.02, 0.02])  # resting on the top
    cam_poses = []
    for a in range(frames):
        # camera i: 0.6 m above the table, looking down, rotated about the vertical by 20 degrees per frame
        table_from_cam = trimesh.transformations.rotation_matrix(np.radians(20 * a), [0, 0, 1]) @ \
            trimesh.transformations.translation_matrix([0, 0, 0.6]) @ np.diag([1.0, -1.0, -1.0, 1.0])
        if a == 0:
            table_from_cam0 = table_from_cam
        cam_poses.append(np.linalg.inv(table_from_cam0) @ table_from_cam)
        cam_from_obj = np.linalg.inv(table_from_cam) @ table_from_obj
        q = _quat(cam_from_obj)
        xml = (f"<scene><obj><obj_id>0</obj_id><obj_name>box</obj_name><obj_path>models/000</obj_path>"
               f"<pos_in_world>{' '.join(map(str, cam_from_obj[:3, 3]))}</pos_in_world>"
               f"<ori_in_world>{' '.join(map(str, q))}</ori_in_world></obj></scene>")
        (d / "annotations" / f"{a:04d}.xml").write_text(xml)
    np.save(d / "camera_poses.npy", np.array(cam_poses))
    np.save(d / "cam0_wrt_table.npy", table_from_cam0)
    dump = root / "dump" / f"scene_{scene:04d}" / "realsense"
    dump.mkdir(parents=True)
    # frame 0: one antipodal grasp (box frame) moved into the camera frame; frame 1: an empty file
    g = top_grasp(z_point=0.02)
    cam_from_obj = np.linalg.inv(table_from_cam0) @ table_from_obj
    r = g[4:13].reshape(3, 3)
    g[4:13] = (cam_from_obj[:3, :3] @ r).reshape(-1)
    g[13:16] = cam_from_obj[:3, :3] @ g[13:16] + cam_from_obj[:3, 3]
    np.save(dump / "0000.npy", g[None])
    np.save(dump / "0001.npy", np.zeros((0, 17)))
    return root


def test_graspnet_layout_end_to_end(tmp_path):
    from click.testing import CliRunner
    from grasplab_evaluation.cli import cli

    root = make_graspnet_root(tmp_path / "gn")
    with pytest.warns(UserWarning, match="29 scenes of the novel split are missing"):
        src = GraspNetSource(str(root), "realsense", "novel")
    assert src.keys() == ["0160/0000", "0160/0001"]
    frame = src.frame("0160/0001", P)
    # the object rests on the table in every frame: model points and table top meet in the camera frame
    lowest = frame.objects[0].model_points[:, 2].max()  # the camera looks down: the largest depth
    assert abs(np.abs(frame.table[:, 2]).min() - lowest) < 0.01  # the table's top is at the box's bottom
    out = tmp_path / "report"
    r = CliRunner().invoke(cli, ["ap", "--split", "novel", "--graspnet-root", str(root), "--predictions",
                                 str(root / "dump"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    rep = json.loads((out / "report.json").read_text())
    harmonic = sum(1 / k for k in range(1, 51)) / 50
    # frame 0: one success at every mu -> P(k) = 1/k; frame 1: empty -> 0
    assert rep["AP"] == pytest.approx(100 * harmonic / 2, abs=1e-6)
    assert rep["frames"] == 2 and rep["warning_count"] == 1 and "no grasps" in rep["warnings"][0]
    assert rep["protocol_digest"] == P.digest() and rep["deviations"]
    assert (out / "report.md").exists() and (out / "precision_at_k.png").read_bytes()[:4] == b"\x89PNG"


def test_embedded_dataset_oracle_beats_the_same_grasps_pushed_into_the_scene(built, tmp_path):
    from click.testing import CliRunner
    from grasplab_evaluation.cli import cli

    views = built("views_fork01_oracle")  # 2 FORK01 scenes, 1 view each (tests/datagen_fixtures.py)
    run = CliRunner()
    assert run.invoke(cli, ["oracle", "--data", str(views), "--out", str(tmp_path / "oracle")]).exit_code == 0
    r = run.invoke(cli, ["ap", "--split", "seen", "--data", str(views), "--predictions", str(tmp_path / "oracle"),
                         "--out", str(tmp_path / "rep")])
    assert r.exit_code == 0, r.output
    oracle_ap = json.loads((tmp_path / "rep" / "report.json").read_text())["AP"]
    # the same grasps pushed 3 cm along their approach (into the objects or the table) score lower
    pushed = tmp_path / "pushed"
    pushed.mkdir()
    for f in (tmp_path / "oracle").glob("*.npz"):
        z = dict(np.load(f))
        z["cam_from_grasp"][:, :3, 3] += 0.03 * z["cam_from_grasp"][:, :3, 2]
        np.savez(pushed / f.name, **z)
    r = run.invoke(cli, ["ap", "--split", "seen", "--data", str(views), "--predictions", str(pushed),
                         "--out", str(tmp_path / "rep2")])
    assert r.exit_code == 0, r.output + repr(r.exception)
    pushed_ap = json.loads((tmp_path / "rep2" / "report.json").read_text())["AP"]
    assert oracle_ap > 5 and pushed_ap < 0.5 * oracle_ap
    r = run.invoke(cli, ["ap", "--split", "novel", "--data", str(views), "--predictions", str(pushed), "--out",
                         str(tmp_path / "rep3")])
    assert r.exit_code != 0 and "holds 'seen' scenes" in r.output
