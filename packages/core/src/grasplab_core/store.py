"""Write, open and validate grasplab stores (Zarr v3 groups laid out as in :mod:`grasplab_core.spec`).

Writing is atomic: a :class:`StoreWriter` writes under a hidden temporary name next to the target
and renames it into place on :meth:`StoreWriter.commit`, after validating it. A store that exists
under its final name is therefore always complete. One process writes a store at a time
(:mod:`grasplab_core.lock`); a writer that finds the leftovers of a killed one removes them.

Every chunk carries a crc32c checksum and the commit records a manifest of every file with its
size and hash, and a content digest (:mod:`grasplab_core.integrity`): :func:`open_store` refuses
a store with a missing, resized or added file, reads of damaged chunks raise
:class:`~grasplab_core.errors.StoreError`, and :func:`validate_store` hashes every byte and checks
the stores it was built from.

Example:
    >>> with StoreWriter(path, "library") as w:          # doctest: +SKIP
    ...     w.append("objects", name=[...], ...)
    ...     w.commit()
    >>> store = open_store(path, kind="library")         # doctest: +SKIP
    >>> store["objects"]["mass"][:]                       # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import uuid
import warnings
from collections.abc import Collection, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import zarr

from grasplab_core import integrity, lock
from grasplab_core.errors import SchemaVersionError, StoreError
from grasplab_core.integrity import MANIFEST_ATTR, CheckedArray, with_checksum
from grasplab_core.spec import GROUPS, KINDS, RAGGED, ArraySpec, chunk_rows, stored_name, stored_names
from grasplab_core.version import SCHEMA_VERSION, check_compatible

ATTR = "grasplab"
"""Root attribute holding the store header."""


def _command() -> str:
    """The command line of this process (recorded in headers: the command that rebuilds a store)."""
    return " ".join([Path(sys.argv[0]).name, *sys.argv[1:]])[:1000]


def _seal(root: zarr.Group, tmp: Path, header: dict[str, Any], external: Collection[str] = ()) -> None:
    """Hash every file of the finished temporary store and write the complete header with its
    manifest and content digest (one write of the root ``zarr.json``)."""
    header = json.loads(json.dumps({**header, "complete": True}, default=json_default))
    for ref in (header.get("references") or {}).values():  # also where the input is from here: a moved tree still reads
        if isinstance(ref, dict) and ref.get("path") and "://" not in str(ref["path"]):
            ref["relative"] = os.path.relpath(Path(ref["path"]).resolve(), tmp.parent.resolve())
    manifest = integrity.build_manifest(tmp, external)
    header["content_digest"] = integrity.content_digest(header, manifest)
    root.attrs.update({ATTR: header, MANIFEST_ATTR: manifest})


def _remove_leftovers(path: Path) -> None:
    """Remove the temporary stores of killed writers of ``path`` (called with its lock held)."""
    for p in path.parent.glob(f".tmp-{path.name}-*"):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


def _coerce(spec: ArraySpec, value: Any, group: str) -> np.ndarray:
    if spec.dtype == "str":
        arr = np.asarray(value, dtype=np.dtypes.StringDType())
    else:
        arr = np.asarray(value)
        if arr.dtype.kind == "f" and spec.np_dtype.kind in "iub":
            raise StoreError(f"{group}/{spec.name}: got floats for a {spec.dtype} array")
        arr = arr.astype(spec.np_dtype, copy=False)
    return arr


def _prepare_rows(group: str, arrays: Mapping[str, Any], dims: Mapping[str, int],
                  require_all: bool = True) -> tuple[dict[str, np.ndarray], int]:
    """Check names, dtypes, trailing shapes and equal lengths of rows for ``group``.

    Returns:
        the coerced arrays and their common length.
    """
    gspec = GROUPS[group]
    unknown = set(arrays) - set(gspec.by_name)
    if unknown:
        raise StoreError(f"{group}: unknown arrays {sorted(unknown)}; known: {sorted(gspec.by_name)}")
    missing = [a.name for a in gspec.arrays if a.required and a.name not in arrays]
    if missing and require_all:
        raise StoreError(f"{group}: missing required arrays {missing}")
    n = None
    coerced = {}
    for name, value in arrays.items():
        spec = gspec.by_name[name]
        arr = _coerce(spec, value, group)
        try:
            trailing = spec.trailing_shape(dims)
        except KeyError as e:
            raise StoreError(f"{group}/{name}: dimension {e.args[0]!r} not given in dims") from None
        if arr.shape[1:] != trailing:
            raise StoreError(f"{group}/{name}: rows have shape {arr.shape[1:]}, expected {trailing}")
        if n is None:
            n = arr.shape[0]
        elif arr.shape[0] != n:
            raise StoreError(f"{group}: arrays have different lengths ({name} has {arr.shape[0]}, others {n})")
        coerced[name] = arr
    return coerced, int(n or 0)


class StoreWriter:
    """Build a store of one kind, then commit it atomically.

    Args:
        path: final path of the store (a ``.zarr`` folder).
        kind: one of :data:`grasplab_core.spec.KINDS`.
        dims: values of the letter dimensions (``{"H": 480, "W": 640, "N": 20000}``).
        attrs: extra JSON-serialisable metadata (config, provenance, reports) kept in the header;
            ``references`` = ``{role: reference(path)}`` names the stores it was built from.
        overwrite: replace an existing complete store at ``path`` on commit.
        external: files outside the store it depends on, relative to its parent folder (a
            library's meshes); their sizes and hashes go into the manifest.

    Raises:
        StoreError: when ``path`` holds a complete store and ``overwrite`` is false, when another
            process is writing it, or when the parent folder cannot be written.
    """

    def __init__(self, path: str | Path, kind: str, dims: Mapping[str, int] | None = None,
                 attrs: Mapping[str, Any] | None = None, overwrite: bool = False,
                 external: Collection[str] = ()) -> None:
        if is_url(path):
            raise StoreError(f"{path}: stores are written to a local folder (an atomic rename needs one); write it "
                             "locally, then copy the folder to the object store (e.g. `aws s3 sync`); readers open URLs")
        if kind not in KINDS:
            raise StoreError(f"unknown store kind {kind!r}; expected one of {sorted(KINDS)}")
        self.path = Path(path)
        self.kind = kind
        self.dims = {k: int(v) for k, v in (dims or {}).items()}
        self.attrs = dict(attrs or {})
        self.overwrite = overwrite
        self.external = list(external)
        if self.path.exists() and not overwrite:
            raise StoreError(f"{self.path} already exists; pass overwrite (--overwrite) or remove it")
        lock.acquire(self.path)
        self._locked = True
        try:
            _remove_leftovers(self.path)
            self.tmp = self.path.with_name(f".tmp-{self.path.name}-{uuid.uuid4().hex[:8]}")
            self.root = zarr.open_group(str(self.tmp), mode="w", zarr_format=3)
        except OSError as e:
            self._unlock()
            raise StoreError(f"cannot write {self.path}: {e.strerror or e}; choose a writable --out") from None
        self._buffers: dict[str, dict[str, list[np.ndarray]]] = {g: {} for g in KINDS[kind]}
        self._rows: dict[str, int] = dict.fromkeys(KINDS[kind], 0)
        self._buffered: dict[str, int] = dict.fromkeys(KINDS[kind], 0)
        self._arrays: dict[str, dict[str, zarr.Array]] = {g: {} for g in KINDS[kind]}
        self._optional_seen: dict[str, set[str] | None] = dict.fromkeys(KINDS[kind])
        self._committed = False
        for g in KINDS[kind]:
            self.root.create_group(g)

    def __enter__(self) -> StoreWriter:
        return self

    def _unlock(self) -> None:
        if self._locked:
            self._locked = False
            lock.release(self.path)

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if not self._committed:
            self.abort()

    def rows(self, group: str) -> int:
        """Rows appended so far to ``group``."""
        return self._rows[group] + self._buffered[group]

    def append(self, group: str, **arrays: Any) -> None:
        """Append rows to ``group``; every required array must be given, all with the same length.

        Raises:
            StoreError: on an unknown group or array, a missing required array, a wrong trailing
                shape or unequal lengths.
        """
        if group not in self._buffers:
            raise StoreError(f"group {group!r} is not part of a {self.kind!r} store ({KINDS[self.kind]})")
        optional = {n for n in arrays if n in GROUPS[group].by_name and not GROUPS[group].by_name[n].required}
        seen = self._optional_seen[group]
        if seen is None:
            self._optional_seen[group] = optional
        elif seen != optional:
            raise StoreError(f"{group}: optional arrays must be given on every append ({sorted(seen)} vs {sorted(optional)})")
        coerced, n = _prepare_rows(group, arrays, self.dims)
        for name, arr in coerced.items():
            self._buffers[group].setdefault(name, []).append(arr)
        self._buffered[group] += int(n or 0)
        if self._buffered[group] >= GROUPS[group].chunk_rows:
            self._flush(group)

    def _flush(self, group: str) -> None:
        gspec = GROUPS[group]
        bufs = self._buffers[group]
        if not bufs or self._buffered[group] == 0:
            return
        for name, parts in bufs.items():
            data = np.concatenate(parts, axis=0) if len(parts) > 1 else parts[0]
            arr = self._arrays[group].get(name)
            if arr is None:
                spec = gspec.by_name[name]
                chunks = (chunk_rows(group, name), *data.shape[1:])
                arr = self.root[group].create_array(
                    name, shape=(0, *data.shape[1:]), dtype=spec.np_dtype if spec.dtype == "str" else data.dtype,
                    chunks=chunks, compressors=with_checksum(),
                    attributes={"unit": spec.unit, "frame": spec.frame, "doc": spec.doc})
                self._arrays[group][name] = arr
            arr.append(data, axis=0)
        self._rows[group] += self._buffered[group]
        self._buffered[group] = 0
        self._buffers[group] = {}

    def _ensure_arrays(self, group: str) -> None:
        """Create empty arrays for a group that received no rows."""
        gspec = GROUPS[group]
        for spec in gspec.arrays:
            if spec.name in self._arrays[group] or not spec.required:
                continue
            trailing = spec.trailing_shape(self.dims) if all(
                not isinstance(d, str) or d in self.dims for d in spec.shape) else tuple(0 for _ in spec.shape)
            self._arrays[group][spec.name] = self.root[group].create_array(
                spec.name, shape=(0, *trailing), dtype=spec.np_dtype,
                chunks=(chunk_rows(group, spec.name), *[max(1, t) for t in trailing]), compressors=with_checksum(),
                attributes={"unit": spec.unit, "frame": spec.frame, "doc": spec.doc})

    def commit(self) -> Path:
        """Flush, validate, mark complete and move the store to its final path.

        Returns:
            The final path.

        Raises:
            StoreError: when validation finds problems (the temporary store is removed).
        """
        for g in self._buffers:
            self._flush(g)
            self._ensure_arrays(g)
        header = {
            "schema_version": SCHEMA_VERSION,
            "kind": self.kind,
            "dims": self.dims,
            "complete": False,
            "counts": dict(self._rows),
            "command": _command(),
            **self.attrs,
        }
        self.root.attrs[ATTR] = json.loads(json.dumps(header, default=json_default))
        problems = validate_store(self.tmp, allow_incomplete=True, references=False)
        if problems:
            self.abort()
            raise StoreError(f"refusing to write {self.path}, it would be invalid:\n  " + "\n  ".join(problems))
        try:
            _seal(self.root, self.tmp, header, self.external)
        except StoreError:
            self.abort()
            raise
        if self.path.exists():
            shutil.rmtree(self.path)
        self.tmp.rename(self.path)
        self._committed = True
        self._unlock()
        return self.path

    def abort(self) -> None:
        """Remove the temporary store (nothing is left half-written) and release the lock."""
        shutil.rmtree(self.tmp, ignore_errors=True)
        self._committed = True
        self._unlock()


PARTIAL_SUFFIX = ".partial"
_FAST_ZSTD = zarr.codecs.ZstdCodec(level=1)  # preallocated (image-sized) arrays: same ratio, faster than level 3
# Float images: LZ4 after byte shuffle. On rendered 640 x 480 depth it is both faster and smaller
# than zstd level 1: 0.78 vs 1.13 ms and 131 vs 150 kB per view noise-free, 0.93 vs 2.09 ms and
# 346 vs 473 kB with depth noise. Points and integer arrays compress better with zstd.
_FAST_CODECS = {("views", "depth"): zarr.codecs.BloscCodec(cname="lz4", clevel=5, shuffle="shuffle", typesize=4)}
# Preallocated rows are always written whole, so the scan for chunks that equal the fill value is
# only a cost: RegionWriter.write skips it (write_empty_chunks).
CODEC_BATCH_CHUNKS: int | None = None  # chunks per codec batch in RegionWriter.write / append (None: every chunk of the call)


class RegionWriter:
    """A store filled in place by several processes at once, then committed atomically.

    Groups of known length (``rows``) are allocated up front; each writer fills whole chunks of
    them with :meth:`write` (chunks run along the leading axis, so writers of disjoint,
    chunk-aligned row ranges never touch the same chunk file). Groups of unknown length (ragged
    children) are written once, whole, with :meth:`set_group`. Everything lives under
    ``<path>.partial`` until :meth:`commit` validates it and renames it to ``path``; an
    interrupted run leaves the partial store, which the next ``RegionWriter`` with the same
    layout reopens (resume), never a half-written store under the final name.

    Args:
        path: final store path.
        kind, dims, attrs: as for :class:`StoreWriter`.
        rows: leading length of each preallocated group, e.g. ``{"views": 4000}``.
        optional: optional arrays to allocate per group, e.g. ``{"views": ["point_features"]}``.
        shard_rows: rows per shard file of a preallocated group's one-row-chunk arrays, e.g.
            ``{"views": 16}`` (Zarr sharding: one file holds 16 views' chunks, each still read on
            its own). Writers then fill whole shards: set it to the rows one writer writes.
        overwrite: replace an existing complete store at ``path`` on commit.

    The creating process holds the store's lock until :meth:`commit` (or :meth:`release`); the
    worker processes that :meth:`open` it to fill rows do not lock.

    Raises:
        StoreError: ``path`` exists (without ``overwrite``), another process is writing it, or a
            partial store of another layout is in the way.
    """

    def __init__(self, path: str | Path, kind: str, dims: Mapping[str, int], rows: Mapping[str, int],
                 attrs: Mapping[str, Any] | None = None, optional: Mapping[str, list[str]] | None = None,
                 overwrite: bool = False, shard_rows: Mapping[str, int] | None = None, _worker: bool = False) -> None:
        if is_url(path):
            raise StoreError(f"{path}: stores are written to a local folder (resumable writes need one); write it "
                             "locally, then copy the folder to the object store; readers open URLs")
        if kind not in KINDS:
            raise StoreError(f"unknown store kind {kind!r}; expected one of {sorted(KINDS)}")
        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.kind = kind
        self.dims = {k: int(v) for k, v in dims.items()}
        self.attrs = dict(attrs or {})
        self.overwrite = overwrite
        layout = {"kind": kind, "dims": self.dims, "rows": {k: int(v) for k, v in rows.items()},
                  "optional": {k: sorted(v) for k, v in (optional or {}).items()},
                  "shard_rows": {k: int(v) for k, v in (shard_rows or {}).items()}}
        if self.path.exists() and not overwrite:
            raise StoreError(f"{self.path} already exists; pass overwrite (--overwrite) or remove it")
        self._locked = False
        if not _worker:
            lock.acquire(self.path)
            self._locked = True
        try:
            self._open_partial(layout, _worker)
        except BaseException:
            self.release()
            raise
        self.rows = layout["rows"]
        self.layout = layout
        self._appended: set[str] = set()

    def _open_partial(self, layout: dict[str, Any], worker: bool) -> None:
        """Reopen the partial store of the same layout (resume), or create it."""
        root = None
        if self.tmp.exists():
            try:
                root = zarr.open_group(str(self.tmp), mode="r+")
                old = root.attrs.get(ATTR, {}).get("layout")
                if root.attrs.get(ATTR, {}).get("schema_version") != SCHEMA_VERSION:
                    root, old = None, None  # begun by another grasplab (array names may differ): start over
            except Exception:  # noqa: BLE001 - a partial store whose root metadata a kill cut short
                root, old = None, None
            if root is None:
                if worker:
                    raise StoreError(f"{self.tmp}: the partial store cannot be opened; rerun the command")
                shutil.rmtree(self.tmp, ignore_errors=True)  # nothing in it can be trusted: start over
            elif old != layout:
                raise StoreError(f"{self.tmp} is an interrupted write of another layout ({old} vs {layout}); "
                                 "remove it or rerun with the original options")
        if root is not None:
            self.root = root
            self.resumed = True
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.root = zarr.open_group(str(self.tmp), mode="w", zarr_format=3)
        except OSError as e:
            raise StoreError(f"cannot write {self.path}: {e.strerror or e}; choose a writable --out") from None
        rows = layout["rows"]
        for g in KINDS[self.kind]:
            zg = self.root.create_group(g)
            if g not in rows:
                continue
            for spec in GROUPS[g].arrays:
                if not spec.required and spec.name not in layout["optional"].get(g, []):
                    continue
                trailing = spec.trailing_shape(self.dims)
                shard = _shard(layout, g, spec.name)
                zg.create_array(spec.name, shape=(int(rows[g]), *trailing), dtype=spec.np_dtype,
                                chunks=(chunk_rows(g, spec.name), *trailing), fill_value=_fill(spec),
                                shards=(shard, *trailing) if shard else None,
                                compressors=with_checksum(_FAST_CODECS.get((g, spec.name), _FAST_ZSTD)),
                                attributes={"unit": spec.unit, "frame": spec.frame, "doc": spec.doc})
        self.root.attrs[ATTR] = {"schema_version": SCHEMA_VERSION, "kind": self.kind, "dims": self.dims,
                                 "complete": False, "layout": layout}
        self.resumed = False

    def release(self) -> None:
        """Release the store's lock without committing (the partial store stays for a resume)."""
        if getattr(self, "_locked", False):
            self._locked = False
            lock.release(self.path)

    def _unwritten(self) -> list[str]:
        """Preallocated arrays with chunk (shard) files that no writer wrote: zarr would read them as
        fill values, so they are refused at commit."""
        out = []
        for g in self.rows:
            for name, arr in self.root[g].arrays():  # type: ignore[union-attr]
                outer = arr.shards or arr.chunks
                want = int(np.prod([-(-n // c) for n, c in zip(arr.shape, outer, strict=True)])) if arr.size else 0
                have = sum(1 for f in (self.tmp / g / name / "c").rglob("*") if f.is_file()) \
                    if (self.tmp / g / name / "c").exists() else 0
                if have < want:
                    out.append(f"{g}/{name}: {want - have} of its {want} chunk files were never written")
        return out

    @classmethod
    def open(cls, path: str | Path) -> RegionWriter:
        """Reopen the partial store of ``path`` (in a worker process) for :meth:`write`."""
        tmp = Path(path).with_name(Path(path).name + PARTIAL_SUFFIX)
        if not tmp.exists():
            raise StoreError(f"{tmp}: no partial store to write into (create it with RegionWriter first)")
        layout = zarr.open_group(str(tmp), mode="r").attrs[ATTR]["layout"]
        return cls(path, layout["kind"], layout["dims"], layout["rows"], optional=layout["optional"], overwrite=True,
                   shard_rows=layout.get("shard_rows"), _worker=True)

    def write(self, group: str, start: int, **arrays: Any) -> None:
        """Write rows ``start : start + n`` of a preallocated group (chunk-aligned).

        Raises:
            StoreError: unknown or missing arrays, wrong shapes, rows out of range, or a range that
                would share a chunk with another writer.
        """
        if group not in self.rows:
            raise StoreError(f"group {group!r} is not preallocated here (preallocated: {sorted(self.rows)})")
        coerced, n = _prepare_rows(group, arrays, self.dims, require_all=False)
        total = self.rows[group]
        stop = start + n
        if start < 0 or stop > total:
            raise StoreError(f"{group}: rows {start}:{stop} outside 0:{total}")
        for name in coerced:
            chunk = _shard(self.layout, group, name) or chunk_rows(group, name)
            if start % chunk or (stop % chunk and stop != total):
                raise StoreError(f"{group}/{name}: rows {start}:{stop} are not aligned to its chunks (shards) of {chunk} rows")
        # runtime config, taken when an array is opened: every written chunk goes through the codecs
        # in one batch (zarr's default of one chunk per batch costs an asyncio round per chunk,
        # more than the codecs themselves on a 16-view shard)
        batch = max(1, n if CODEC_BATCH_CHUNKS is None else CODEC_BATCH_CHUNKS)  # n rows: at least their chunks
        with zarr.config.set({"array.write_empty_chunks": True, "codec_pipeline.batch_size": batch}):
            zg = self.root[group]
            for name, arr in coerced.items():
                if name not in zg:
                    raise StoreError(f"{group}/{name}: not allocated (optional arrays must be named at creation)")
                zg[name][start:stop] = arr  # type: ignore[index]

    def append(self, group: str, **arrays: Any) -> None:
        """Append rows to a group that was not preallocated (a ragged child), from this process only.

        The first append of a writer clears what an interrupted run may have left in the group,
        so a resumed run rebuilds it from the start.
        """
        if group in self.rows:
            raise StoreError(f"group {group!r} is preallocated; use write()")
        coerced, n = _prepare_rows(group, arrays, self.dims)
        gspec = GROUPS[group]
        zg = self.root[group]
        fresh = group not in self._appended
        self._appended.add(group)
        batch = max(1, -(-n // chunk_rows(group, next(iter(coerced)))) if coerced else 1)  # as in write()
        with zarr.config.set({"array.write_empty_chunks": True,  # every appended chunk is data: no fill-value scan
                              "codec_pipeline.batch_size": batch if CODEC_BATCH_CHUNKS is None else CODEC_BATCH_CHUNKS}):
            for name, arr in coerced.items():
                spec = gspec.by_name[name]
                if fresh and name in zg:
                    del zg[name]
                if name not in zg:
                    zg.create_array(name, shape=(0, *arr.shape[1:]), dtype=spec.np_dtype,
                                    chunks=(chunk_rows(group, name), *arr.shape[1:]),
                                    compressors=with_checksum(_FAST_ZSTD),
                                    attributes={"unit": spec.unit, "frame": spec.frame, "doc": spec.doc})
                zg[name].append(arr, axis=0)  # type: ignore[union-attr]

    def commit(self, attrs: Mapping[str, Any] | None = None) -> Path:
        """Validate, mark complete and rename to the final path; returns it.

        Raises:
            StoreError: when validation finds problems (the partial store is kept for inspection).
        """
        for g in KINDS[self.kind]:
            if g in self.rows or any(True for _ in self.root[g].arrays()):
                continue
            gspec = GROUPS[g]
            for spec in gspec.arrays:
                if spec.required:
                    trailing = spec.trailing_shape(self.dims)
                    self.root[g].create_array(spec.name, shape=(0, *trailing), dtype=spec.np_dtype,
                                              chunks=(chunk_rows(g, spec.name), *[max(1, t) for t in trailing]),
                                              compressors=with_checksum())
        header = {"schema_version": SCHEMA_VERSION, "kind": self.kind, "dims": self.dims, "complete": False,
                  "counts": {g: _group_len(self.root[g]) for g in KINDS[self.kind]}, "command": _command(),
                  **self.attrs, **(attrs or {})}
        header["layout"] = self.root.attrs[ATTR]["layout"]
        self.root.attrs[ATTR] = json.loads(json.dumps(header, default=json_default))
        # structure, lengths and ragged offsets of everything, but not the data of the one-row-chunk
        # arrays the workers filled (decoding every view again costs about 5% of rendering it, and
        # runs on one core after the parallel part: `datagen validate` reads them all)
        problems = self._unwritten() + validate_store(self.tmp, allow_incomplete=True, references=False, read_data=[
            f"{g}/{spec.name}" for g in KINDS[self.kind] for spec in GROUPS[g].arrays
            if not (g in self.rows and chunk_rows(g, spec.name) == 1)])
        if problems:
            raise StoreError(f"refusing to commit {self.path}, it would be invalid:\n  " + "\n  ".join(problems))
        _seal(self.root, self.tmp, header)
        if self.path.exists():
            shutil.rmtree(self.path)
        self.tmp.rename(self.path)
        self.release()
        return self.path


def _shard(layout: Mapping[str, Any], group: str, name: str) -> int | None:
    """Rows per shard of ``group/name`` in a RegionWriter layout (None: not sharded). Only arrays
    of one-row chunks are sharded (the per-view images and points)."""
    rows = layout.get("shard_rows", {}).get(group)
    return int(rows) if rows and rows > 1 and chunk_rows(group, name) == 1 else None


def _group_len(zg: Any) -> int:
    for _, a in zg.arrays():
        return int(a.shape[0])
    return 0


def _fill(spec: ArraySpec) -> Any:
    if spec.dtype == "str":
        return ""
    return np.zeros((), spec.np_dtype).item()


def json_default(o: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays and paths (stores' headers, reports)."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")


class Group(Mapping[str, CheckedArray]):
    """Read-only view of one group: a mapping array name -> lazy array whose reads are checked
    (:class:`~grasplab_core.integrity.CheckedArray`).

    ``stored``: ``{name: name in the store}`` for a store of an older schema
    (:func:`grasplab_core.spec.stored_names`): its renamed arrays are read under their current names.
    """

    def __init__(self, zgroup: zarr.Group, name: str, where: str = "", hint: str = "",
                 stored: Mapping[str, str] | None = None) -> None:
        self._g = zgroup
        self.name = name
        where = where or str(zgroup.store_path)
        try:
            arrays = dict(zgroup.arrays())
        except Exception as e:  # noqa: BLE001 - a damaged zarr.json of one of its arrays
            raise StoreError(f"{where}/{name}: its array metadata cannot be read ({type(e).__name__}: {e}); the "
                             f"store is damaged: {hint or 'rebuild it'}") from None
        current = {old: new for new, old in (stored or {}).items() if old != new and old in arrays}
        self._arrays: dict[str, CheckedArray] = {
            current.get(k, k): CheckedArray(v, f"{where}/{name}/{k}", hint or "rebuild it") for k, v in arrays.items()}
        self._names = sorted(self._arrays)

    def __getitem__(self, key: str) -> CheckedArray:
        if key not in self._arrays:
            raise KeyError(f"{self.name}/{key} is not in this store (has {self._names})")
        return self._arrays[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def strings(self, key: str, rows: slice = slice(None)) -> list[str]:
        """A ``str`` array (or its ``rows``) as a list of Python strings."""
        return [str(x) for x in self[key][rows].tolist()]

    @property
    def n_rows(self) -> int:
        """Length of the leading axis."""
        return int(self._arrays[self._names[0]].shape[0]) if self._names else 0


class Store:
    """An opened, version-checked, complete store.

    Attributes:
        path: store folder.
        kind: store kind.
        header: the root ``grasplab`` attribute (schema version, dims, counts, config, ...).
        verified: whether its files were checked against its manifest when opened (schema >= 1.2).
    """

    def __init__(self, path: Path, root: zarr.Group, header: dict[str, Any], verified: bool = False) -> None:
        self.path = path
        self.root = root
        self.header = header
        self.verified = verified
        self.kind: str = header["kind"]
        self.dims: dict[str, int] = header.get("dims", {})
        self._groups: dict[str, Group] = {}  # a complete store is read-only: groups, arrays, ends are cached
        self._ends: dict[tuple[str, str], np.ndarray] = {}

    def __getitem__(self, group: str) -> Group:
        if group not in self._groups:
            if group not in self.root:
                raise KeyError(f"group {group!r} is not in {self.path} (kind {self.kind!r})")
            stored = stored_names(group, str(self.header["schema_version"])) if group in GROUPS else None
            self._groups[group] = Group(self.root[group], group, str(self.path),  # type: ignore[arg-type]
                                        integrity.rebuild_hint(self.header), stored)
        return self._groups[group]

    def __contains__(self, group: str) -> bool:
        return group in self.root

    def n(self, group: str) -> int:
        """Rows in ``group``."""
        return self[group].n_rows

    def ends(self, parent: str, ends: str) -> np.ndarray:
        """The ``(n_parent,) int64`` end offsets of a ragged relation (read once, then cached)."""
        key = (parent, ends)
        if key not in self._ends:
            self._ends[key] = np.asarray(self[parent][ends][:], dtype=np.int64)
            self._ends[key].flags.writeable = False
        return self._ends[key]

    def child_slice(self, parent: str, ends: str, i: int | slice) -> slice:
        """Rows of the child group that belong to parent row ``i`` (or to the parent rows of a
        step-1 slice ``i``, e.g. the scenes of one render task)."""
        e = self.ends(parent, ends)
        lo, hi = (i, i + 1) if not isinstance(i, slice) else i.indices(len(e))[:2]
        if hi <= lo:
            return slice(0, 0)
        return slice(int(e[lo - 1]) if lo > 0 else 0, int(e[hi - 1]))


def is_url(path: str | Path) -> bool:
    """Whether ``path`` is an fsspec URL (``s3://``, ``gs://``, ``https://``, ``memory://``...)."""
    return isinstance(path, str) and "://" in path


def store_location(path: str | Path) -> str | Path:
    """A local path as :class:`Path`, an fsspec URL unchanged (readers accept both)."""
    return path if is_url(path) else Path(path)


def _root_attrs(path: str | Path) -> tuple[zarr.Group, dict[str, Any]]:
    """The root group of a store and its attributes, with one-line errors for what can go wrong."""
    path = store_location(path)
    if isinstance(path, Path):
        if not path.exists():
            raise StoreError(f"{path} does not exist")
        meta = path / "zarr.json"
        if path.is_dir() and meta.is_file():
            try:
                json.loads(meta.read_bytes())
            except (ValueError, OSError) as e:
                raise StoreError(f"{meta} is damaged (not valid JSON: {str(e)[:80]}); the store cannot be read, "
                                 "rebuild it with the command that made it") from None
    try:
        root = zarr.open_group(str(path), mode="r")
        attrs = dict(root.attrs)
    except Exception:  # noqa: BLE001 - zarr raises several types for a non-store folder
        raise StoreError(f"{path} is not a Zarr store (or cannot be reached); expected a store written by "
                         "`datagen`") from None
    return root, attrs


def read_header(path: str | Path) -> dict[str, Any]:
    """Read the root header of a store without any checks beyond it being a grasplab store.

    ``path`` may be a local folder or any fsspec URL zarr can open (``s3://bucket/views.zarr``
    with s3fs installed, ``gs://``, ``https://``, ``memory://``): stores are written locally
    (atomic rename) and may be copied to an object store to be read from there.

    Raises:
        StoreError: when the path is missing or not a grasplab store.
    """
    _, attrs = _root_attrs(path)
    header = attrs.get(ATTR)
    if not isinstance(header, dict) or "schema_version" not in header:
        raise StoreError(f"{path} is a Zarr store but not a grasplab store (no '{ATTR}' header)")
    return dict(header)


def reference(path: str | Path) -> dict[str, Any]:
    """``{"path", "content_digest", "kind"}`` of a complete store, for the ``references`` of a store built from it."""
    h = read_header(path)
    return {"path": str(Path(path).resolve()) if not (isinstance(path, str) and "://" in path) else path,
            "content_digest": h.get("content_digest"), "kind": h.get("kind")}


def data_digest(path: str | Path) -> str:
    """The digest of a finished store's data alone (:func:`grasplab_core.integrity.data_digest`): equal for
    two runs that wrote the same arrays, though their headers (command, timings, paths) differ.

    Raises:
        StoreError: the store is missing, unfinished, or carries no manifest (schema < 1.2).
    """
    header = read_header(path)
    manifest = _root_attrs(path)[1].get(integrity.MANIFEST_ATTR)
    if not header.get("complete") or not isinstance(manifest, dict):
        raise StoreError(f"{path}: no manifest of a finished store (schema {header.get('schema_version')}); "
                         f"{integrity.rebuild_hint(header)}")
    return integrity.data_digest(manifest)


def resolve_reference(where: str | Path, role: str, ref: Mapping[str, Any]) -> str:
    """Where the ``role`` input of the store at ``where`` is now: its path relative to that store (a tree
    moved or copied as a whole), else the absolute path it was built from. The first of the two that
    holds a store is the input, and it must still have the content digest it had then (a rebuilt
    input beside the store is refused, never passed over for an older copy elsewhere).

    Raises:
        StoreError: neither place holds the store, or it changed since (one line naming it).
    """
    places = []
    if ref.get("relative") and "://" not in str(where):
        places.append(os.path.normpath(Path(where).parent.resolve() / ref["relative"]))
    if ref.get("path"):
        places.append(str(ref["path"]))
    errors = []
    for place in dict.fromkeys(places):
        try:
            h = read_header(place)
        except StoreError as e:
            errors.append(str(e))
            continue
        if ref.get("content_digest") and h.get("content_digest") != ref["content_digest"]:
            raise StoreError(f"{where}: its {role} store {place} changed since it was built from it (content digest "
                             f"{h.get('content_digest')} vs {ref['content_digest']}: rebuilt or modified)")
        return place
    raise StoreError(f"{where}: its {role} store {ref.get('path')} cannot be opened ({errors[-1] if errors else 'no path'})"
                     f"{f', nor {places[0]}' if len(places) > 1 else ''}; it was built from it")


def check_references(where: str, header: Mapping[str, Any]) -> list[str]:
    """Problems of a store's inputs: missing (at their relative and absolute paths), or with another content
    digest than when it was built."""
    out = []
    for role, ref in (header.get("references") or {}).items():
        try:
            resolve_reference(where, role, ref)
        except StoreError as e:
            changed = "changed since" in str(e)
            out.append(f"{e}; {integrity.rebuild_hint(header)}" if changed else str(e))
    return out


_WARNED: set[str] = set()


def open_store(path: str | Path, kind: str | None = None) -> Store:
    """Open a store for reading after checking its schema version, completeness, kind and files.

    The files are checked against the store's manifest (every file there, with the size it was
    written with, its metadata unchanged, see :func:`grasplab_core.integrity.verify_listing`);
    chunk bytes are checked by their checksums as they are read. A store of schema 1.1 (no
    checksums) is read with a warning that damage to it cannot be detected.

    Args:
        path: the store folder.
        kind: the expected kind, or None for any.

    Raises:
        StoreError: missing, not a store, incomplete, of another kind, or damaged.
        SchemaVersionError: written with another schema major.
    """
    path = store_location(path)
    root, attrs = _root_attrs(path)
    header = attrs.get(ATTR)
    if not isinstance(header, dict) or "schema_version" not in header:
        raise StoreError(f"{path} is a Zarr store but not a grasplab store (no '{ATTR}' header)")
    header = dict(header)
    check_compatible(str(header["schema_version"]), str(path))
    if not header.get("complete", False):
        raise StoreError(f"{path} is incomplete (an interrupted write); rerun the command that makes it")
    if kind is not None and header.get("kind") != kind:
        raise StoreError(f"{path} is a {header.get('kind')!r} store, expected a {kind!r} store")
    verified = integrity.is_checked(header)
    if verified:
        integrity.verify_listing(path, header, attrs.get(MANIFEST_ATTR))
    elif str(path) not in _WARNED:
        _WARNED.add(str(path))
        warnings.warn(f"{path}: schema {header['schema_version']} store without checksums, damage to it cannot be "
                      f"detected; {integrity.rebuild_hint(header)} (schema {SCHEMA_VERSION})", stacklevel=2)
    return Store(path, root, header, verified=verified)


def validate_store(path: str | Path, allow_incomplete: bool = False,
                   read_data: bool | Collection[str] = True, references: bool = True,
                   _seen: set[str] | None = None) -> list[str]:
    """Check a store against the schema and return every problem found (empty list = valid).

    Checks: header and version, kind and required groups/arrays, dtypes and trailing shapes,
    equal leading lengths per group, ragged ``*_ends`` (non-decreasing, ending at the child's
    length), and, with ``read_data``, that every chunk decodes (its checksum included) and float
    arrays hold no NaN and that every ``*_from_*`` transform is rigid (``read_data`` may instead
    name what to read: groups, ``"group"``, or single arrays, ``"group/array"``). A complete store
    also has every file hashed against its manifest (nothing missing, added, resized or changed),
    and with ``references`` every store it was built from is validated the same way and must still
    hold the content it was built from (its content digest).
    """
    path = Path(path)
    problems: list[str] = []
    try:
        _, attrs = _root_attrs(path)
        header = read_header(path)
    except StoreError as e:
        return [str(e)]
    try:
        check_compatible(str(header["schema_version"]), str(path))
    except SchemaVersionError as e:
        return [str(e)]
    if not allow_incomplete and not header.get("complete", False):
        problems.append(f"{path}: incomplete (interrupted write)")
    kind = header.get("kind")
    if kind not in KINDS:
        return [*problems, f"{path}: unknown kind {kind!r}"]
    if header.get("complete", False):
        if integrity.is_checked(header):
            problems.extend(integrity.verify_files(path, header, attrs.get(MANIFEST_ATTR)))
        else:
            problems.append(f"{path}: schema {header['schema_version']} has no checksums, so damage cannot be "
                            f"detected; {integrity.rebuild_hint(header)} (schema {SCHEMA_VERSION})")
    dims = header.get("dims", {})
    root = zarr.open_group(str(path), mode="r")
    lengths: dict[str, int] = {}
    for gname in KINDS[kind]:
        if gname not in root:
            problems.append(f"{gname}: group missing")
            continue
        zg = root[gname]
        try:
            present = {k: v for k, v in zg.arrays()}  # type: ignore[union-attr]
        except Exception as e:  # noqa: BLE001 - a damaged array zarr.json
            problems.append(f"{gname}: array metadata cannot be read ({type(e).__name__}: {e})")
            continue
        gspec = GROUPS[gname]
        glen = None
        for spec in gspec.arrays:
            key = stored_name(spec, str(header["schema_version"]))  # its name in a store of an older schema
            if key not in present:
                if spec.required:
                    problems.append(f"{gname}/{key}: required array missing")
                continue
            arr = present[key]
            if spec.dtype == "str":
                if arr.dtype.kind not in "TUO":
                    problems.append(f"{gname}/{spec.name}: dtype {arr.dtype}, expected str")
            elif np.dtype(arr.dtype) != spec.np_dtype:
                problems.append(f"{gname}/{spec.name}: dtype {arr.dtype}, expected {spec.dtype}")
            try:
                trailing = spec.trailing_shape(dims)
                if tuple(arr.shape[1:]) != trailing and arr.shape[0] > 0:
                    problems.append(f"{gname}/{spec.name}: trailing shape {tuple(arr.shape[1:])}, expected {trailing}")
            except KeyError as e:
                problems.append(f"{gname}/{spec.name}: dims has no {e.args[0]!r}")
            if glen is None:
                glen = arr.shape[0]
            elif arr.shape[0] != glen:
                problems.append(f"{gname}/{spec.name}: {arr.shape[0]} rows, other arrays of the group have {glen}")
            wanted = read_data is True or (read_data and (gname in read_data or f"{gname}/{spec.name}" in read_data))
            if wanted and arr.shape[0] > 0:
                problems.extend(_check_data(gname, spec, arr))
        extra = set(present) - set(stored_names(gname, str(header["schema_version"])).values())
        if extra:
            problems.append(f"{gname}: arrays not in the schema: {sorted(extra)}")
        lengths[gname] = int(glen or 0)
    for r in RAGGED:
        if r.parent not in lengths or r.child not in lengths or r.parent not in root:
            continue
        try:
            ends = np.asarray(root[r.parent][r.ends][:], dtype=np.int64)  # type: ignore[index]
        except Exception as e:
            problems.append(f"{r.parent}/{r.ends}: unreadable ({type(e).__name__}: {e})")
            continue
        if ends.size and (np.any(np.diff(ends) < 0) or ends[0] < 0):
            problems.append(f"{r.parent}/{r.ends}: end offsets decrease")
        last = int(ends[-1]) if ends.size else 0
        if last != lengths[r.child]:
            problems.append(f"{r.parent}/{r.ends}: ends at {last}, but {r.child} has {lengths[r.child]} rows")
    if references and header.get("complete", False):
        seen = _seen if _seen is not None else {str(path.resolve())}
        problems.extend(check_references(str(path), header))
        for role, ref in (header.get("references") or {}).items():
            try:
                rp = resolve_reference(path, role, ref)
            except StoreError:
                continue  # a missing or changed input is reported by check_references
            if "://" in rp or str(Path(rp).resolve()) in seen:
                continue
            seen.add(str(Path(rp).resolve()))
            problems.extend(f"{role} store {rp} (an input of {path}): {q}"
                            for q in validate_store(rp, references=True, _seen=seen))
    return problems


def _check_data(gname: str, spec: ArraySpec, arr: zarr.Array) -> list[str]:
    out: list[str] = []
    step = max(1, int(arr.chunks[0]))
    for start in range(0, arr.shape[0], step * 16):
        stop = min(arr.shape[0], start + step * 16)
        try:
            data = np.asarray(arr[start:stop])
        except Exception as e:
            return [f"{gname}/{spec.name}: rows {start}:{stop} cannot be read ({integrity.decode_error(e)}); "
                    "the chunk is corrupted, regenerate the store"]
        if data.dtype.kind == "f":
            bad = ~np.isfinite(data)
            if bad.any():
                first = start + int(np.argwhere(bad)[0][0])
                out.append(f"{gname}/{spec.name}: non-finite values (first at row {first})")
                return out
            if "_from_" in spec.name and data.shape[1:] == (4, 4):
                rot = data[:, :3, :3].astype(np.float64)
                err = np.abs(rot @ np.swapaxes(rot, 1, 2) - np.eye(3)).max(axis=(1, 2))
                last = np.abs(data[:, 3] - np.array([0, 0, 0, 1])).max(axis=1)
                tol = 1e-3 if data.dtype == np.float32 else 1e-6
                badrow = np.flatnonzero((err > tol) | (last > tol))
                if badrow.size:
                    out.append(f"{gname}/{spec.name}: row {start + int(badrow[0])} is not a rigid transform")
                    return out
    return out
