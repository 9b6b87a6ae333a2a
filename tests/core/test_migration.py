"""Schema 2.0 renamed the contact distance ``width`` -> ``contact_width`` in the stores, and the
prediction files' opening ``width`` -> ``opening`` (``grasps`` and ``prediction_labels`` version 2).
Data written before is read through core's migration, the old name under the new one with the same
values; nothing is read under a name it does not have."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import zarr
from grasplab_core import integrity
from grasplab_core.artefacts import HEADER, KINDS, check_artefact, read_artefact, write_artefact
from grasplab_core.errors import InputError, SchemaVersionError
from grasplab_core.reader import ViewReader
from grasplab_core.spec import GROUPS, stored_name
from grasplab_core.store import ATTR, RegionWriter, open_store, validate_store
from grasplab_core.testing import make_tiny_store
from grasplab_core.version import SCHEMA_VERSION, check_compatible


def _as_schema(path: Path, version: str, renames: dict[str, str]) -> Path:
    """Turn a store this grasplab wrote into one an older writer would have written: its arrays
    under their old names (``{group/new: old}``), ``schema_version`` set, and the manifest and
    content digest rebuilt over the renamed files (so that nothing but the names and version differ)."""
    for where, old in renames.items():
        g, new = where.split("/")
        (path / g / new).rename(path / g / old)
    root = zarr.open_group(str(path), mode="r+")
    header = {**dict(root.attrs[ATTR]), "schema_version": version}
    manifest = integrity.build_manifest(path)
    header["content_digest"] = integrity.content_digest(header, manifest)
    root.attrs.update({ATTR: header, integrity.MANIFEST_ATTR: manifest})
    return path


def test_the_store_version_is_2_0_and_the_contact_distance_is_contact_width_renamed_from_width():
    assert SCHEMA_VERSION == "2.0"
    for group in ("grasps", "view_grasps"):
        spec = GROUPS[group].by_name["contact_width"]
        assert (spec.since, spec.formerly, spec.unit) == ("2.0", "width", "m")
        assert "width" not in GROUPS[group].by_name
        assert stored_name(spec, "1.2") == "width" and stored_name(spec, "2.0") == "contact_width"


@pytest.mark.parametrize(("kind", "group"), [("scenes", "grasps"), ("views", "view_grasps")])
def test_a_1_2_store_with_width_reads_as_contact_width_with_the_same_values(tmp_path, kind, group):
    path = make_tiny_store(tmp_path / f"{kind}.zarr", kind, seed=4)
    want = np.asarray(open_store(path)[group]["contact_width"][:])
    _as_schema(path, "1.2", {f"{group}/contact_width": "width"})
    assert (path / group / "width").is_dir() and not (path / group / "contact_width").exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a migrated store opens quietly: nothing to rebuild
        st = open_store(path, kind=kind)
    assert st.header["schema_version"] == "1.2"
    assert "contact_width" in st[group] and "width" not in st[group]
    np.testing.assert_array_equal(st[group]["contact_width"][:], want)
    assert validate_store(path) == []
    if kind == "views":
        r = ViewReader(path)
        s = r.grasp_slice(0)
        np.testing.assert_array_equal(r[0]["grasps"]["contact_width"], want[s])


def test_a_2_0_store_holding_width_is_refused_by_validation_never_read_as_contact_width(tmp_path):
    path = make_tiny_store(tmp_path / "views.zarr", "views")
    _as_schema(path, "2.0", {"view_grasps/contact_width": "width"})
    problems = validate_store(path)
    assert "view_grasps/contact_width: required array missing" in problems
    assert "view_grasps: arrays not in the schema: ['width']" in problems
    with pytest.raises(KeyError, match="contact_width is not in this store"):
        open_store(path)["view_grasps"]["contact_width"]


def test_a_1_x_store_missing_its_old_array_is_reported_under_the_old_name(tmp_path):
    path = make_tiny_store(tmp_path / "scenes.zarr", "scenes")
    _as_schema(path, "1.2", {})  # a 1.2 store must hold grasps/width
    problems = validate_store(path)
    assert "grasps/width: required array missing" in problems
    assert "grasps: arrays not in the schema: ['contact_width']" in problems


def test_a_2_0_store_is_refused_by_a_1_x_reader_and_majors_without_a_migration_by_this_one(tmp_path):
    with pytest.raises(SchemaVersionError, match=r"newer than this grasplab-core \(1.2\)"):
        check_compatible("2.0", "views.zarr", supported="1.2")
    check_compatible("1.1", "views.zarr")  # migrated
    with pytest.raises(SchemaVersionError, match="Regenerate it"):
        check_compatible("0.9", "views.zarr")


def test_a_partial_store_begun_by_a_1_x_writer_is_started_over_not_resumed(tmp_path):
    path = tmp_path / "views.zarr"
    w = RegionWriter(path, "views", dims={"H": 2, "W": 2, "N": 4}, rows={"views": 2})
    w.root.attrs[ATTR] = {**dict(w.root.attrs[ATTR]), "schema_version": "1.2"}
    w.release()
    again = RegionWriter(path, "views", dims={"H": 2, "W": 2, "N": 4}, rows={"views": 2})
    assert not again.resumed and again.root.attrs[ATTR]["schema_version"] == SCHEMA_VERSION
    again.release()


def _npz(path: Path, header: dict | None, **arrays: np.ndarray) -> Path:
    extra = {} if header is None else {HEADER: np.array(json.dumps(header))}
    np.savez(path, **arrays, **extra)
    return path


@pytest.mark.parametrize("header", [{"kind": "grasps", "version": 1, "attrs": {}}, None],
                         ids=["version-1", "no-header"])
def test_a_version_1_grasps_file_reads_its_width_as_the_opening(tmp_path, header):
    rng = np.random.default_rng(0)
    pose, opening, cw = np.tile(np.eye(4), (3, 1, 1)), rng.uniform(0.02, 0.08, 3), rng.uniform(0.01, 0.05, 3)
    p = _npz(tmp_path / "000000.npz", header, cam_from_grasp=pose, width=opening, score=rng.random(3),
             contact_width=cw)
    assert KINDS["grasps"].version == 2 and check_artefact(p, "grasps") == 3
    a = read_artefact(p, "grasps")
    assert a.version == 1 and "width" not in a and sorted(a.arrays) == ["cam_from_grasp", "contact_width",
                                                                         "opening", "score"]
    np.testing.assert_array_equal(a["opening"], opening)
    np.testing.assert_array_equal(a["contact_width"], cw)  # the contact distance keeps its name and values
    np.testing.assert_array_equal(read_artefact(p, "grasps", ("opening",))["opening"], opening)


def test_a_version_1_prediction_labels_file_reads_its_width_as_the_opening(tmp_path):
    k = KINDS["prediction_labels"]
    assert k.version == 2
    arrays = {f.name: np.zeros(2, bool if f.dtype == "bool" else float if f.dtype == "float" else int)
              for f in k.fields if f.dtype != "str"}
    arrays["frame"] = np.array(["000000", "000001"])
    arrays["width"] = np.array([0.05, 0.08])
    arrays.pop("opening")
    p = _npz(tmp_path / "labels.npz", {"kind": "prediction_labels", "version": 1, "attrs": {}}, **arrays)
    a = read_artefact(p, "prediction_labels")
    assert a.version == 1 and a["opening"].tolist() == [0.05, 0.08] and "width" not in a


def test_a_version_2_grasps_file_with_width_is_refused_in_one_line(tmp_path):
    p = _npz(tmp_path / "g.npz", {"kind": "grasps", "version": 2, "attrs": {}}, cam_from_grasp=np.tile(np.eye(4), (2, 1, 1)),
             width=np.full(2, 0.08), score=np.ones(2))
    with pytest.raises(InputError) as e:
        read_artefact(p, "grasps")
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg and "missing ['opening']" in msg and "unknown entries ['width']" in msg


def test_a_newer_grasps_file_is_refused_and_the_writer_writes_version_2_with_opening(tmp_path):
    p = _npz(tmp_path / "g.npz", {"kind": "grasps", "version": 3, "attrs": {}}, cam_from_grasp=np.tile(np.eye(4), (2, 1, 1)),
             opening=np.full(2, 0.08), score=np.ones(2))
    with pytest.raises(InputError, match="grasps version 3, this grasplab reads up to 2: upgrade it"):
        read_artefact(p, "grasps")
    q = write_artefact(tmp_path / "new.npz", "grasps", {"cam_from_grasp": np.tile(np.eye(4), (2, 1, 1)),
                                                       "opening": np.full(2, 0.08), "score": np.ones(2)})
    with np.load(q) as z:
        assert json.loads(str(z[HEADER]))["version"] == 2 and "opening" in z.files and "width" not in z.files
    with pytest.raises(InputError, match=r"unknown entries \['width'\]"):
        write_artefact(tmp_path / "old.npz", "grasps", {"cam_from_grasp": np.tile(np.eye(4), (2, 1, 1)),
                                                       "opening": np.full(2, 0.08), "width": np.full(2, 0.08),
                                                       "score": np.ones(2)})
