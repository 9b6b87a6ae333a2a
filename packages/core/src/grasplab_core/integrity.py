"""Every byte of a store accounted for: chunk checksums, a manifest of files, content digests.

Three layers, from the cheapest (paid on every read) to the most thorough (``datagen validate``):

1. **Chunk checksums.** Every array of a store of schema >= 1.2 ends its codec chain with
   ``crc32c`` (:data:`CHECKSUM`): a chunk whose bytes changed (a flipped bit, zeroed or random
   bytes, a truncated file) fails to decode, and :class:`CheckedArray` turns that into one
   :class:`~grasplab_core.errors.StoreError` naming the store, the array and the rows.
2. **Manifest.** At commit the writer lists every file of the store (but the root ``zarr.json``)
   with its size and a SHA-256 prefix; the list is the root attribute :data:`MANIFEST_ATTR`.
   Opening a store (:func:`verify_listing`) compares the files on disk with it: a deleted chunk or
   shard, a file of another size or a file nobody wrote is an error before anything is read (zarr
   itself would return fill values for a missing chunk), and the metadata files (``zarr.json`` of
   every group and array) are hashed. ``validate`` hashes every file (:func:`verify_files`).
3. **Content digest.** The header's ``content_digest`` hashes the manifest and the header
   itself, so a store is identified by its content: stores built from others record the digests of
   their inputs in ``references`` (a views store its scenes store, a scenes store its library and
   grasps), and a rebuilt or changed input is detected (:func:`grasplab_core.store.check_references`).

Files outside the store that it depends on (a library's meshes and hulls) are listed under
``external`` in the manifest, with paths relative to the store's parent folder.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from grasplab_core.errors import StoreError

MANIFEST_ATTR = "grasplab_manifest"
"""Root attribute holding the manifest ``{"algorithm", "files": {key: [size, hash]}, "external": {...}}``."""
HASH_CHARS = 32
"""Hex characters kept of each file's SHA-256 (128 bits)."""
CHECKED_SINCE = (1, 2)
"""First schema version whose stores carry chunk checksums and a manifest."""
_NOT_HASHED = ("complete", "schema_version", "content_digest")
"""Header keys outside the content digest (the commit flips ``complete``; the version is checked on its own)."""


def checksum_codec() -> Any:
    """A fresh ``crc32c`` codec (the last bytes-to-bytes codec of every array)."""
    import zarr

    return zarr.codecs.Crc32cCodec()


def with_checksum(compressors: Any = None) -> list[Any]:
    """The compressor chain ``compressors`` (default zstd) followed by the crc32c checksum."""
    import zarr

    if compressors is None:
        compressors = [zarr.codecs.ZstdCodec(level=0)]
    elif not isinstance(compressors, list | tuple):
        compressors = [compressors]
    return [*compressors, checksum_codec()]


def file_hash(data: bytes) -> str:
    """The manifest's hash of a file's bytes."""
    return hashlib.sha256(data).hexdigest()[:HASH_CHARS]


def _walk(root: Path) -> Iterator[Path]:
    for dirpath, _dirs, files in os.walk(root):
        for f in files:
            yield Path(dirpath) / f


def store_files(root: Path) -> dict[str, int]:
    """``{key: size}`` of every file of a local store but its root ``zarr.json`` (keys use ``/``)."""
    out = {}
    for p in _walk(root):
        key = p.relative_to(root).as_posix()
        if key != "zarr.json":
            out[key] = p.stat().st_size
    return out


def build_manifest(root: Path, external: Iterable[str] = ()) -> dict[str, Any]:
    """Hash every file of the local store ``root`` (and the ``external`` files, relative to its parent)."""
    files = {}
    for key in sorted(store_files(root)):
        data = (root / key).read_bytes()
        files[key] = [len(data), file_hash(data)]
    ext = {}
    for rel in sorted(set(external)):
        p = root.parent / rel
        try:
            data = p.read_bytes()
        except OSError as e:
            raise StoreError(f"{p}: cannot be read to record its hash ({e.strerror or e})") from None
        ext[rel] = [len(data), file_hash(data)]
    return {"algorithm": f"sha256[:{HASH_CHARS}]", "files": files, "external": ext}


