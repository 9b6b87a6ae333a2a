import json

import numpy as np
import pytest
import zarr
from grasplab_core import SCHEMA_VERSION
from grasplab_core.errors import SchemaVersionError, StoreError
from grasplab_core.store import ATTR, StoreWriter, open_store, validate_store
from grasplab_core.testing import make_tiny_store


@pytest.mark.parametrize("kind", ["library", "scenes", "views"])
def test_roundtrip_and_validate(tmp_path, kind):
    path = make_tiny_store(tmp_path / f"{kind}.zarr", kind, seed=3)
    assert validate_store(path) == []
    st = open_store(path, kind=kind)
    assert st.header["schema_version"] == SCHEMA_VERSION
    assert st.header["complete"] is True
    # a second store from the same seed holds identical arrays
    again = open_store(make_tiny_store(tmp_path / f"{kind}2.zarr", kind, seed=3))
    for g in st.root.group_keys():
        for name in st[g]:
            a, b = st[g][name][:], again[g][name][:]
            assert a.shape == b.shape
            assert (a.tolist() == b.tolist()), f"{g}/{name}"


def test_values_survive_exactly(tmp_path):
    w = StoreWriter(tmp_path / "s.zarr", "scenes")
    pose = np.eye(4)
    pose[:3, 3] = [0.1, 0.2, 0.3]
    w.append("scenes", support_extents=[[0.6, 0.6, 0.6]], world_from_support=[np.eye(4)], seed=[7],
             object_ends=[2], grasp_ends=[1])
    w.append("scene_objects", object_index=[4, 5], object_name=["a", "bb"], world_from_object=[pose, pose])
    w.append("grasps", world_from_grasp=[pose], contacts=[[[0, 0, 0], [0.05, 0, 0]]], contact_width=[0.05],
             scene_object=[1], object_grasp=[9], physics_success=[True], collision_free=[False],
             col_label=[1], col_kind=[2], source_grasp=[0])
    st = open_store(w.commit(), kind="scenes")
    assert st["scene_objects"].strings("object_name") == ["a", "bb"]
    np.testing.assert_allclose(st["scene_objects"]["world_from_object"][1], pose)
    assert st["grasps"]["col_kind"][0] == 2
    assert st["grasps"]["world_from_grasp"].dtype == np.float32
    assert st.child_slice("scenes", "object_ends", 0) == slice(0, 2)


def test_major_version_refused_with_fix(tmp_path):
    path = make_tiny_store(tmp_path / "lib.zarr", "library")
    root = zarr.open_group(str(path), mode="r+")
    header = dict(root.attrs[ATTR])
    header["schema_version"] = "3.0"
    root.attrs[ATTR] = header
    with pytest.raises(SchemaVersionError, match=r"pip install -U 'grasplab-core>=3.0,<4'"):
        open_store(path)
    header["schema_version"] = "0.3"
    root.attrs[ATTR] = header
    with pytest.raises(SchemaVersionError, match="Regenerate it with the current `datagen`"):
        open_store(path)
    assert "schema 0.3" in validate_store(path)[0]


def test_newer_minor_warns_but_reads(tmp_path):
    path = make_tiny_store(tmp_path / "lib.zarr", "library")
    root = zarr.open_group(str(path), mode="r+")
    header = dict(root.attrs[ATTR])
    header["schema_version"] = "2.9"
    root.attrs[ATTR] = header
    with pytest.warns(UserWarning, match="newer than this reader"):
        st = open_store(path)
    assert st.n("objects") == 3


def test_wrong_kind_and_not_a_store(tmp_path):
    path = make_tiny_store(tmp_path / "lib.zarr", "library")
    with pytest.raises(StoreError, match="is a 'library' store, expected a 'views' store"):
        open_store(path, kind="views")
    (tmp_path / "plain").mkdir()
    with pytest.raises(StoreError, match="not a Zarr store|not a grasplab store"):
        open_store(tmp_path / "plain")
    with pytest.raises(StoreError, match="does not exist"):
        open_store(tmp_path / "nope.zarr")


def test_writer_rejects_bad_rows_and_leaves_nothing(tmp_path):
    target = tmp_path / "s.zarr"
    with StoreWriter(target, "scenes") as w:
        with pytest.raises(StoreError, match="missing required arrays"):
            w.append("scenes", seed=[1])
        with pytest.raises(StoreError, match=r"rows have shape \(3,\), expected \(4, 4\)"):
            w.append("scene_objects", object_index=[1], object_name=["a"], world_from_object=[[1, 2, 3]])
        with pytest.raises(StoreError, match="unknown arrays"):
            w.append("scene_objects", object_index=[1], object_name=["a"], world_from_object=[np.eye(4)], colour=[1])
    # the context manager aborted: no final store, no temporary left
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_commit_refuses_inconsistent_ragged_ends(tmp_path):
    w = StoreWriter(tmp_path / "s.zarr", "scenes")
    w.append("scenes", support_extents=[[0.6, 0.6, 0.6]], world_from_support=[np.eye(4)], seed=[0],
             object_ends=[3], grasp_ends=[0])  # claims 3 objects, gives 1
    w.append("scene_objects", object_index=[0], object_name=["a"], world_from_object=[np.eye(4)])
    with pytest.raises(StoreError, match="object_ends: ends at 3, but scene_objects has 1 rows"):
        w.commit()
    assert list(tmp_path.iterdir()) == []


