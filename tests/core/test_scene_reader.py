"""grasplab_core.scenes.SceneReader: scene k of a views -> scenes -> library tree as world-frame meshes."""

import shutil

import numpy as np
import pytest
from grasplab_core.errors import StoreError
from grasplab_core.scenes import SceneReader
from grasplab_core.store import validate_store
from grasplab_core.testing import BOX_HALF_EXTENTS, box_vertices, make_library, make_scene_tree

pytest.importorskip("trimesh")


def _rows(a):
    """Rows sorted lexicographically (a mesh loader may keep or reorder vertices)."""
    a = np.round(np.asarray(a, np.float64), 12)
    return a[np.lexsort(a.T[::-1])]


def test_world_meshes_are_the_recorded_poses_applied_to_the_library_meshes(tmp_path):
    tree = make_scene_tree(tmp_path / "t")
    r = SceneReader.of_views(tree["views"])
    assert len(r) == 2
    a = box_vertices(BOX_HALF_EXTENTS["box_a"])
    b = box_vertices(BOX_HALF_EXTENTS["box_b"])
    # scene 0: box_a turned +90 deg about z, (x, y, z) -> (-y, x, z), then at (0.1, 0, 0.04); box_b moved only
    want_a = np.stack([-a[:, 1] + 0.1, a[:, 0], a[:, 2] + 0.04], 1)
    want_b = b + [0.0, 0.1, 0.05]
    got = r.world_meshes(0)
    assert [n for n, _, _ in got] == ["box_a", "box_b"]
    np.testing.assert_allclose(_rows(got[0][1]), _rows(want_a), atol=1e-12)
    np.testing.assert_allclose(_rows(got[1][1]), _rows(want_b), atol=1e-12)
    # scene 1: box_b turned +90 deg about x, (x, y, z) -> (x, -z, y), at (-0.1, 0, 0.01)
    (name, v, f), = r.world_meshes(1)
    assert name == "box_b" and f.shape == (12, 3)
    np.testing.assert_allclose(_rows(v), _rows(np.stack([b[:, 0] - 0.1, -b[:, 2], b[:, 1] + 0.01], 1)), atol=1e-12)
    s = r.scene(0)
    np.testing.assert_allclose(s.support_extents, [0.5, 0.4, 0.02])
    assert s.world_from_support[2, 3] == pytest.approx(-0.01)
    assert s.objects[0].mesh == tree["library"].parent / "meshes" / "box_a.obj"


def test_a_tree_moved_as_a_whole_still_reads_from_its_new_place(tmp_path):
    make_scene_tree(tmp_path / "a")
    shutil.move(tmp_path / "a", tmp_path / "b")  # the absolute paths in the headers now lead nowhere
    assert not (tmp_path / "a").exists()
    r = SceneReader.of_views(tmp_path / "b" / "v.zarr")
    assert r.library.resolve() == (tmp_path / "b" / "lib").resolve()
    assert r.scene(0).objects[0].mesh.resolve() == (tmp_path / "b" / "lib" / "meshes" / "box_a.obj").resolve()
    assert len(r.world_meshes(0)) == 2
    assert validate_store(tmp_path / "b" / "v.zarr") == []


def test_views_copied_alone_find_their_scenes_where_they_were_built(tmp_path):
    tree = make_scene_tree(tmp_path / "a")
    shutil.copytree(tree["views"], tmp_path / "elsewhere" / "deeper" / "v.zarr")
    r = SceneReader.of_views(tmp_path / "elsewhere" / "deeper" / "v.zarr")
    assert r.path == str(tree["scenes"].resolve())


def test_a_rebuilt_library_is_refused_in_one_line(tmp_path):
    tree = make_scene_tree(tmp_path / "t")
    make_library(tmp_path / "t" / "lib", masses=(0.3, 0.2))  # same meshes, another object table
    with pytest.raises(StoreError, match=r"its library store .*library\.zarr changed since it was built") as e:
        SceneReader(tree["scenes"])
    assert "\n" not in str(e.value)
    with pytest.raises(StoreError, match="changed since"):
        SceneReader.of_views(tree["views"])
    assert any("library store" in p and "changed since" in p for p in validate_store(tree["views"]))


def test_a_mesh_edited_in_place_is_refused_and_the_others_still_read(tmp_path):
    tree = make_scene_tree(tmp_path / "t")
    r = SceneReader(tree["scenes"])
    mesh = tree["library"].parent / "meshes" / "box_a.obj"
    text = mesh.read_text()
    edited = text.replace("0.040000000000000001", "0.050000000000000003", 1)  # same size, other bytes
    assert edited != text and len(edited) == len(text)
    mesh.write_text(edited)
    with pytest.raises(StoreError, match=r"box_a\.obj: changed after the library .* was written") as e:
        r.scene(0)
    assert "\n" not in str(e.value)
    assert [o.name for o in r.scene(1).objects] == ["box_b"]
    mesh.unlink()
    with pytest.raises(StoreError, match=r"box_a\.obj is missing \(the store was written with it\)"):
        SceneReader(tree["scenes"]).scene(0)


def test_a_missing_library_names_both_places_it_was_looked_for(tmp_path):
    tree = make_scene_tree(tmp_path / "t")
    shutil.rmtree(tmp_path / "t" / "lib")
    with pytest.raises(StoreError, match=r"its library store .* cannot be opened .*; it was built from it") as e:
        SceneReader(tree["scenes"])
    assert "\n" not in str(e.value)


def test_scene_index_out_of_range(tmp_path):
    r = SceneReader(make_scene_tree(tmp_path / "t")["scenes"])
    with pytest.raises(IndexError, match="scene 2 out of range for the 2 scenes"):
        r.scene(2)


def test_data_digest_is_equal_for_the_same_arrays_under_other_headers_and_differs_for_other_data(tmp_path):
    from pathlib import Path

    from grasplab_core.integrity import build_manifest
    from grasplab_core.integrity import data_digest as digest_of
    from grasplab_core.store import data_digest, read_header

    a = make_scene_tree(tmp_path / "a")["scenes"]
    b = make_scene_tree(tmp_path / "b")["scenes"]  # the same arrays; the header names other absolute paths
    assert read_header(a)["content_digest"] != read_header(b)["content_digest"]
    assert data_digest(a) == data_digest(b)
    c = tmp_path / "c.zarr"
    shutil.copytree(a, c)
    chunk = next(p for p in sorted(c.rglob("*")) if p.is_file() and p.name != "zarr.json")
    chunk.write_bytes(chunk.read_bytes() + b"\0")  # one byte more in one array file: other data
    assert digest_of(build_manifest(c)) != data_digest(a)
    assert digest_of(build_manifest(Path(a))) == data_digest(a)  # the recorded manifest is the files' own
