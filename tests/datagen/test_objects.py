import json
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner
from grasplab_core.errors import InputError
from grasplab_core.store import open_store, validate_store
from grasplab_datagen.cli import cli
from grasplab_datagen.config import LibraryConfig
from grasplab_datagen.objects.library import build_library, library_summary, size_factor
from grasplab_datagen.objects.repair import RepairError, repair_mesh


def _touching_boxes() -> trimesh.Trimesh:
    """Three 2 cm boxes that touch face to face (10 um apart), as in pybullet's random objects."""
    parts = []
    for dx in (0.0, 0.02001, 0.04002):
        b = trimesh.creation.box([0.02, 0.02, 0.02])
        b.apply_translation([dx, 0, 0])
        parts.append(b)
    return trimesh.util.concatenate(parts)


def test_plain_union_leaves_touching_bodies_apart_but_repair_welds_them():
    import manifold3d as m3

    mesh = _touching_boxes()
    bodies = mesh.split(only_watertight=False)
    assert len(bodies) == 3
    plain = m3.Manifold.batch_boolean(
        [m3.Manifold(m3.Mesh(vert_properties=b.vertices.astype(np.float32), tri_verts=b.faces.astype(np.uint32)))
         for b in bodies], m3.OpType.Add)
    assert len(plain.decompose()) > 1  # the naive boolean union does not merge touching faces
    out, report = repair_mesh(mesh, dilation=5e-4)
    assert out.is_watertight
    assert len(out.split(only_watertight=False)) == 1
    assert report.n_bodies == 3 and report.welded
    # the weld costs at most the dilation on every side
    assert out.volume == pytest.approx(0.06 * 0.02 * 0.02, rel=0.2)
    np.testing.assert_allclose(out.extents, [0.061, 0.021, 0.021], atol=2e-4)


def test_bodies_with_a_gap_are_dropped_with_the_reason():
    a = trimesh.creation.box([0.02, 0.02, 0.02])
    b = trimesh.creation.box([0.02, 0.02, 0.02])
    b.apply_translation([0.03, 0, 0])  # 1 cm gap
    with pytest.raises(RepairError, match="2 separate pieces"):
        repair_mesh(trimesh.util.concatenate([a, b]))


def test_open_mesh_is_closed():
    box = trimesh.creation.box([0.03, 0.03, 0.03])
    box.update_faces(np.arange(len(box.faces)) != 0)  # knock out one triangle
    assert not box.is_watertight
    out, _ = repair_mesh(box)
    assert out.is_watertight
    assert out.volume == pytest.approx(0.03 ** 3, rel=0.05)


def test_degenerate_mesh_rejected():
    flat = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False)
    with pytest.raises(RepairError):
        repair_mesh(flat)


def test_size_factor_rules():
    cfg = LibraryConfig()
    assert size_factor(np.array([1.0, 1.0, 1.0]), cfg) == pytest.approx(0.07)  # too big and too wide
    assert size_factor(np.array([0.01, 0.02, 0.3]), cfg) == pytest.approx(0.2 / 0.3)
    assert size_factor(np.array([0.01, 0.01, 0.02]), cfg) == pytest.approx(0.05 / 0.02)


@pytest.fixture
def mesh_folder(tmp_path):
    d = tmp_path / "meshes"
    (d / "sub").mkdir(parents=True)
    trimesh.creation.box([0.04, 0.05, 0.1]).export(d / "box.obj")
    trimesh.creation.cylinder(radius=0.02, height=0.1, sections=24).export(d / "sub" / "can.stl")
    _touching_boxes().export(d / "blocks.ply")
    (d / "broken.obj").write_text("this is not a mesh\nv 1 2\nf 9 9 9\n")
    (d / "notes.txt").write_text("ignored")
    return d


