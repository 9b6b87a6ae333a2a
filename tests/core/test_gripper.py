import numpy as np
import pytest
from grasplab_core import gripper as G
from grasplab_core.grasps import (
    contact_from_pose,
    gram_schmidt,
    graspnet_to_pose,
    invert_transform,
    pose_from_contact,
    pose_to_graspnet,
    transform_points,
)
from grasplab_core.sampling import farthest_point_sampling, random_rotations


def test_fork_geometry():
    v, f = G.fork_mesh_arrays()
    assert v.shape == (32, 3) and f.shape == (48, 3)
    boxes = G.fork_boxes()
    # inner faces of the two fingers are exactly the 0.1 m opening apart
    assert boxes[0, 0, 0] - boxes[1, 1, 0] == pytest.approx(G.FORK_OPENING)
    assert boxes[0, 1, 2] == pytest.approx(G.TIP_DEPTH)
    # the mesh is the four boxes: its volume is theirs, its bounds are theirs
    mesh = G.fork_mesh()
    assert mesh.volume == pytest.approx(np.prod(boxes[:, 1] - boxes[:, 0], axis=1).sum(), rel=1e-9)
    np.testing.assert_allclose(mesh.bounds, [boxes[:, 0].min(0), boxes[:, 1].max(0)], atol=1e-12)


def test_control_points_lie_on_the_finger_lines():
    cp = G.CONTROL_POINTS
    assert cp.shape == (5, 3)
    pads = G.finger_pad_centres(2 * 0.052687)
    # the pad centres lie on the segment between each finger's base and tip control points
    for side, (base, tip) in enumerate([(1, 3), (2, 4)]):
        d = cp[tip] - cp[base]
        t = np.dot(pads[side] - cp[base], d) / np.dot(d, d)
        assert 0 < t < 1.01
        assert np.linalg.norm(cp[base] + t * d - pads[side]) < 1e-3
    np.testing.assert_allclose(G.CONTROL_POINTS_SYMMETRIC[1], cp[2])


def test_real_panda_mesh_opening():
    for opening in (0.08, 0.04):
        hand, left, right = G.collision_parts(opening)
        # fingers' inner faces at +-opening/2 along the closing axis x, tips at TIP_DEPTH
        assert left.bounds[0, 0] == pytest.approx(opening / 2, abs=5e-4)
        assert right.bounds[1, 0] == pytest.approx(-opening / 2, abs=5e-4)
        assert left.bounds[1, 2] == pytest.approx(G.TIP_DEPTH, abs=2e-3)
        assert hand.bounds[1, 2] < G.FINGER_BASE_DEPTH + 0.01
    with pytest.raises(Exception, match="outside"):
        G.collision_mesh(0.2)


def test_real_panda_mesh_sits_on_acronyms_collision_mesh():
    # ACRONYM's franka_gripper_collision_mesh.stl (NVlabs/acronym, commit d02f58f) is the same Franka
    # collision mesh in the same frame; its bounds and centre of volume, read off that file, are
    # asymmetric in x (the hand is longer on one side), so a hand turned 180 degrees fails here.
    m = G.collision_mesh(G.MAX_OPENING)
    np.testing.assert_allclose(m.bounds, [[-0.100426, -0.031636, -0.025925], [0.103990, 0.031616, 0.112249]],
                               atol=2e-6)
    np.testing.assert_allclose(m.center_mass, [5.7954e-04, -2.6051e-06, 2.73306e-02], atol=5e-7)
    hand, left, right = G.collision_parts(G.MAX_OPENING)
    assert left.bounds[0, 0] == pytest.approx(0.0398674, abs=1e-6)  # the left finger is the +x one
    assert right.bounds[1, 0] == pytest.approx(-0.0398674, abs=1e-6)


def test_the_panda_meshes_are_core_package_data_equal_to_pybullet_data_s_with_their_licence():
    import hashlib
    import importlib.util
    import re
    from pathlib import Path

    import grasplab_core

    d = G.panda_mesh_dir()
    assert d.is_relative_to(Path(grasplab_core.__file__).parent)  # in core itself, not in another wheel
    notice = (d / "NOTICE.md").read_text()
    recorded = dict(re.findall(r"\| `(\w+\.obj)` \| `([0-9a-f]{64})` \|", notice))
    assert set(recorded) == {"hand.obj", "finger.obj"}
    for name, digest in recorded.items():
        assert hashlib.sha256((d / name).read_bytes()).hexdigest() == digest, name
    licence = (d / "LICENSE.txt").read_text()
    assert "Apache License" in licence and "Version 2.0" in licence
    spec = importlib.util.find_spec("pybullet_data")  # where pybullet is installed too: the same bytes
    if spec is not None:
        theirs = Path(next(iter(spec.submodule_search_locations))) / "franka_panda"
        for name in recorded:
            assert (d / name).read_bytes() == (theirs / "meshes" / "collision" / name).read_bytes(), name
        assert licence == (theirs / "LICENSE.txt").read_text()


