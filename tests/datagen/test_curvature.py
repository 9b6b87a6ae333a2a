"""Curvature measure (thesis eq. 4.22-4.24): analytic shapes, hand-built fans, the edge filter, colours."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from grasplab_datagen.curvature.measure import (
    curvature_colours,
    decimate,
    mean_curvature_measure,
    signed_dihedral,
)


def test_unmodified_measure_on_a_sphere_is_mean_curvature_times_area():
    R, r = 0.05, 0.01
    errors = []
    for sub, tol in ((3, 0.07), (4, 0.05), (5, 0.02)):  # the tolerance tightens as the mesh is refined
        m = trimesh.creation.icosphere(subdivisions=sub, radius=R)
        h = mean_curvature_measure(m.vertices, m.faces, r, modified=False)
        # eq. 4.22 integrates k1 + k2 = 2 / R over the cap of area ~ pi r^2 (half of it is trimesh's measure)
        np.testing.assert_allclose(h / 2, np.pi * r * r / R, rtol=tol)
        errors.append(np.abs(h / 2 / (np.pi * r * r / R) - 1).mean())
    assert errors[0] > errors[1] > errors[2]


def test_unmodified_measure_is_twice_trimesh_s():
    pytest.importorskip("rtree")
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    ours = mean_curvature_measure(m.vertices, m.faces, 0.01, modified=False)
    ref = trimesh.curvature.discrete_mean_curvature_measure(m, m.vertices, 0.01)
    np.testing.assert_allclose(ours, 2 * ref, rtol=1e-9, atol=1e-12)


def test_modified_measure_is_positive_on_a_sphere_and_zero_on_a_plane():
    m = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    assert (mean_curvature_measure(m.vertices, m.faces, 0.01) > 0).all()
    plane = trimesh.creation.box([0.2, 0.2, 0.01])
    plane = plane.subdivide().subdivide()
    h = mean_curvature_measure(plane.vertices, plane.faces, 0.01)
    inner = (np.abs(plane.vertices[:, :2]) < 0.09).all(1) & (plane.vertices[:, 2] > 0)
    np.testing.assert_allclose(h[inner], 0.0, atol=1e-12)


def test_modified_measure_on_a_hand_built_fan():
    # a vertex at the apex of a 6-sided pyramid (closed with a base): the fan's dihedral angles are known
    n, height, rad = 6, 0.004, 0.02
    ring = np.array([[rad * np.cos(a), rad * np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, n, endpoint=False)])
    v = np.vstack([[0, 0, height], ring, [0, 0, 0]])
    faces = [[0, 1 + i, 1 + (i + 1) % n] for i in range(n)] + [[n + 1, 1 + (i + 1) % n, 1 + i] for i in range(n)]
    faces = np.array(faces)
    h = mean_curvature_measure(v, faces, radius=0.01)
    # independently: each apex edge is shared by two side faces; beta = angle between their normals (convex)
    expect = 0.0
    for i in range(n):
        a, b, c = v[0], v[1 + i], v[1 + (i + 1) % n]
        d = v[1 + (i - 1) % n]
        n1 = np.cross(b - a, c - a)
        n2 = np.cross(d - a, b - a)
        beta = np.arccos(np.dot(n1, n2) / np.linalg.norm(n1) / np.linalg.norm(n2))
        expect += min(np.linalg.norm(b - a), 0.01) * beta
    assert h[0] == pytest.approx(expect, rel=1e-9)


def test_cube_edges_are_green_and_a_notch_is_red():
    cube = trimesh.creation.box([0.04, 0.04, 0.04])
    c = curvature_colours(mean_curvature_measure(cube.vertices, cube.faces, 0.01))
    assert (c[:, 1] > 0.3).all() and (c[:, 0] == 0).all()  # every cube vertex sits on convex edges
    # an L-shaped block (a box with a notch cut out): the notch's inner edge is concave
    a = trimesh.creation.box([0.04, 0.04, 0.02])
    b = trimesh.creation.box([0.02, 0.04, 0.02])
    b.apply_translation([0.01, 0, 0.02])
    import manifold3d  # noqa: F401 - the boolean engine trimesh uses here

    ell = trimesh.boolean.union([a, b], engine="manifold").subdivide().subdivide()
    h = mean_curvature_measure(ell.vertices, ell.faces, 0.01)
    # vertices inside the notch's edge (its ends are corners, where convex edges dominate)
    inner = np.isclose(ell.vertices[:, 0], 0.0) & np.isclose(ell.vertices[:, 2], 0.01) & (np.abs(ell.vertices[:, 1]) < 0.015)
    assert inner.any() and (h[inner] < 0).all()
    assert (curvature_colours(h)[inner, 0] > 0).all()


def test_edge_filter_removes_the_thin_plate_artefact():
    # a 2 mm slab: with r = 1 cm the unmodified ball reaches the far face's edges; the modified one does not
    slab = trimesh.creation.box([0.1, 0.1, 0.002]).subdivide().subdivide()
    centre_top = np.flatnonzero((np.abs(slab.vertices[:, :2]) < 0.03).all(1) & (slab.vertices[:, 2] > 0))
    unmod = mean_curvature_measure(slab.vertices, slab.faces, 0.01, modified=False)
    mod = mean_curvature_measure(slab.vertices, slab.faces, 0.01, modified=True)
    np.testing.assert_allclose(mod[centre_top], 0.0, atol=1e-12)
    near_rim = np.flatnonzero((np.abs(slab.vertices[:, 0]) > 0.045) & (np.abs(slab.vertices[:, 1]) < 0.03)
                              & (slab.vertices[:, 2] > 0))
    assert (np.abs(unmod[near_rim]) > 0).all() and np.isfinite(mod).all()


def test_colours_normalise_each_sign_separately():
    c = curvature_colours(np.array([-0.2, -0.05, 0.0, 0.05, 0.1, 0.3]), bound=0.1)
    np.testing.assert_allclose(c[:, 0], [1.0, 0.5, 0, 0, 0, 0])
    np.testing.assert_allclose(c[:, 1], [0, 0, 0, 0.5, 1.0, 1.0])


def test_decimation_reaches_the_target_and_reports_its_error():
    m = trimesh.creation.icosphere(subdivisions=5, radius=0.05)  # 10242 vertices
    v, f, d = decimate(m.vertices, m.faces, 1000)
    assert 800 <= len(v) <= 1200 and 0 < d < 0.002
    assert signed_dihedral(v, f)[1].min() > -0.5  # still a convex-ish sphere


def test_graspnet_crv_images_in_the_published_layout(tmp_path):
    from click.testing import CliRunner
    from grasplab_datagen.cli import cli
    from PIL import Image

    root = tmp_path / "gn"
    d = root / "scenes" / "scene_0160" / "realsense" / "annotations"
    d.mkdir(parents=True)
    (root / "models" / "000").mkdir(parents=True)
    trimesh.creation.box([0.1, 0.1, 0.1]).export(root / "models" / "000" / "textured.obj")
    # the cube 0.5 m in front of the camera (camera frame: z forward), unrotated
    (d / "0000.xml").write_text("<scene><obj><obj_id>0</obj_id><obj_name>cube</obj_name><obj_path>x</obj_path>"
                                "<pos_in_world>0 0 0.5</pos_in_world><ori_in_world>1 0 0 0</ori_in_world></obj></scene>")
    r = CliRunner().invoke(cli, ["curvature", str(root), "--graspnet", "--scene", "160"])
    assert r.exit_code == 0, r.output
    img = np.asarray(Image.open(d.parent / "crv" / "0000.png"))
    assert img.shape == (720, 1280, 3)
    centre = img[340:360, 640:660]
    assert (centre[..., 1] > 0).all() and (centre[..., 0] == 0).all()  # a cube is convex: green, no red
    assert (img[:50, :50] == 0).all()  # nothing hit: black
    again = CliRunner().invoke(cli, ["curvature", str(root), "--graspnet", "--scene", "160"])
    assert "wrote 0 curvature images" in again.output  # resumable: finished frames are skipped
