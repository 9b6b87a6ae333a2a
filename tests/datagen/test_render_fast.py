"""The analytic support in rendering gives the triangle cast's images: the same segmentation and
hit or miss at every pixel, depth within float rounding.

The reference is the previous renderer: one Open3D cast of every mesh (support included) at
every pixel of the image.
"""

from __future__ import annotations

import numpy as np
import trimesh
from grasplab_core.cameras import Intrinsics
from grasplab_datagen.render.cameras import sample_camera_poses
from grasplab_datagen.render.raycast import NO_HIT, SceneRaycaster, _as_box

K = Intrinsics(640, 480, 616.0, 616.0, 319.5, 239.5)


def _scene(rng: np.random.Generator):
    """A tilted support slab and objects resting on it, touching it and each other."""
    slab = trimesh.creation.box([0.6, 0.5, 0.04])
    tilt = trimesh.transformations.rotation_matrix(0.05, [1.0, 0.3, 0.0])
    slab.apply_translation([0, 0, -0.02])
    slab.apply_transform(tilt)
    meshes = [(slab.vertices, slab.faces, 0)]
    for k in range(6):
        m = trimesh.creation.icosphere(2, 0.04) if k % 2 else trimesh.creation.box(rng.uniform(0.03, 0.1, 3))
        m.apply_translation([*rng.uniform(-0.2, 0.2, 2), 0.04 if k % 2 else m.extents[2] / 2])
        m.apply_transform(tilt)
        meshes.append((m.vertices, m.faces, k + 1))
    return meshes


def test_a_box_mesh_is_recognised_and_other_meshes_are_not(rng):
    box = trimesh.creation.box([0.3, 0.2, 0.1])
    box.apply_transform(trimesh.transformations.random_rotation_matrix(rng.uniform(size=3)))
    centre, rot, half, _ = _as_box(box.vertices, box.faces)
    np.testing.assert_allclose(half, [0.15, 0.1, 0.05])
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    ball = trimesh.creation.icosphere(1, 0.1)
    assert _as_box(ball.vertices, ball.faces) is None
    squashed = box.vertices.copy()
    squashed[0] += 0.01  # eight corners, but not a box
    assert _as_box(squashed, box.faces) is None


def test_analytic_support_renders_what_the_triangle_cast_renders(rng):
    meshes = _scene(rng)
    fast, full = SceneRaycaster(meshes), SceneRaycaster(meshes)
    assert fast._box is not None
    full._box = None  # the previous renderer: every mesh cast at every pixel
    full.image_window = lambda K, pose, corners=None: (slice(0, K.height), slice(0, K.width))
    poses = sample_camera_poses(10, rng, (0.5, 1.3), (10.0, 90.0), (0.0, 360.0))
    edge_views = 0
    for pose in poses:
        d, s = fast.render(K, pose)
        d_ref, s_ref = full.render(K, pose)
        np.testing.assert_array_equal(s, s_ref)
        np.testing.assert_array_equal(d > 0, d_ref > 0)
        np.testing.assert_allclose(d, d_ref, rtol=0, atol=1e-5)
        edge_views += bool(((s_ref == 0) & (np.roll(s_ref, 1, 1) == NO_HIT)).any())
    assert edge_views >= 3  # the support's edge is in view: the close calls are exercised


def test_object_pixels_hold_every_pixel_that_sees_an_object_and_at_most_a_quarter_more(rng):
    """The mask holds every pixel where the full cast sees an object, lies inside the objects' box
    windows, and (the objects being convex, spheres and boxes, so their silhouettes are convex)
    holds at most 1.25x the pixels that see an object over 8 views: the 1.5 px margin and the
    16-sided polygon's excess over the silhouette (1.15x here; the projections of each object's
    two boxes, the renderer's mask before, hold 1.32x)."""
    meshes = _scene(rng)
    fast, full = SceneRaycaster(meshes), SceneRaycaster(meshes)
    full._box = None
    full.image_window = lambda K, pose, corners=None: (slice(0, K.height), slice(0, K.width))
    poses = sample_camera_poses(8, rng, (0.5, 1.3), (10.0, 90.0), (0.0, 360.0))
    masked = seen = 0
    for pose in poses:
        _, s_ref = full.render(K, pose)
        mask = fast.object_pixels(K, pose, np.zeros((K.height, K.width), bool))
        assert mask[s_ref > 0].all()  # an object seen anywhere is inside the mask
        windows = np.zeros_like(mask)
        for c in fast._obj_corners.reshape(-1, 8, 3):
            rows, cols = fast.image_window(K, pose, c)
            windows[rows, cols] = True
        assert not (mask & ~windows).any()
        masked, seen = masked + int(mask.sum()), seen + int((s_ref > 0).sum())
    assert seen > 0 and masked <= 1.25 * seen