def test_library_from_folder_with_a_broken_file(tmp_path, mesh_folder):
    cfg = LibraryConfig(source=str(mesh_folder), hulls=True, similar_fraction=0.0)
    out = tmp_path / "lib"
    build_library(cfg, out, progress=False)
    assert validate_store(out / "library.zarr") == []
    s = library_summary(out)
    assert s["objects_kept"] == 3
    assert [d["name"] for d in s["dropped"]] == ["broken"]
    assert "broken" in s["dropped"][0]["name"] and s["dropped"][0]["reason"].startswith("repair:")
    st = open_store(out / "library.zarr", kind="library")
    o = st["objects"]
    names = o.strings("name")
    i = names.index("box")
    # box 4 x 5 x 10 cm: mass = 150 kg/m^3 * volume, stable poses rest on z = 0
    assert o["volume"][i] == pytest.approx(0.04 * 0.05 * 0.1, rel=1e-6)
    assert o["mass"][i] == pytest.approx(150 * 0.04 * 0.05 * 0.1, rel=1e-6)
    sl = st.child_slice("objects", "stable_pose_ends", i)
    poses = st["stable_poses"]["support_from_object"][sl]
    probs = st["stable_poses"]["probability"][sl]
    assert probs.sum() == pytest.approx(1.0)
    mesh = trimesh.load(out / o.strings("mesh_path")[i])
    for t in poses:
        z = (mesh.vertices @ t[:3, :3].T + t[:3, 3])[:, 2]
        assert z.min() == pytest.approx(0.0, abs=1e-9)
    # the most likely pose of a 4 x 5 x 10 box lies on its largest face (height 4 cm)
    best = poses[int(np.argmax(probs))]
    z = (mesh.vertices @ best[:3, :3].T + best[:3, 3])[:, 2]
    assert z.max() == pytest.approx(0.04, abs=1e-6)
    assert o["n_hulls"][i] >= 1
    from grasplab_datagen.objects.hulls import read_hull_obj
    from scipy.spatial import ConvexHull

    hulls = read_hull_obj(out / o.strings("hull_path")[i])
    assert len(hulls) == o["n_hulls"][i]
    assert sum(ConvexHull(h).volume for h in hulls) == pytest.approx(o["volume"][i], rel=0.1)
    assert set(o.strings("split")) == {"seen"}


def test_rerun_resumes_and_config_mismatch_refused(tmp_path, mesh_folder):
    cfg = LibraryConfig(source=str(mesh_folder), hulls=False)
    out = tmp_path / "lib"
    build_library(cfg, out, progress=False)
    rec = out / "records" / "box.json"
    stamp = rec.stat().st_mtime_ns
    os.remove(out / "records" / "sub__can.json")  # as if the run had died before `can`
    build_library(cfg, out, progress=False)
    assert rec.stat().st_mtime_ns == stamp  # finished objects are not redone
    assert (out / "records" / "sub__can.json").exists()
    with pytest.raises(InputError, match="another configuration"):
        build_library(LibraryConfig(source=str(mesh_folder), hulls=False, density=500.0), out, progress=False)


def test_a_record_left_by_a_grasplab_of_another_schema_is_made_again(tmp_path, mesh_folder):
    """A resumed library folder whose record lacks this schema's stamp (and a field it needs) redoes
    that object instead of failing at assembly; the store equals a fresh build's."""
    cfg = LibraryConfig(source=str(mesh_folder), hulls=False)
    out = tmp_path / "lib"
    build_library(cfg, out, progress=False)
    rec = out / "records" / "box.json"
    old = json.loads(rec.read_text())
    del old["schema_version"], old["extents"]  # as an older grasplab wrote it
    rec.write_text(json.dumps(old))
    build_library(cfg, out, progress=False)
    assert json.loads(rec.read_text())["schema_version"] == "2.0"
    fresh = build_library(cfg, tmp_path / "fresh", progress=False)
    a, b = open_store(out / "library.zarr")["objects"], open_store(fresh)["objects"]
    for key in ("extents", "mass", "volume", "com"):
        np.testing.assert_array_equal(a[key][:], b[key][:], err_msg=key)


def test_bad_inputs_give_one_clear_error(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match=r"no mesh files .* \(the folder is empty\)"):
        build_library(LibraryConfig(source=str(empty)), tmp_path / "o1", progress=False)
    (empty / "readme.md").write_text("x")
    with pytest.raises(InputError, match=r"no mesh files .*it holds \.md"):
        build_library(LibraryConfig(source=str(empty)), tmp_path / "o2", progress=False)
    only_bad = tmp_path / "bad"
    only_bad.mkdir()
    (only_bad / "x.obj").write_text("garbage")
    with pytest.raises(InputError, match="no object survived"):
        build_library(LibraryConfig(source=str(only_bad), hulls=False), tmp_path / "o3", progress=False)
    assert not (tmp_path / "o3" / "library.zarr").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_unwritable_output(tmp_path, mesh_folder):  # pragma: no cover - CI runs as root
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(InputError, match="cannot write there"):
        build_library(LibraryConfig(source=str(mesh_folder)), ro / "lib", progress=False)


def test_unwritable_output_as_root(tmp_path, mesh_folder):
    blocker = tmp_path / "file"
    blocker.write_text("a file where a folder should go")
    with pytest.raises(InputError, match="cannot write there"):
        build_library(LibraryConfig(source=str(mesh_folder)), blocker / "lib", progress=False)


