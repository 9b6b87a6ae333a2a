"""Scene k of a scenes store as world-frame meshes: the one reader of views -> scenes -> library -> meshes.

A views store names the scenes store it was rendered from, a scenes store the object library it
was composed from (``references`` of their headers: the path, relative to the store and
absolute, and the content digest). :class:`SceneReader` follows them the same way for every
package: relative to the store first (a tree moved or copied as a whole still reads), else the
absolute path, and only to a store with the recorded digest (a rebuilt library is refused, not
used with the old poses). The library's manifest records every mesh file's size and hash at
write time; each mesh is checked against it before its first use in a process, so a mesh edited
in place is refused too.

Frames: ``world`` is the scene frame (the support's top at z = 0); meshes are in metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from grasplab_core.errors import StoreError


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene.

    Attributes:
        name: the library object's name.
        mesh: its mesh file (object frame, m), checked against the library's manifest.
        world_from_object: (4, 4) float64 pose.
    """

    name: str
    mesh: Path
    world_from_object: np.ndarray


@dataclass(frozen=True)
class Scene:
    """Scene ``index``: its objects and its support box (``support_extents`` (3,) m, centred at
    ``world_from_support`` (4, 4))."""

    index: int
    objects: tuple[SceneObject, ...]
    support_extents: np.ndarray
    world_from_support: np.ndarray


@lru_cache(maxsize=65536)
def _checked(path: str, size: int, mtime_ns: int, digest: str) -> bool:
    """Whether a mesh file's bytes hash to ``digest`` (once per file version and process)."""
    from grasplab_core.integrity import file_hash

    return file_hash(Path(path).read_bytes()) == digest


@lru_cache(maxsize=4096)
def _load_mesh(path: str, size: int, mtime_ns: int) -> tuple[np.ndarray, np.ndarray]:
    from grasplab_core.gripper import _trimesh

    m = _trimesh().load(path, force="mesh", process=False)
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


