"""Core's artefact kinds: one writer (validated, atomic), one reader (checked whole, no pickle)."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from grasplab_core.artefacts import HEADER, KINDS, check_artefact, read_artefact, write_artefact
from grasplab_core.errors import InputError


def _example(kind: str, n: int = 3) -> dict[str, np.ndarray]:
    """Every field of a kind filled with n rows of the right dtype and shape."""
    rng = np.random.default_rng(0)
    out = {}
    for f in KINDS[kind].fields:
        shape = tuple(n if s == "n" else 5 if s == "m" else s for s in f.shape)
        out[f.name] = {"float": lambda s: rng.random(s), "int": lambda s: rng.integers(0, 9, s),
                       "bool": lambda s: rng.random(s) > 0.5,
                       "str": lambda s: np.array([f"{i:06d}" for i in range(int(np.prod(s)))]).reshape(s)}[f.dtype](shape)
    return out


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_every_kind_round_trips_its_fields_and_attributes_with_its_kind_and_version(tmp_path, kind):
    k = KINDS[kind]
    arrays = _example(kind)
    attrs = {a: (i if i % 2 else f"v{i}") for i, a in enumerate(k.attrs)}
    p = write_artefact(tmp_path / f"x{k.suffix}", kind, arrays, **attrs)
    a = read_artefact(p, kind)
    assert (a.kind, a.version, a.attrs) == (kind, k.version, attrs if k.suffix == ".npz" else {})
    assert sorted(a.arrays) == sorted(arrays) and len(a) == 3 and check_artefact(p, kind) == 3
    for name, v in arrays.items():
        np.testing.assert_array_equal(a[name], v)
    assert [q.name for q in tmp_path.iterdir()] == [p.name]  # no temporary left
    some = [f.name for f in k.fields][:1]
    assert sorted(read_artefact(p, kind, some).arrays) == some  # only what is asked for is loaded


@pytest.mark.parametrize(("change", "words"), [
    (lambda a: a.pop("score"), "missing ['score']"),
    (lambda a: a.update(extra=np.zeros(3)), "unknown entries ['extra']"),
    (lambda a: a.update(opening=np.zeros(2)), "opening has 2 rows, cam_from_grasp has 3"),
    (lambda a: a.update(contact=np.zeros((3, 2))), "contact has shape (3, 2), expected (n, 3)"),
    (lambda a: a.update(score=np.array(["a", "b", "c"])), "score has dtype <U1, expected float"),
    (lambda a: a.update(score=np.array([{}, {}, {}], dtype=object)), "Python objects"),
])
def test_the_writer_refuses_what_does_not_fit_the_kind_and_writes_nothing(tmp_path, change, words):
    arrays = {k: v for k, v in _example("grasps").items() if k in ("cam_from_grasp", "opening", "score", "contact")}
    change(arrays)
    with pytest.raises(InputError, match="refusing to write|Python objects") as e:
        write_artefact(tmp_path / "g.npz", "grasps", arrays)
    assert words in str(e.value)
    assert list(tmp_path.iterdir()) == []


def test_an_unknown_attribute_is_refused_and_a_failed_write_leaves_the_old_file(tmp_path, monkeypatch):
    good = _example("collision_scores")
    with pytest.raises(InputError, match=r"unknown attributes \['model'\]"):
        write_artefact(tmp_path / "s.npz", "collision_scores", good, model="x")
    p = write_artefact(tmp_path / "s.npz", "collision_scores", good, method="mfcm")
    before = p.read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk gone")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(RuntimeError):
        write_artefact(p, "collision_scores", good, method="other")
    assert p.read_bytes() == before and [q.name for q in tmp_path.iterdir()] == ["s.npz"]


def _rewrite_header(p, **change):
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files}
    h = json.loads(str(arrays[HEADER]))
    h.update(change)
    arrays[HEADER] = np.array(json.dumps(h))
    np.savez(p, **arrays)


def test_the_reader_refuses_another_kind_a_newer_version_a_damaged_header_and_damaged_bytes(tmp_path):
    p = write_artefact(tmp_path / "s.npz", "collision_scores", _example("collision_scores"), method="mfcm")
    with pytest.raises(InputError, match="a collision_scores file, not a refinements file") as e:
        read_artefact(p, "refinements")
    assert "models refine" in str(e.value)  # what writes the kind asked for
    _rewrite_header(p, version=KINDS["collision_scores"].version + 1)
    with pytest.raises(InputError, match="version 2, this grasplab reads up to 1: upgrade"):
        read_artefact(p, "collision_scores")
    _rewrite_header(p, version="x")
    with pytest.raises(InputError, match="entry is damaged"):
        check_artefact(p, "collision_scores")
    q = write_artefact(tmp_path / "t.npz", "collision_scores", _example("collision_scores", 400))
    b = bytearray(q.read_bytes())
    b[len(b) // 3] ^= 0x10  # one bit of a member's data
    q.write_bytes(bytes(b))
    with pytest.raises(InputError, match="t.npz: unreadable as a collision_scores file"):
        check_artefact(q, "collision_scores")
    q.write_bytes(bytes(b[: len(b) // 2]))
    with pytest.raises(InputError, match="unreadable"):
        read_artefact(q, "collision_scores")
    with pytest.raises(InputError, match="missing; write it with `models train / filter / classify-predictions`"):
        read_artefact(tmp_path / "none.npz", "collision_scores")


def test_a_file_without_the_header_is_version_1_with_its_0d_entries_as_attributes_and_unknowns_ignored(tmp_path):
    ex = _example("collision_scores")
    np.savez(tmp_path / "old.npz", label=ex["label"], score=ex["score"], method="mfcm", note="hand-made",
             extra=np.zeros(7))
    a = read_artefact(tmp_path / "old.npz", "collision_scores")
    assert (a.version, a.attrs, sorted(a.arrays)) == (1, {"method": "mfcm"}, ["label", "score"])
    np.savez(tmp_path / "bad.npz", label=np.array([0, 2, 1]), score=ex["score"])
    with pytest.raises(InputError, match="label holds values other than 0 and 1"):
        read_artefact(tmp_path / "bad.npz", "collision_scores")
    np.savez(tmp_path / "poses.npz", cam_from_grasp=np.tile(np.eye(4), (2, 1, 1)))
    with pytest.raises(InputError, match=r"missing \['opening', 'score'\]"):
        read_artefact(tmp_path / "poses.npz", "grasps")
    assert len(read_artefact(tmp_path / "poses.npz", "grasps", require=("cam_from_grasp",))) == 2


def test_graspnet_rows_are_the_published_npy_and_an_empty_dump_of_any_shape_has_no_rows(tmp_path):
    rows = _example("graspnet_rows")[""].astype(np.float32)
    p = write_artefact(tmp_path / "0000.npy", "graspnet_rows", {"": rows})
    np.testing.assert_array_equal(np.load(p), rows)  # what graspnetAPI loads: no header
    np.save(tmp_path / "0001.npy", np.zeros(0))
    assert read_artefact(tmp_path / "0001.npy", "graspnet_rows")[""].shape == (0, 17)
    np.save(tmp_path / "0002.npy", np.zeros((4, 16)))
    with pytest.raises(InputError, match=r"has shape \(4, 16\), expected \(n, 17\)"):
        check_artefact(tmp_path / "0002.npy", "graspnet_rows")
    np.save(tmp_path / "0003.npy", np.array([[{}] * 17], dtype=object), allow_pickle=True)
    with pytest.raises(InputError, match="Python objects"):
        read_artefact(tmp_path / "0003.npy", "graspnet_rows")


def test_the_header_is_one_json_entry_of_the_zip_beside_the_arrays(tmp_path):
    p = write_artefact(tmp_path / "l.npz", "refinement_checks", _example("refinement_checks"), search="random")
    with zipfile.ZipFile(p) as z:
        names = sorted(z.namelist())
    assert names == sorted(f"{n}.npy" for n in [*_example("refinement_checks"), HEADER])
    with np.load(p, allow_pickle=False) as z:
        assert json.loads(str(z[HEADER])) == {"kind": "refinement_checks", "version": 1, "attrs": {"search": "random"}}