def content_digest(header: Mapping[str, Any], manifest: Mapping[str, Any]) -> str:
    """SHA-256 (first 24 hex) of the manifest and the header (but :data:`_NOT_HASHED`)."""
    h = {k: v for k, v in header.items() if k not in _NOT_HASHED}
    blob = json.dumps({"header": h, "manifest": manifest}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def data_digest(manifest: Mapping[str, Any]) -> str:
    """SHA-256 (first 24 hex) of a store's data alone: every file of the manifest (each array's chunks and
    metadata, and the external files) but the root group's ``zarr.json``, whose header records the
    command, its timings and absolute paths. Two runs that wrote the same arrays have the same data
    digest, whatever their headers say; :func:`content_digest` tells the two runs apart."""
    files = {k: v for k, v in (manifest.get("files") or {}).items() if k != "zarr.json"}
    blob = json.dumps({"files": files, "external": manifest.get("external") or {}}, sort_keys=True,
                      separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def is_checked(header: Mapping[str, Any]) -> bool:
    """Whether a store's schema carries checksums and a manifest (1.2 on)."""
    from grasplab_core.version import parse_version

    return parse_version(str(header.get("schema_version", "0.0"))) >= CHECKED_SINCE


def rebuild_hint(header: Mapping[str, Any]) -> str:
    """``rebuild it with `<the command that made it>``` (or a generic hint)."""
    cmd = header.get("command")
    return f"rebuild it with `{cmd}`" if cmd else "rebuild it with the command that made it"


def check_digest(where: str, header: Mapping[str, Any], manifest: Any) -> None:
    """Raise when the manifest is missing or the header / manifest do not hash to ``content_digest``."""
    if not isinstance(manifest, dict) or not isinstance(manifest.get("files"), dict):
        raise StoreError(f"{where}: the manifest of files is missing or damaged (schema {header.get('schema_version')} "
                         f"stores carry one); {rebuild_hint(header)}")
    if content_digest(header, manifest) != header.get("content_digest"):
        raise StoreError(f"{where}: its header or manifest was changed after it was written (content digest "
                         f"mismatch); {rebuild_hint(header)}")


def listing_problems(where: str, manifest: Mapping[str, Any], found: Mapping[str, int], limit: int = 5) -> list[str]:
    """Files missing, of another size, or not in the manifest (the first ``limit`` of each kind)."""
    files = manifest["files"]
    missing = sorted(set(files) - set(found))
    extra = sorted(set(found) - set(files))
    resized = sorted(k for k in set(files) & set(found) if int(files[k][0]) != int(found[k]))
    out = []
    for what, keys, why in (("missing", missing, "deleted or never copied"),
                            ("of another size than written", resized, "truncated or replaced"),
                            ("not written by grasplab", extra, "added after the store was written")):
        if keys:
            more = f" and {len(keys) - limit} more" if len(keys) > limit else ""
            out.append(f"{where}: {len(keys)} file(s) {what} ({why}): {', '.join(keys[:limit])}{more}")
    return out


def external_problems(where: str, parent: Path, manifest: Mapping[str, Any], full: bool) -> list[str]:
    """External files (meshes of a library) missing, resized or (with ``full``) changed."""
    out = []
    for rel, (size, digest) in (manifest.get("external") or {}).items():
        p = parent / rel
        try:
            st = p.stat()
        except OSError:
            out.append(f"{where}: {p} is missing (the store was written with it)")
            continue
        if st.st_size != int(size):
            out.append(f"{where}: {p} has {st.st_size} bytes, {size} when the store was written (changed)")
        elif full and file_hash(p.read_bytes()) != digest:
            out.append(f"{where}: {p} changed after the store was written (its hash differs)")
    return out


class _Fs:
    """Just enough of a filesystem (local, or fsspec for URLs) to list and read a store's files."""

    def __init__(self, location: str | Path) -> None:
        self.url = isinstance(location, str) and "://" in location
        self.location = location
        if self.url:
            import fsspec

            self.fs, self.root = fsspec.core.url_to_fs(str(location))
            self.root = self.root.rstrip("/")

    def listing(self) -> dict[str, int]:
        if not self.url:
            return store_files(Path(self.location))
        out = {}
        for p, info in self.fs.find(self.root, detail=True).items():
            key = p[len(self.root):].lstrip("/")
            if key and key != "zarr.json" and info.get("type", "file") == "file":
                out[key] = int(info.get("size") or 0)
        return out

    def read(self, key: str) -> bytes:
        if not self.url:
            return (Path(self.location) / key).read_bytes()
        return self.fs.cat_file(f"{self.root}/{key}")


def verify_listing(location: str | Path, header: Mapping[str, Any], manifest: Any) -> None:
    """The open-time check: digest, every file present with its size, metadata files hashed.

    Raises:
        StoreError: the first problem found (one line, with the command that rebuilds the store).
    """
    where = str(location)
    check_digest(where, header, manifest)
    fs = _Fs(location)
    problems = listing_problems(where, manifest, fs.listing())
    if not problems:
        for key, (_size, digest) in manifest["files"].items():
            if key.endswith("zarr.json") and file_hash(fs.read(key)) != digest:
                problems.append(f"{where}: {key} (array metadata) changed after the store was written")
                break
    if not problems and not fs.url:
        problems = external_problems(where, Path(location).parent, manifest, full=False)
    if problems:
        raise StoreError(f"{problems[0]}; the store is damaged: {rebuild_hint(header)}")


def verify_files(location: str | Path, header: Mapping[str, Any], manifest: Any) -> list[str]:
    """Every problem of the thorough check: digest, listing, and the hash of every file (``validate``)."""
    where = str(location)
    try:
        check_digest(where, header, manifest)
    except StoreError as e:
        return [str(e)]
    fs = _Fs(location)
    problems = listing_problems(where, manifest, fs.listing())
    bad = []
    for key, (size, digest) in manifest["files"].items():
        try:
            data = fs.read(key)
        except OSError:
            continue  # reported by the listing
        if len(data) == int(size) and file_hash(data) != digest:
            bad.append(key)
    if bad:
        more = f" and {len(bad) - 5} more" if len(bad) > 5 else ""
        problems.append(f"{where}: {len(bad)} file(s) changed after the store was written (their hashes differ): "
                        f"{', '.join(bad[:5])}{more}")
    if not fs.url:
        problems += external_problems(where, Path(location).parent, manifest, full=True)
    return problems


_READS = ("get_basic_selection", "get_orthogonal_selection", "get_coordinate_selection", "get_mask_selection",
          "get_block_selection")


class CheckedArray:
    """A read-only zarr array whose failed reads raise one :class:`StoreError` naming the damage.

    Decoding errors (a crc32c mismatch, a truncated or garbled chunk) surface from zarr as
    ``ValueError`` / ``RuntimeError`` with the codec's words; here they become
    ``"<store>/<group>/<array>: rows ... cannot be read (...): the store is damaged; rebuild it with ..."``.
    Every other attribute is the zarr array's.
    """

    __slots__ = ("_arr", "_where", "_hint")

    def __init__(self, arr: Any, where: str, hint: str) -> None:
        self._arr = arr
        self._where = where
        self._hint = hint

    def _damaged(self, key: Any, e: Exception) -> StoreError:
        return StoreError(f"{self._where}: {_describe(key)} cannot be read ({decode_error(e)}): the store is "
                          f"damaged; run `datagen validate` on it, then {self._hint}")

    def _read(self, fn: Any, key: Any, *args: Any, **kw: Any) -> Any:
        try:
            return fn(key, *args, **kw)
        except (IndexError, TypeError, KeyError):
            raise
        except Exception as e:  # noqa: BLE001 - any decoder failure is damage
            raise self._damaged(key, e) from None

    def __getitem__(self, key: Any) -> Any:
        return self._read(self._arr.__getitem__, key)

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._arr, name)
        if name in _READS:
            return lambda key, *a, **k: self._read(attr, key, *a, **k)
        if name in ("oindex", "vindex", "blocks"):
            return _CheckedIndexer(self, attr)
        return attr

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        a = np.asarray(self[...])
        return a.astype(dtype, copy=False) if dtype is not None else a

    def __len__(self) -> int:
        return int(self._arr.shape[0])

    def __repr__(self) -> str:
        return f"CheckedArray({self._where})"


class _CheckedIndexer:
    __slots__ = ("_owner", "_ix")

    def __init__(self, owner: CheckedArray, ix: Any) -> None:
        self._owner, self._ix = owner, ix

    def __getitem__(self, key: Any) -> Any:
        return self._owner._read(self._ix.__getitem__, key)


def decode_error(e: Exception) -> str:
    """A short phrase for a chunk that failed to decode."""
    msg = str(e).split("\n")[0]
    if "checksum" in msg.lower():
        return "its crc32c checksum does not match its bytes"
    return f"{type(e).__name__}: {msg[:120]}"


def _describe(key: Any) -> str:
    k = key[0] if isinstance(key, tuple) and key else key
    if isinstance(k, int | np.integer):
        return f"row {int(k)}"
    if isinstance(k, slice):
        if k.start is None and k.stop is None:
            return "its rows"
        return f"rows {0 if k.start is None else k.start}:{'end' if k.stop is None else k.stop}"
    return "the rows read"