class SceneReader:
    """The scenes of a scenes store, with the library they were composed from.

    Args:
        scenes: the scenes store (``DATASET/scenes.zarr``).

    Raises:
        StoreError: the store, or its library, is missing, damaged, or not what it was built from.
    """

    def __init__(self, scenes: str | Path) -> None:
        from grasplab_core.integrity import MANIFEST_ATTR
        from grasplab_core.store import _root_attrs, open_store, resolve_reference

        self.path = str(scenes)
        self.store = open_store(scenes, kind="scenes")
        h = self.store.header
        ref = (h.get("references") or {}).get("library")
        if ref is not None:
            lib = resolve_reference(self.path, "library", ref)
        else:  # a store of schema 1.1: the library folder, absolute
            lib = str(Path(h.get("library", "")) / "library.zarr")
        self.library_store = open_store(lib, kind="library")
        self.library = Path(lib).parent
        o = self.library_store["objects"]
        self._mesh_of = dict(zip(o.strings("name"), o.strings("mesh_path"), strict=True))
        manifest = _root_attrs(lib)[1].get(MANIFEST_ATTR) or {}
        self._hashes: dict[str, Any] = dict(manifest.get("external") or {})
    def __getstate__(self) -> dict[str, Any]:  # a reader pickles as its path (worker processes reopen it)
        return {"path": self.path}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["path"])

    @classmethod
    def of_views(cls, views: Any) -> SceneReader:
        """The scenes a views store (a path or a :class:`~grasplab_core.reader.ViewReader`) was rendered from.

        Raises:
            StoreError: its scenes store is not there or changed since the views were rendered.
        """
        from grasplab_core.store import open_store, resolve_reference

        if hasattr(views, "store"):
            where, header = views.path, views.store.header
        else:
            where, header = str(views), open_store(views, kind="views").header
        ref = (header.get("references") or {}).get("scenes")
        if ref is not None:
            return cls(resolve_reference(where, "scenes", ref))
        scenes = header.get("scenes_store")  # a store of schema 1.1
        if not scenes or not Path(scenes).exists():
            raise StoreError(f"{where}: its scenes store {scenes!r} is not there; the meshes come from it")
        return cls(scenes)

    def __len__(self) -> int:
        return self.store.n("scenes")

    @property
    def header(self) -> dict[str, Any]:
        return self.store.header

    @property
    def split(self) -> str | None:
        return (self.header.get("config") or {}).get("split")

    def mesh_relative(self, name: str) -> str:
        """The mesh file of library object ``name`` as the library records it (relative to its folder)."""
        if name not in self._mesh_of:
            raise StoreError(f"{self.path}: object {name!r} is not in its library {self.library}; rebuild the scenes")
        return self._mesh_of[name]

    def mesh_path(self, name: str) -> Path:
        """The mesh file of library object ``name``, checked against the hash the library recorded.

        Raises:
            StoreError: an unknown object, a missing mesh, or one changed since the library was written.
        """
        rel = self.mesh_relative(name)
        p = self.library / rel
        try:
            st = p.stat()
        except OSError:
            raise StoreError(f"{p}: missing (the library {self.library} was written with it); rebuild the library") \
                from None
        rec = self._hashes.get(rel)
        if rec is not None and (st.st_size != int(rec[0]) or not _checked(str(p), st.st_size, st.st_mtime_ns, rec[1])):
            raise StoreError(f"{p}: changed after the library {self.library} was written (its hash differs); "
                             "rebuild the library and the scenes from it")
        return p

    def mesh(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (V, 3) float64 object frame m, faces (F, 3) int64) of library object ``name`` (checked,
        loaded once per process; needs ``grasplab-core[meshes]``)."""
        p = self.mesh_path(name)
        st = p.stat()
        return _load_mesh(str(p), st.st_size, st.st_mtime_ns)

    def scene(self, k: int) -> Scene:
        """Scene ``k``: its objects (names, checked mesh files, poses) and support box.

        Raises:
            IndexError: ``k`` out of range. StoreError: a mesh is missing or changed.
        """
        if not 0 <= k < len(self):
            raise IndexError(f"scene {k} out of range for the {len(self)} scenes of {self.path}")
        return self.scenes(range(k, k + 1))[0]

    def scenes(self, ks: range) -> list[Scene]:
        """Scenes ``ks`` (consecutive), read with one read per array for all of them (a render task's batch).

        Raises:
            IndexError: ``ks`` is not a consecutive range inside the store. StoreError: a mesh is missing or changed.
        """
        if len(ks) == 0:
            return []
        if ks.step != 1 or ks.start < 0 or ks.stop > len(self):
            raise IndexError(f"scenes {ks} are not consecutive scenes of the {len(self)} of {self.path}")
        rows = slice(ks.start, ks.stop)
        sc, so = self.store["scenes"], self.store["scene_objects"]
        extents = np.asarray(sc["support_extents"][rows], np.float64)
        supports = np.asarray(sc["world_from_support"][rows], np.float64)
        o_rows = self.store.child_slice("scenes", "object_ends", rows)
        names = so.strings("object_name", o_rows)
        poses = np.asarray(so["world_from_object"][o_rows], np.float64)
        out = []
        for i, k in enumerate(ks):
            os_ = self.store.child_slice("scenes", "object_ends", k)
            a, b = os_.start - o_rows.start, os_.stop - o_rows.start
            objects = tuple(SceneObject(str(n), self.mesh_path(str(n)), p)
                            for n, p in zip(names[a:b], poses[a:b], strict=True))
            out.append(Scene(int(k), objects, extents[i], supports[i]))
        return out

    def world_meshes(self, k: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(name, world-frame vertices (V, 3), faces (F, 3)) of every object of scene ``k``."""
        out = []
        for o in self.scene(k).objects:
            v, f = self.mesh(o.name)
            t = o.world_from_object
            out.append((o.name, v @ t[:3, :3].T + t[:3, 3], f))
        return out