def test_gripper_points_cover_the_fork():
    pts = G.gripper_points(2000, seed=1)
    assert pts.shape == (2000, 3)
    lo, hi = G.fork_boxes().min(axis=(0, 1)), G.fork_boxes().max(axis=(0, 1))
    assert np.all(pts >= lo - 1e-6) and np.all(pts <= hi + 1e-6)
    # both fingers and the stem get points
    assert (pts[:, 0] > G.FORK_OPENING / 2).sum() > 300
    assert (pts[:, 0] < -G.FORK_OPENING / 2).sum() > 300
    assert (pts[:, 2] < 0.03).sum() > 50
    np.testing.assert_array_equal(pts, G.gripper_points(2000, seed=1))


def test_fps_against_brute_force(rng):
    pts = rng.normal(size=(300, 3))
    idx = farthest_point_sampling(pts, 20, start=0)
    chosen = [0]
    for _ in range(19):
        d = np.min(np.linalg.norm(pts[:, None] - pts[chosen][None], axis=2), axis=1)
        chosen.append(int(np.argmax(d)))
    assert idx.tolist() == chosen


def test_contact_pose_roundtrip_and_eq_4_7(rng):
    n = 50
    a, b = gram_schmidt(rng.normal(size=(n, 3)), rng.normal(size=(n, 3)))
    assert np.allclose(np.sum(a * b, -1), 0, atol=1e-12)
    c = rng.normal(size=(n, 3))
    w = rng.uniform(0, 0.08, n)
    pose = pose_from_contact(c, a, b, w)
    rot = pose[:, :3, :3]
    np.testing.assert_allclose(rot @ np.swapaxes(rot, 1, 2), np.tile(np.eye(3), (n, 1, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0)
    # eq. 4.7: the pads are at c and c + w b; the base lies d behind the pad line
    pads = transform_points(pose, G.finger_pad_centres(w))
    np.testing.assert_allclose(pads[:, 1], c, atol=1e-12)
    np.testing.assert_allclose(pads[:, 0], c + w[:, None] * b, atol=1e-12)
    c2, a2, b2 = contact_from_pose(pose, w)
    np.testing.assert_allclose(c2, c, atol=1e-12)
    np.testing.assert_allclose(a2, a, atol=1e-12)
    np.testing.assert_allclose(b2, b, atol=1e-12)


def test_graspnet_rows_roundtrip(rng):
    n = 20
    pose = np.tile(np.eye(4), (n, 1, 1))
    pose[:, :3, :3] = random_rotations(n, np.pi, rng)
    pose[:, :3, 3] = rng.normal(size=(n, 3))
    w = rng.uniform(0.01, 0.08, n)
    rows = pose_to_graspnet(pose, w, score=np.linspace(0, 1, n), object_id=3, depth=0.03)
    assert rows.shape == (n, 17)
    rot = rows[:, 4:13].reshape(n, 3, 3)
    # GraspNet: column 0 approach = Panda z, column 1 closing = Panda x
    np.testing.assert_allclose(rot[:, :, 0], pose[:, :3, 2])
    np.testing.assert_allclose(rot[:, :, 1], pose[:, :3, 0])
    np.testing.assert_allclose(np.linalg.det(rot), 1.0)
    # fingertips: GraspNet puts them `depth` beyond its translation; the Panda at TIP_DEPTH
    tips_gn = rows[:, 13:16] + rows[:, 3:4] * rot[:, :, 0]
    tips_panda = pose[:, :3, 3] + G.TIP_DEPTH * pose[:, :3, 2]
    np.testing.assert_allclose(tips_gn, tips_panda, atol=1e-12)
    back, w2, s2 = graspnet_to_pose(rows)
    np.testing.assert_allclose(back, pose, atol=1e-12)
    np.testing.assert_allclose(w2, w)
    assert rows[0, 16] == 3
    with pytest.raises(ValueError, match=r"\(n, 17\)"):
        graspnet_to_pose(rows[:, :16])


def test_invert_transform(rng):
    t = np.eye(4)
    t[:3, :3] = random_rotations(1, np.pi, rng)[0]
    t[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(invert_transform(t) @ t, np.eye(4), atol=1e-12)
