"""The files besides the stores that cross packages: spec'd, versioned kinds, one writer, one reader.

Every kind is a ``.npz`` of named arrays plus one 0-d JSON entry :data:`HEADER`
(``{"kind", "version", "attrs"}``), except ``graspnet_rows``, GraspNet-1Billion's published
``.npy`` (what graspnet-baseline dumps and graspnetAPI reads, so it carries no header):

=====================  =========================================  ==========================================
kind                   written by                                 read by
=====================  =========================================  ==========================================
``grasps``             ``models predict`` (``%06d.npz`` per view)  ``evaluation ap / label-predictions``,
                       and ``evaluation oracle``                   ``models classify-predictions / refine /
                                                                   show``
``graspnet_rows``      ``models predict --graspnet-root``          ``evaluation ap / label-predictions``,
                       (``DUMP/scene_%04d/<camera>/%04d.npy``)     ``models classify-predictions / refine``
``collision_scores``   ``models train`` (``test.npz``), ``models   ``evaluation collision``, ``evaluation
                       filter``, ``models classify-predictions``   table collision``
``refinements``        ``models refine``                           ``evaluation recheck``
``prediction_labels``  ``evaluation label-predictions``            ``models classify-predictions / refine``,
                                                                   ``evaluation table collision``
``refinement_checks``  ``evaluation recheck``                      ``evaluation refine``
=====================  =========================================  ==========================================

:func:`write_artefact` validates the arrays against the kind's :class:`Kind` and writes the file
atomically (a temporary name in the same folder, then a rename: a reader never sees half a file,
a failed write leaves nothing). :func:`read_artefact` checks the whole file first (the zip's CRCs,
every member's header: names, dtypes, shapes, row counts, the kind and version) and loads without
pickle, so nothing loaded can run code; :func:`check_artefact` does the same check without
loading the data (a whole prediction folder before it is scored). A problem is one
:class:`~grasplab_core.errors.InputError` line naming the file, what is wrong and the command that
writes the kind.

A file without the header (written by hand, by another tool, or before kinds were versioned) is
read as version 1 of the kind asked for: its 0-d entries named in ``attrs`` become its attributes,
and entries the kind does not know are ignored rather than refused (they are not loaded).

A file of an older version is read through its migration: a field renamed since
(:attr:`Field.formerly`, :attr:`Field.since`) is read under its current name from its old one, the
values and their meaning unchanged. Versions:

* ``grasps`` 2: the gripper opening is ``opening`` (it was ``width``, easily taken for the contact
  distance, which is ``contact_width``); ``prediction_labels`` 2: the same for its ``opening``.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from grasplab_core.errors import InputError

HEADER = "__grasplab__"
"""The 0-d JSON entry of every ``.npz`` artefact: ``{"kind", "version", "attrs"}``."""


@dataclass(frozen=True)
class Field:
    """One array of a kind.

    Args:
        name: the entry's name.
        dtype: ``float`` (any float; integers accepted), ``int`` (integers or booleans), ``bool``
            (booleans, or integers 0 / 1), ``str`` (unicode).
        shape: per axis a dimension name (``"n"``: one row per grasp / sample) or a fixed length.
        required: the file must hold it.
        doc: what it is, with frame and unit.
        since: the kind's version that named it so.
        formerly: its name in files of a version older than ``since`` ("" when it is new there).
    """

    name: str
    dtype: str
    shape: tuple[str | int, ...]
    required: bool = False
    doc: str = ""
    since: int = 1
    formerly: str = ""


@dataclass(frozen=True)
class Kind:
    """A file kind: its fields, attributes (JSON values), version and the command that writes it."""

    name: str
    version: int
    fields: tuple[Field, ...]
    attrs: tuple[str, ...] = ()
    made_by: str = ""
    doc: str = ""
    suffix: str = ".npz"
    by_name: dict[str, Field] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "by_name", {f.name: f for f in self.fields})


def _f(name: str, dtype: str, shape: tuple[str | int, ...] = ("n",), required: bool = False, doc: str = "",
       since: int = 1, formerly: str = "") -> Field:
    return Field(name, dtype, shape, required, doc, since, formerly)


_POSE = ("n", 4, 4)
_RUN = ("checkpoint", "preset", "steps")
_SEARCH = ("search", "accept", "max_tries", "threshold", "pivot", "min_points")

KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("grasps", 2, (
        _f("cam_from_grasp", "float", _POSE, True, "Panda hand poses (ACRONYM hand frame) in the camera frame, m"),
        _f("opening", "float", required=True, doc="the gripper opening the grasp is tested with, m (not the contact "
           "distance: that is contact_width); 'width' before version 2", since=2, formerly="width"),
        _f("score", "float", required=True, doc="confidence, higher is better"),
        _f("contact_width", "float", doc="the predicted contact distance, m (Contact-GraspNet)"),
        _f("contact", "float", ("n", 3), doc="the predicted contact point, camera frame, m"),
        _f("rows", "float", ("n", 17), doc="the same grasps as GraspNet-1Billion rows"),
        _f("segment", "int", doc="segment of the local region the grasp was predicted in (0: whole scene)"),
        _f("points", "float", ("m", 3), doc="the point cloud predicted on, camera frame, m"),
        _f("point_labels", "int", ("m",), doc="segment of each point (0: none)"),
        _f("colliding", "bool", doc="a collision classifier's verdict (`models classify`)"),
    ), made_by="models predict", doc="grasps predicted on one frame"),
    Kind("graspnet_rows", 1, (
        _f("", "float", ("n", 17), True, "GraspNet-1Billion rows: score, width, height, depth, R (row-major), t, "
                                          "object id; camera frame, m"),
    ), made_by="models predict --graspnet-root", doc="graspnet-baseline's dump of one frame", suffix=".npy"),
    Kind("collision_scores", 1, (
        _f("label", "bool", required=True, doc="1 = colliding (the ground truth)"),
        _f("score", "float", required=True, doc="higher = colliding; >= 0.5 is the method's colliding decision"),
        _f("scene", "int", doc="scene index / id (per-scene bootstrap)"),
        _f("view", "int", doc="view of the views store (held-out COL samples)"),
        _f("grasp", "int", doc="row in the views store's view_grasps (held-out COL samples)"),
        _f("frame", "str", doc="frame key of labelled predictions"),
        _f("row", "int", doc="row in the frame's prediction file"),
        _f("raw", "float", doc="the analytic check's own score (MFCM, occlusion-aware)"),
    ), attrs=("method", *_RUN), made_by="models train / filter / classify-predictions",
        doc="a collision classifier's scores on labelled samples"),
    Kind("refinements", 1, (
        _f("label", "bool", required=True, doc="1 = colliding on the full meshes"),
        _f("original", "float", _POSE, True, "the proposal before refinement, camera frame"),
        _f("pose", "float", _POSE, True, "the refined proposal (the original where refinement failed), camera frame"),
        _f("attempted", "bool", required=True, doc="classified colliding, so refined"),
        _f("accepted", "bool", required=True, doc="a try the classifier calls valid was found"),
        _f("tries", "int", required=True, doc="the accepted try's number (max_tries when none)"),
        _f("classifier_score", "float", doc="the classifier's probability of the original"),
        _f("view", "int", doc="view of the views store (held-out COL samples)"),
        _f("grasp", "int", doc="row in the views store's view_grasps (held-out COL samples)"),
        _f("frame", "str", doc="frame key (labelled predictions)"),
        _f("row", "int", doc="row in the frame's prediction file (labelled predictions)"),
        _f("scene", "int", doc="scene id (labelled predictions)"),
    ), attrs=(*_SEARCH, *_RUN), made_by="models refine", doc="refined collision-classified proposals"),
    Kind("prediction_labels", 2, (
        _f("frame", "str", required=True, doc="the frame key"),
        _f("row", "int", required=True, doc="row in the frame's prediction file"),
        _f("scene", "int", required=True, doc="scene id"),
        _f("score", "float", required=True, doc="the prediction's score"),
        _f("opening", "float", required=True, doc="the prediction's gripper opening, m; 'width' before version 2",
           since=2, formerly="width"),
        _f("label", "bool", required=True, doc="1 = colliding (= colliding)"),
        _f("colliding", "bool", required=True, doc="the Panda mesh touches an object or the support"),
        _f("grasping", "bool", required=True, doc="object surface samples between the pads"),
        _f("success", "bool", required=True, doc="the AP protocol's grasp test"),
        _f("object", "int", required=True, doc="object the protocol assigns the grasp to (-1 none)"),
        _f("protocol_collision", "bool", required=True, doc="model or table points in the gripper"),
        _f("empty", "bool", required=True, doc="too few points between the fingers"),
        _f("min_mu", "float", required=True, doc="smallest friction coefficient in force closure (-1 none)"),
    ), attrs=("source", "settings"), made_by="evaluation label-predictions",
        doc="every predicted grasp labelled on the full meshes"),
    Kind("refinement_checks", 1, (
        _f("attempted", "bool", required=True, doc="refined (classified colliding)"),
        _f("accepted", "bool", required=True, doc="the refinement found a try"),
        _f("collision_free", "bool", required=True, doc="the refined pose is free on the full meshes"),
        _f("grasping", "bool", required=True, doc="the refined pose still has the object between the pads"),
        _f("original_colliding", "bool", doc="the original collided on the full meshes"),
        _f("label", "bool", doc="1 = colliding (the proposal's ground truth)"),
        _f("frame", "str", doc="frame key (labelled predictions)"),
        _f("classifier_score", "float", doc="the classifier's probability of the original"),
        _f("scene", "int", doc="scene id (labelled predictions)"),
        _f("row", "int", doc="row in the frame's prediction file (labelled predictions)"),
    ), attrs=(*_SEARCH, *_RUN), made_by="evaluation recheck", doc="refined proposals re-checked on the full meshes"),
)}


@dataclass
class Artefact:
    """A file read by :func:`read_artefact`: its arrays, attributes, kind and version."""

    path: Path
    kind: str
    version: int
    arrays: dict[str, np.ndarray]
    attrs: dict[str, Any]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def __contains__(self, name: object) -> bool:
        return name in self.arrays

    def get(self, name: str, default: Any = None) -> Any:
        return self.arrays.get(name, default)

    def __len__(self) -> int:
        """Rows (the ``n`` dimension)."""
        f = next(f for f in KINDS[self.kind].fields if f.required)
        return int(self.arrays[f.name].shape[0]) if f.name in self.arrays else 0


def _kind(kind: str) -> Kind:
    if kind not in KINDS:
        raise ValueError(f"unknown artefact kind {kind!r}; kinds: {sorted(KINDS)}")
    return KINDS[kind]


def _dtype_ok(f: Field, dtype: np.dtype) -> bool:
    return {"float": "fiu", "int": "iub", "bool": "biu", "str": "U"}[f.dtype].find(dtype.kind) >= 0


def _problems(k: Kind, shapes: Mapping[str, tuple[tuple[int, ...], np.dtype]], strict: bool,
              require: Sequence[str] | None = None) -> list[str]:
    """Structural problems of arrays ``{name: (shape, dtype)}`` against the kind (``require``: instead of
    the kind's required fields)."""
    out = []
    need = [f.name for f in k.fields if f.required] if require is None else list(require)
    missing = [n for n in need if n not in shapes]
    if missing:
        out.append(f"missing {missing}")
    if strict:
        unknown = sorted(set(shapes) - set(k.by_name))
        if unknown:
            out.append(f"unknown entries {unknown} (a {k.name} file holds {sorted(k.by_name)})")
    dims: dict[str, tuple[int, str]] = {}
    for name, (shape, dtype) in shapes.items():
        f = k.by_name.get(name)
        if f is None:
            continue
        if not _dtype_ok(f, dtype):
            out.append(f"{name or 'the array'} has dtype {dtype}, expected {f.dtype}")
        if len(shape) != len(f.shape):
            out.append(f"{name or 'the array'} has shape {tuple(shape)}, expected ({', '.join(map(str, f.shape))})")
            continue
        for got, want in zip(shape, f.shape, strict=True):
            if isinstance(want, int):
                if got != want:
                    out.append(f"{name or 'the array'} has shape {tuple(shape)}, expected "
                               f"({', '.join(map(str, f.shape))})")
                    break
            elif want in dims and dims[want][0] != got:
                out.append(f"{name} has {got} rows, {dims[want][1]} has {dims[want][0]}")
                break
            else:
                dims.setdefault(want, (got, name))
    return out


def _hint(k: Kind) -> str:
    return f"write it with `{k.made_by}`" if k.made_by else "write it again"


def _npy_header(f: Any) -> tuple[tuple[int, ...], np.dtype, int]:
    fmt = np.lib.format
    version = fmt.read_magic(f)
    read = {(1, 0): fmt.read_array_header_1_0, (2, 0): fmt.read_array_header_2_0}.get(version)
    if read is None:
        raise ValueError(f".npy format version {version} (1.0 and 2.0 are read)")
    shape, _fortran, dtype = read(f)
    return tuple(shape), dtype, f.tell()


def _members(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """``{name: (shape, dtype)}`` of an ``.npy`` (name '') or of every member of an ``.npz``, checking that
    every byte is there (the ``.npy`` size, the zip's CRCs) and that nothing holds Python objects."""
    if path.suffix == ".npy":
        size = path.stat().st_size
        with open(path, "rb") as f:
            shape, dtype, offset = _npy_header(f)
        if dtype.hasobject:
            raise ValueError("it holds Python objects (refused: loading them could run code)")
        need = offset + int(np.prod(shape)) * dtype.itemsize
        if size < need:
            raise ValueError(f"truncated: {size} bytes, its header promises {need}")
        return {"": (shape, dtype)}
    out = {}
    with zipfile.ZipFile(path) as z:
        bad = z.testzip()
        if bad is not None:
            raise ValueError(f"member {bad} fails its CRC check (damaged)")
        for info in z.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with z.open(info) as f:
                shape, dtype, _ = _npy_header(f)
            if dtype.hasobject:
                raise ValueError(f"{info.filename[:-4]} holds Python objects (refused: loading them could run code)")
            out[info.filename[:-4]] = (shape, dtype)
    return out


def _header(path: Path, members: dict[str, Any], k: Kind) -> tuple[int, dict[str, Any], bool]:
    """(version, attrs, has_header) of an ``.npz``; raises on another kind or a newer version."""
    if HEADER not in members:
        return 1, {}, False
    with np.load(path, allow_pickle=False) as z:
        raw = z[HEADER]
    try:
        h = json.loads(str(raw.item()))
        kind, version, attrs = h["kind"], int(h["version"]), h.get("attrs", {})
        assert isinstance(attrs, dict)
    except (ValueError, KeyError, TypeError, AssertionError) as e:
        raise InputError(f"{path}: its {HEADER} entry is damaged ({type(e).__name__}); {_hint(k)}") from None
    if kind != k.name:
        raise InputError(f"{path}: a {kind} file, not a {k.name} file (what this reads); "
                         f"give the file `{k.made_by}` wrote" if k.made_by else f"{path}: a {kind} file, not {k.name}")
    if version > k.version:
        raise InputError(f"{path}: {k.name} version {version}, this grasplab reads up to {k.version}: upgrade it")
    return version, attrs, True


def _migrate(k: Kind, version: int, shapes: dict[str, Any]) -> dict[str, str]:
    """Rename in place the entries of a file of an older ``version`` to the kind's current names;
    returns ``{current name: name in the file}`` of the renamed ones."""
    stored = {}
    for f in k.fields:
        if f.formerly and version < f.since and f.formerly in shapes and f.name not in shapes:
            shapes[f.name] = shapes.pop(f.formerly)
            stored[f.name] = f.formerly
    return stored


def _inspect(path: str | Path, k: Kind, require: Sequence[str] | None = None
             ) -> tuple[Path, dict[str, Any], int, dict[str, Any], bool, dict[str, str]]:
    path = Path(path)
    try:
        members = _members(path)
    except FileNotFoundError:
        raise InputError(f"{path}: missing; {_hint(k)}") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        first = (str(e).strip().splitlines() or [type(e).__name__])[0][:160]
        raise InputError(f"{path}: unreadable as a {k.name} file ({first}); {_hint(k)}") from None
    if k.suffix == ".npy":
        version, attrs, has = 1, {}, False
    else:
        version, attrs, has = _header(path, members, k)
        members.pop(HEADER, None)
    shapes = dict(members)
    stored = _migrate(k, version, shapes)
    if k.name == "graspnet_rows" and int(np.prod(shapes[""][0])) == 0:
        shapes[""] = ((0, 17), shapes[""][1])  # an empty dump of any shape: no grasps
    if not has:  # legacy / hand-written: 0-d entries named as attributes are attributes, unknowns are ignored
        for a in k.attrs:
            if a in shapes and shapes[a][0] == ():
                shapes.pop(a)
        shapes = {n: s for n, s in shapes.items() if n in k.by_name}
    problems = _problems(k, shapes, strict=has, require=require)
    if problems:
        raise InputError(f"{path}: not a valid {k.name} file: {'; '.join(problems)}; {_hint(k)}")
    return path, shapes, version, attrs, has, stored


def check_artefact(path: str | Path, kind: str) -> int:
    """Check a file of ``kind`` whole (CRCs, headers, names, dtypes, shapes) without loading its data.

    Returns:
        Its number of rows (the ``n`` dimension).

    Raises:
        InputError: one line naming the file, the problem and the command that writes the kind.
    """
    k = _kind(kind)
    _, shapes, _, _, _, _ = _inspect(path, k)
    first = next(f for f in k.fields if f.required)
    return int(shapes[first.name][0][0]) if first.name in shapes else 0


def read_artefact(path: str | Path, kind: str, fields: Sequence[str] | None = None,
                  require: Sequence[str] | None = None) -> Artefact:
    """Read a file of ``kind`` after checking it whole (see the module docstring).

    Args:
        path: the file.
        kind: one of :data:`KINDS`.
        fields: load only these arrays (all the file holds when None; absent optional ones are skipped).
        require: the fields this reader needs, instead of the kind's required ones (a reader that
            needs less, e.g. ``models classify`` proposals: poses only).

    Raises:
        InputError: one line naming the file, the problem and the command that writes the kind.
    """
    k = _kind(kind)
    path, shapes, version, attrs, has, stored = _inspect(path, k, require)
    names = [n for n in (shapes if fields is None else fields) if n in shapes]
    try:
        if k.suffix == ".npy":
            arrays = {"": np.load(path, allow_pickle=False).reshape(shapes[""][0])}
        else:
            with np.load(path, allow_pickle=False) as z:
                arrays = {n: z[stored.get(n, n)] for n in names}
                if not has:
                    attrs = {a: z[a].item() for a in k.attrs if a in z.files and z[a].ndim == 0}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise InputError(f"{path}: unreadable ({type(e).__name__}: {str(e)[:120]}); {_hint(k)}") from None
    for n, a in arrays.items():
        if k.by_name[n].dtype == "bool" and a.dtype.kind in "iu" and a.size and not np.isin(a, (0, 1)).all():
            raise InputError(f"{path}: {n} holds values other than 0 and 1; {_hint(k)}")
    return Artefact(path, k.name, version, arrays, dict(attrs))


def _json_value(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    return v


def write_artefact(path: str | Path, kind: str, arrays: Mapping[str, Any], **attrs: Any) -> Path:
    """Write a file of ``kind`` atomically after validating it (see the module docstring).

    Args:
        path: the file (its folder is created).
        kind: one of :data:`KINDS`.
        arrays: the kind's fields (``graspnet_rows``: ``{"": rows}``); optional ones may be left out.
        attrs: the kind's attributes (JSON values: strings, numbers, booleans, None, lists, dicts).

    Raises:
        InputError: the arrays do not fit the kind, an attribute is unknown, or the folder is unwritable.
    """
    k = _kind(kind)
    path = Path(path)
    arr = {n: np.asarray(v) for n, v in arrays.items()}
    for n, a in arr.items():
        if a.dtype.hasobject:
            raise InputError(f"{path}: {n} holds Python objects; a {k.name} file holds numbers and strings")
    problems = _problems(k, {n: (a.shape, a.dtype) for n, a in arr.items()}, strict=True)
    unknown = sorted(set(attrs) - set(k.attrs))
    if unknown:
        problems.append(f"unknown attributes {unknown} (a {k.name} file has {list(k.attrs)})")
    if problems:
        raise InputError(f"refusing to write {path}, not a valid {k.name} file: {'; '.join(problems)}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{path}: cannot write there ({e.strerror}); choose a writable folder") from None
    from grasplab_core.files import atomic_path

    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as f:  # the temporary file is removed on any error
            if k.suffix == ".npy":
                np.save(f, arr[""], allow_pickle=False)
            else:
                header = json.dumps({"kind": k.name, "version": k.version,
                                     "attrs": {a: _json_value(v) for a, v in attrs.items()}}, default=str)
                np.savez(f, **arr, **{HEADER: np.array(header)})
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:
        raise InputError(f"{path}: cannot write there ({e.strerror}); choose a writable folder") from None
    return path


def spec_as_markdown() -> str:
    """The kinds as Markdown tables (docs/schema.md, after the stores' tables)."""
    lines = ["## Files besides the stores", "",
             "Generated from `grasplab_core.artefacts` (`make docs`): every `.npz` carries the 0-d JSON entry "
             f"`{HEADER}` (`kind`, `version`, `attrs`); `graspnet_rows` is GraspNet-1Billion's own `.npy`. A file of an "
             "older version (or without the header: version 1) is read through its migration: a field renamed since "
             "(its meaning says its name 'before version N') is read under its current name, values and meaning "
             "unchanged; a newer version is refused (upgrade).", ""]
    for k in KINDS.values():
        lines += [f"### `{k.name}` (version {k.version}, `{k.suffix}`)", "", f"{k.doc}; written by `{k.made_by}`.", "",
                  "| entry | dtype | shape | required | meaning |", "|---|---|---|---|---|"]
        for f in k.fields:
            lines.append(f"| `{f.name or '(the array)'}` | {f.dtype} | ({', '.join(map(str, f.shape))}) | "
                         f"{'yes' if f.required else ''} | {f.doc} |")
        if k.attrs:
            lines += ["", "Attributes: " + ", ".join(f"`{a}`" for a in k.attrs) + "."]
        lines.append("")
    return "\n".join(lines)