def test_object_pixels_fall_back_to_the_window_for_a_mesh_behind_the_camera():
    """A mesh with a vertex behind the camera cannot be projected: its whole box window is cast."""
    slab = trimesh.creation.box([2.0, 2.0, 0.04])
    slab.apply_translation([0, 0, -0.02])
    pole = trimesh.creation.box([0.02, 0.02, 3.0])  # from the support up past the camera
    pole.apply_translation([0.0, 0.3, 1.5])
    rc = SceneRaycaster([(slab.vertices, slab.faces, 0), (pole.vertices, pole.faces, 1)])
    from grasplab_datagen.render.cameras import look_at

    pose = look_at(np.array([[0.0, 0.0, 1.0]]), np.zeros(3))[0]
    mask = rc.object_pixels(K, pose, np.zeros((K.height, K.width), bool))
    assert mask.all()  # a box corner behind the camera: its window is the whole image
    d, s = rc.render(K, pose)
    rc_ref = SceneRaycaster([(slab.vertices, slab.faces, 0), (pole.vertices, pole.faces, 1)])
    rc_ref._box = None
    d_ref, s_ref = rc_ref.render(K, pose)
    np.testing.assert_array_equal(s, s_ref)
    assert (s == 1).any()


def _grown_box_hits(m: np.ndarray, o: np.ndarray, half: np.ndarray, margin: float) -> np.ndarray:
    """(H, W) bool: the pixels whose ray (camera frame ``(x, y, 1)``) hits the box grown by
    ``margin``, by the slab method in numpy over every pixel (the reference)."""
    u, v = np.meshgrid(np.arange(K.width, dtype=np.float64), np.arange(K.height, dtype=np.float64))
    d = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1) @ m.T  # box frame
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (-half - margin - o) / d, (half + margin - o) / d
    lo, hi = np.nanmax(np.minimum(t0, t1), -1), np.nanmin(np.maximum(t0, t1), -1)
    return (hi >= lo) & (lo > 0)


def test_the_support_kernel_visits_every_pixel_that_can_see_the_grown_box_and_few_others(rng):
    """``_box_row_spans``: every pixel whose ray hits the support grown by the edge margin (10x
    the renderer's, so the test has room) lies inside its row's span, on views from the renderer's
    range and on a camera 1 cm above the slab (corners behind it: every pixel is visited); over
    the 8 far views the spans hold at most 1.2x the grown box's pixels, so the pixels that cannot
    see the box are skipped; and a margin that would grow the box's projection by about 4 px, more
    than the spans' 1.5, sends every row to all its columns."""
    from grasplab_datagen.render._raycast_kernels import _box_row_spans
    from grasplab_datagen.render.cameras import look_at

    margin = 1e-4
    slab = _scene(rng)[0]
    centre, rot, half, _ = _as_box(slab[0], slab[1])
    poses = list(sample_camera_poses(8, rng, (0.5, 1.3), (10.0, 90.0), (0.0, 360.0)))
    poses.append(look_at(np.array([[0.0, 0.0, 0.01]]), np.array([0.3, 0.0, -0.05]))[0])  # corners behind it
    visited_far = hits_far = 0
    for n, pose in enumerate(poses):
        R, t = pose[:3, :3], pose[:3, 3]
        m, o = rot.T @ R, rot.T @ (t - centre)
        span = np.empty((K.height, 2), np.int64)
        _box_row_spans(float(K.fx), float(K.fy), float(K.cx), float(K.cy), m, o, half, margin, span, K.width)
        cols = np.arange(K.width)
        visited = (cols >= span[:, :1]) & (cols < span[:, 1:])
        hits = _grown_box_hits(m, o, half, margin)
        assert not (hits & ~visited).any()
        if n < len(poses) - 1:
            visited_far, hits_far = visited_far + int(visited.sum()), hits_far + int(hits.sum())
            # a margin that grows the box's projection by about 4 px, past the 1.5 px the spans add:
            # the bound on that growth must send the kernel to every column
            wide = 4e-3 * float(np.linalg.norm(t - centre))
            _box_row_spans(float(K.fx), float(K.fy), float(K.cx), float(K.cy), m, o, half, wide, span, K.width)
            assert (span[:, 0] == 0).all() and (span[:, 1] == K.width).all()
        else:
            assert visited.all()
    assert hits_far > 0 and visited_far <= 1.2 * hits_far
