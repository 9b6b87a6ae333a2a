"""Every kind of store, every kind of damage: validate reports it and no read returns data silently."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import zarr
from grasplab_core.errors import StoreError
from grasplab_core.store import ATTR, StoreWriter, open_store, validate_store
from grasplab_core.testing import make_tiny_store

from .conftest import chunk_files, damage, leftovers

DAMAGE = ["delete", "truncate", "zero", "random", "flip"]


def _read_everything(path) -> None:
    """Open the store and read every array whole (what a reader of all of it does)."""
    st = open_store(path)
    for g in st.root.group_keys():
        for name in st[g]:
            np.asarray(st[g][name][:])


def _region_store(path, n=8):
    """A views store written as `datagen render` writes it: preallocated, sharded, filled by region."""
    from grasplab_core.store import RegionWriter

    d = {"H": 6, "W": 8, "N": 16}
    rng = np.random.default_rng(0)
    w = RegionWriter(path, "views", dims=d, rows={"views": n}, shard_rows={"views": 4})
    w.write("views", 0, depth=rng.uniform(0.5, 1, (n, 6, 8)), segmentation=rng.integers(-1, 3, (n, 6, 8)),
            points=rng.normal(size=(n, 16, 3)), point_instance=rng.integers(-1, 3, (n, 16)),
            point_grasp=np.full((n, 16), -1))
    eye = np.tile(np.eye(4), (n, 1, 1))
    w.write("views", 0, scene_index=np.arange(n), intrinsics=np.tile([[10.0, 0, 4], [0, 10, 3], [0, 0, 1]], (n, 1, 1)),
            world_from_cam=eye, grasp_ends=np.zeros(n, np.int64))
    return w.commit()


STORES = {
    "library": lambda p: make_tiny_store(p, "library", seed=1, n=40),
    "scenes": lambda p: make_tiny_store(p, "scenes", seed=1, n=30),
    "views": lambda p: make_tiny_store(p, "views", seed=1, n=5),
    "views-sharded": _region_store,
}
BIG_ARRAY = {"library": "objects/inertia", "scenes": "grasps/world_from_grasp", "views": "views/points",
             "views-sharded": "views/points"}


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("stores")
    return {k: make(root / f"{k}.zarr") for k, make in STORES.items()}


@pytest.mark.parametrize("how", DAMAGE)
@pytest.mark.parametrize("kind", list(STORES))
def test_a_damaged_chunk_is_reported_by_validate_and_refused_by_readers(stores, kind, how):
    path = stores[kind]
    assert validate_store(path) == []
    chunk = chunk_files(path / BIG_ARRAY[kind])[0]
    with damage(chunk, how):
        problems = validate_store(path)
        assert problems, f"{kind}: {how} of {chunk.name} passed validate"
        with pytest.raises(StoreError, match="damaged|missing|size|cannot be read"):
            _read_everything(path)
    _read_everything(path)  # restored: reads again


@pytest.mark.parametrize("kind", list(STORES))
def test_damaged_metadata_is_refused_with_one_line(stores, kind):
    path = stores[kind]
    meta = path / BIG_ARRAY[kind] / "zarr.json"
    with damage(meta, "text"):
        assert any("zarr.json" in p for p in validate_store(path))
        with pytest.raises(StoreError) as e:
            _read_everything(path)
        assert "\n" not in str(e.value) and "zarr.json" in str(e.value)
    with damage(path / "zarr.json", "text"):
        problems = validate_store(path)
        assert len(problems) == 1 and "not valid JSON" in problems[0]
        with pytest.raises(StoreError, match="damaged"):
            open_store(path)


def test_an_added_file_a_changed_header_and_a_lost_manifest_are_refused(stores, tmp_path):
    import shutil

    path = shutil.copytree(stores["views"], tmp_path / "v.zarr")
    extra = path / "views" / "points" / "c" / "99" / "0" / "0"
    extra.parent.mkdir(parents=True)
    extra.write_bytes(chunk_files(path / "views" / "points")[0].read_bytes())  # a valid chunk nobody wrote
    with pytest.raises(StoreError, match="not written by grasplab"):
        open_store(path)
    extra.unlink()
    root = zarr.open_group(str(path), mode="r+")
    header = dict(root.attrs[ATTR])
    root.attrs[ATTR] = {**header, "dims": {**header["dims"], "N": 99}}
    with pytest.raises(StoreError, match="header or manifest was changed"):
        open_store(path)
    root.attrs[ATTR] = header
    open_store(path)
    manifest = root.attrs["grasplab_manifest"]
    del root.attrs["grasplab_manifest"]
    with pytest.raises(StoreError, match="manifest of files is missing"):
        open_store(path)
    root.attrs["grasplab_manifest"] = manifest
    open_store(path)


def test_a_store_without_checksums_is_read_with_a_warning_and_not_called_valid(stores, tmp_path):
    import shutil

    path = shutil.copytree(stores["library"], tmp_path / "old.zarr")
    root = zarr.open_group(str(path), mode="r+")
    header = dict(root.attrs[ATTR])
    header["schema_version"] = "1.1"
    del root.attrs["grasplab_manifest"]
    root.attrs[ATTR] = header
    with pytest.warns(UserWarning, match="without checksums"):
        st = open_store(path)
    assert st.n("objects") == 40 and not st.verified
    problems = validate_store(path)
    assert len(problems) == 1 and "no checksums" in problems[0] and "rebuild it with" in problems[0]


def test_values_read_back_are_the_values_written(stores):
    """The checksums change nothing: a store reads back bit for bit (seeded stores are equal)."""
    again = open_store(make_tiny_store(stores["views"].parent / "again.zarr", "views", seed=1, n=5))
    st = open_store(stores["views"])
    for g in ("views", "view_grasps"):
        for name in st[g]:
            np.testing.assert_array_equal(st[g][name][:], again[g][name][:])
    codecs = json.loads((stores["views"] / "views" / "points" / "zarr.json").read_text())["codecs"]
    assert codecs[-1]["name"] == "crc32c"


_HOLD = textwrap.dedent("""
    import sys, time
    from grasplab_core.lock import acquire
    acquire(sys.argv[1]); print("held", flush=True); time.sleep(60)