def test_cli_objects_inspect_validate(tmp_path, mesh_folder):
    runner = CliRunner()
    out = tmp_path / "lib"
    r = runner.invoke(cli, ["objects", "--source", str(mesh_folder), "--out", str(out), "--no-hulls"])
    assert r.exit_code == 0, r.output
    assert "objects kept: 3" in r.output and "dropped: 1" in r.output
    r = runner.invoke(cli, ["inspect", str(out), "--json"])
    data = json.loads(r.output)
    assert data["objects_kept"] == 3 and data["splits"]["novel"] == 0
    r = runner.invoke(cli, ["validate", str(out)])
    assert r.exit_code == 0 and "valid" in r.output
    assert json.loads((out / "config.json").read_text())["hulls"] is False


def test_main_prints_one_line_errors(tmp_path, capsys, monkeypatch):
    import sys

    from grasplab_datagen.cli import main

    monkeypatch.setattr(sys, "argv", ["datagen", "objects", "--source", str(tmp_path), "--out", str(tmp_path / "o")])
    with pytest.raises(SystemExit) as e:
        main()
    assert e.value.code == 1  # a data error (the folder holds no meshes); 2 is for usage errors
    err = capsys.readouterr().err
    assert err.startswith("error: --source") and "Traceback" not in err


def test_acronym_source_keeps_its_scale(tmp_path):
    import h5py

    root = tmp_path / "acronym"
    (root / "grasps").mkdir(parents=True)
    (root / "meshes" / "Mug").mkdir(parents=True)
    # a "ShapeNetSem" mesh in its own units, 100 units tall; ACRONYM scale 0.001 -> 10 cm
    trimesh.creation.cylinder(radius=30, height=100, sections=32).export(root / "meshes" / "Mug" / "abc.obj")
    with h5py.File(root / "grasps" / "Mug_abc_0.001.h5", "w") as h:
        h["object/file"] = b"meshes/Mug/abc.obj"
        h["object/scale"] = 0.001
        h["grasps/transforms"] = np.tile(np.eye(4), (2, 1, 1))
        h["grasps/qualities/flex/object_in_gripper"] = np.array([1, 0], dtype=np.int64)
    out = tmp_path / "lib"
    build_library(LibraryConfig(source="acronym", root=str(root), hulls=False), out, progress=False)
    st = open_store(out / "library.zarr", kind="library")
    assert st["objects"].strings("name") == ["Mug_abc_0.001"]
    assert st["objects"]["scale"][0] == pytest.approx(0.001)
    np.testing.assert_allclose(st["objects"]["extents"][0], [0.06, 0.06, 0.1], atol=2e-3)
    with pytest.raises(InputError, match="needs --root"):
        build_library(LibraryConfig(source="acronym"), tmp_path / "x", progress=False)


def test_a_rerun_with_nothing_new_leaves_the_library_store_and_its_digest_as_they_were(tmp_path, mesh_folder):
    """Resuming a finished library (every object's record there, the same config) must not rewrite
    library.zarr: a new header (its timings) would change its content digest and invalidate every
    store built from it. A record redone with the same content changes nothing either; a damaged
    store or another object set is written again."""
    from grasplab_core.store import read_header

    cfg = LibraryConfig(source=str(mesh_folder), hulls=False)
    out = tmp_path / "lib"
    store = build_library(cfg, out, progress=False)
    digest = read_header(store)["content_digest"]
    build_library(cfg, out, progress=False)
    assert read_header(store)["content_digest"] == digest
    os.remove(out / "records" / "box.json")  # redone: the same record, other timings
    build_library(cfg, out, progress=False)
    assert read_header(store)["content_digest"] == digest
    rec = out / "records" / "box.json"  # another object set (a changed record): a new store
    r = json.loads(rec.read_text())
    r["friction"] = float(r["friction"]) + 0.1
    rec.write_text(json.dumps(r))
    build_library(cfg, out, progress=False)
    assert read_header(store)["content_digest"] != digest
    assert open_store(store)["objects"]["friction"][:].max() == pytest.approx(r["friction"])
    digest = read_header(store)["content_digest"]
    chunk = next(p for p in sorted((store / "objects" / "mass").rglob("*")) if p.is_file() and p.name != "zarr.json")
    chunk.write_bytes(b"\0" * chunk.stat().st_size)  # damaged bytes: written again, valid
    build_library(cfg, out, progress=False)
    assert validate_store(store) == []
    digest = read_header(store)["content_digest"]
    mesh = Path(json.loads(rec.read_text())["mesh_path"])  # a mesh file changed under the same record
    mesh = mesh if mesh.is_absolute() else out / mesh
    mesh.write_bytes(mesh.read_bytes() + b"\n")
    build_library(cfg, out, progress=False)
    assert validate_store(store) == [] and read_header(store)["content_digest"] != digest
