"""The pose diagnosis of the learning reports (benchmarks/learning_eval.py): hand-built grasps with known answers."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from grasplab_core.gripper import CONTROL_POINTS
from grasplab_evaluation.geometry import PART_MINUS_Y, PART_PALM, PART_PLUS_Y

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import learning_eval as LE  # noqa: E402


def pose(rot_deg_about_x=0.0, t=(0.0, 0.0, 0.5), yaw_deg=0.0):
    """A camera-frame grasp: approach +z (away from the camera), turned about x, then about its approach."""
    a, y = np.radians(rot_deg_about_x), np.radians(yaw_deg)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    p = np.eye(4)
    p[:3, :3] = rx @ rz
    p[:3, 3] = t
    return p


def test_adds_is_zero_for_the_grasp_and_its_finger_swapped_twin_and_grows_with_the_offset():
    gt = np.stack([pose()])
    shifted = pose(t=(0.01, 0.0, 0.5))
    adds, ang = LE.nearest_positive(np.stack([pose(), pose(yaw_deg=180.0), shifted]), gt)
    np.testing.assert_allclose(adds, [0.0, 0.0, np.sqrt(5) * 0.01], atol=1e-9)  # 5 points, each 1 cm off
    np.testing.assert_allclose(ang, [0.0, 0.0, 0.0], atol=1e-6)


def test_the_approach_angle_is_that_of_the_nearest_ground_truth_grasp():
    gt = np.stack([pose(), pose(rot_deg_about_x=90.0, t=(0.3, 0.0, 0.5))])
    tilted = pose(rot_deg_about_x=30.0)  # nearest to the first ground-truth grasp
    adds, ang = LE.nearest_positive(tilted[None], gt)
    np.testing.assert_allclose(ang, [30.0], atol=1e-6)
    cp = CONTROL_POINTS @ tilted[:3, :3].T + tilted[:3, 3] - (CONTROL_POINTS + gt[0, :3, 3])
    np.testing.assert_allclose(adds, [np.linalg.norm(cp)], rtol=1e-9)


def test_pose_diagnosis_counts_from_above_and_the_colliding_parts():
    world_from_cam = np.eye(4)
    world_from_cam[:3, :3] = np.diag([1.0, -1.0, -1.0])  # the camera looks straight down: its +z is the world's -z
    poses = np.stack([pose(), pose(rot_deg_about_x=30.0), pose(rot_deg_about_x=90.0), pose(rot_deg_about_x=60.0)])
    colliding = np.array([True, True, True, False])
    parts = np.array([PART_PLUS_Y, PART_PLUS_Y | PART_MINUS_Y, PART_MINUS_Y | PART_PALM, 0], np.uint8)
    d = LE.pose_diagnosis([poses], [poses[:1]], [world_from_cam], [colliding], [parts],
                          [np.array([0.0, 0.004, 0.02, 0.1])], [0.2])
    assert d["evaluated_grasps"] == 4 and d["colliding"] == 3
    # approaches 0, 30, 90 and 60 degrees from the world's -z: two within 45
    assert d["from_above_share (approach within 45 deg of world -z)"] == 0.5
    assert d["colliding_share_from_above"] == 1.0 and d["colliding_share_otherwise"] == 0.5
    assert d["of_colliding_one_finger_only"] == 2 / 3
    assert d["of_colliding_one_finger_only_without_palm"] == 1 / 3
    assert d["of_colliding_both_fingers"] == 1 / 3
    assert d["of_colliding_plus_y_finger_only"] == 1 / 3  # the first grasp: +y alone
    assert d["of_colliding_minus_y_finger_only"] == 0.0  # the third: -y with the palm, not alone
    assert d["of_colliding_palm"] == 1 / 3
    assert d["share_contact_within_0.005_m (the mapping radius)"] == 0.5
    np.testing.assert_allclose(d["chance_share_of_object_points_within_0.005_m"], 0.2)
    assert d["share_adds_below_0.02_m"] == 0.25  # only the ground-truth grasp itself
    np.testing.assert_allclose(d["approach_deg_to_nearest_positive_median"], 45.0, atol=1e-6)  # of 0, 30, 60, 90


def test_outcomes_put_each_evaluated_grasp_in_exactly_one_class():
    # six grasps: a success, free but no force closure, empty, palm (+ a finger), both fingers, one finger
    colliding = np.array([False, False, False, True, True, True])
    empty = np.array([False, False, True, True, False, False])
    success = np.array([True, False, False, False, False, False])
    parts = np.array([0, 0, 0, PART_PALM | PART_PLUS_Y, PART_PLUS_Y | PART_MINUS_Y, PART_MINUS_Y], np.uint8)
    o = LE.outcomes(colliding, empty, success, parts)
    assert list(o) == list(LE.OUTCOMES)
    assert all(v == 1 / 6 for v in o.values())