""")


def test_one_writer_per_store_and_a_dead_writers_lock_is_taken_over(tmp_path):
    target = tmp_path / "s.zarr"
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, str(target)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(StoreError, match=rf"is being written by pid {holder.pid} on .* wait for it"):
            StoreWriter(target, "library")
    finally:
        holder.kill()
        holder.wait()
    # the holder died (SIGKILL): its lock file is still there, stale; the next writer takes it over
    assert (tmp_path / "s.zarr.lock").exists()
    path = make_tiny_store(target, "library")
    assert validate_store(path) == [] and not leftovers(tmp_path)


def test_a_killed_writers_temporary_store_is_removed_by_the_next(tmp_path):
    (tmp_path / ".tmp-s.zarr-deadbeef" / "objects").mkdir(parents=True)  # what a SIGKILL mid-commit leaves
    make_tiny_store(tmp_path / "s.zarr", "library")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.zarr"]


def test_a_region_writer_refuses_chunks_no_worker_wrote(tmp_path):
    from grasplab_core.store import RegionWriter

    d = {"H": 6, "W": 8, "N": 16}
    w = RegionWriter(tmp_path / "v.zarr", "views", dims=d, rows={"views": 4}, shard_rows={"views": 2})
    w.write("views", 0, scene_index=np.arange(4), intrinsics=np.tile([[10.0, 0, 4], [0, 10, 3], [0, 0, 1]], (4, 1, 1)),
            world_from_cam=np.tile(np.eye(4), (4, 1, 1)), grasp_ends=np.zeros(4, np.int64))
    rng = np.random.default_rng(0)
    w.write("views", 0, depth=rng.uniform(0.5, 1, (2, 6, 8)), segmentation=np.zeros((2, 6, 8), np.int16),
            points=rng.normal(size=(2, 16, 3)), point_instance=np.zeros((2, 16), np.int16), point_grasp=np.full((2, 16), -1))
    with pytest.raises(StoreError, match="views/points: 1 of its 2 chunk files were never written"):
        w.commit()  # views 2-3 were never rendered: zarr would read them as zeros
    w.release()
    assert not (tmp_path / "v.zarr").exists() and not (tmp_path / "v.zarr.lock").exists()