def test_incomplete_store_is_reported(tmp_path):
    path = make_tiny_store(tmp_path / "v.zarr", "views")
    root = zarr.open_group(str(path), mode="r+")
    header = dict(root.attrs[ATTR])
    header["complete"] = False
    root.attrs[ATTR] = header
    with pytest.raises(StoreError, match="incomplete"):
        open_store(path)


def test_validate_reports_every_problem(tmp_path):
    path = make_tiny_store(tmp_path / "v.zarr", "views")
    # corrupt one depth chunk on disk, and make a transform non-rigid
    chunk = next((path / "views" / "depth" / "c").rglob("*"))
    while chunk.is_dir():
        chunk = next(chunk.iterdir())
    chunk.write_bytes(b"garbage")
    root = zarr.open_group(str(path), mode="r+")
    bad = root["view_grasps"]["cam_from_grasp"][:]
    bad[0, :3, :3] *= 2.0
    root["view_grasps"]["cam_from_grasp"][:] = bad
    problems = validate_store(path)
    assert any("views/depth" in p and "corrupted" in p for p in problems), problems
    assert any("cam_from_grasp: row 0 is not a rigid transform" in p for p in problems), problems


def test_overwrite_protection(tmp_path):
    path = make_tiny_store(tmp_path / "l.zarr", "library")
    with pytest.raises(StoreError, match="already exists"):
        StoreWriter(path, "library")
    header = json.loads(json.dumps(open_store(path).header))
    assert header["counts"]["objects"] == 3


def test_readers_stream_from_an_fsspec_url_and_writers_refuse_one(tmp_path):
    """A store copied to an object store (here fsspec's in-memory filesystem) reads the same."""
    import uuid

    import fsspec
    from grasplab_core.reader import ViewReader
    from grasplab_core.store import StoreWriter
    from grasplab_core.testing import make_tiny_store

    local = make_tiny_store(tmp_path / "v.zarr", "views", n=3, seed=4, dims={"N": 32})
    name = f"/grasplab-{uuid.uuid4().hex[:8]}/v.zarr"
    fs = fsspec.filesystem("memory")
    fs.put(str(local), name, recursive=True)
    try:
        a, b = ViewReader(local), ViewReader(f"memory://{name}")
        assert len(a) == len(b) == 3 and b.path == f"memory://{name}"
        for i in range(3):
            x, y = a[i], b[i]
            np.testing.assert_array_equal(x["points"], y["points"])
            np.testing.assert_array_equal(x["grasps"]["cam_from_grasp"], y["grasps"]["cam_from_grasp"])
        with pytest.raises(StoreError, match="does not exist|not a Zarr store"):
            open_store("memory:///nowhere/x.zarr")
    finally:
        fs.rm(name.rsplit("/", 1)[0], recursive=True)
    with pytest.raises(StoreError, match="written to a local folder"):
        StoreWriter("s3://bucket/v.zarr", "views")


def test_region_writer_fills_whole_shards_and_readers_see_single_views(tmp_path):
    from grasplab_core.store import RegionWriter

    dims = {"H": 6, "W": 8, "N": 5}
    w = RegionWriter(tmp_path / "v.zarr", "views", dims=dims, rows={"views": 10}, shard_rows={"views": 4})
    rng = np.random.default_rng(0)
    depth = rng.random((10, 6, 8)).astype(np.float32)
    pts = rng.random((10, 5, 3)).astype(np.float32)
    big = {"segmentation": np.zeros((10, 6, 8), np.int16), "point_instance": np.zeros((10, 5), np.int16),
           "point_grasp": np.full((10, 5), -1, np.int32)}
    with pytest.raises(StoreError, match="not aligned"):  # would share the shard of rows 0:4
        w.write("views", 2, depth=depth[2:6], points=pts[2:6], **{k: v[2:6] for k, v in big.items()})
    # another process reopens the partial store and writes the shards 4:8 and the last, short one
    w2 = RegionWriter.open(tmp_path / "v.zarr")
    w2.write("views", 4, depth=depth[4:8], points=pts[4:8], **{k: v[4:8] for k, v in big.items()})
    w2.write("views", 8, depth=depth[8:], points=pts[8:], **{k: v[8:] for k, v in big.items()})
    w.write("views", 0, depth=depth[:4], points=pts[:4], **{k: v[:4] for k, v in big.items()})
    w.write("views", 0, scene_index=np.zeros(10, np.int64), intrinsics=np.tile(np.eye(3), (10, 1, 1)),
            world_from_cam=np.tile(np.eye(4), (10, 1, 1)), grasp_ends=np.zeros(10, np.int64))
    st = open_store(w.commit(), kind="views")
    assert validate_store(st.path) == []
    assert st["views"]["depth"].shards == (4, 6, 8) and st["views"]["depth"].chunks == (1, 6, 8)
    files = [f for f in (st.path / "views" / "depth").rglob("*") if f.is_file() and f.name != "zarr.json"]
    assert len(files) == 3  # one file per shard, not one per view
    for i in (0, 5, 9):
        np.testing.assert_array_equal(st["views"]["depth"][i], depth[i])
        np.testing.assert_array_equal(st["views"]["points"][i], pts[i])
