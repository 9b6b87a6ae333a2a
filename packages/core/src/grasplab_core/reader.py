"""Stream training views from a views store (PyTorch-free; ``grasplab_models.data`` wraps it).

Only the small per-view arrays (scene index, intrinsics, camera pose, grasp offsets: ~200 bytes a
view) are read up front; each :meth:`ViewReader.__getitem__` then reads one view's chunks (its
points, their labels, its grasps), so memory stays flat whatever the number of views. A reader
pickles as its path and options, so it can be handed to worker processes.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from grasplab_core.errors import StoreError
from grasplab_core.integrity import rebuild_hint
from grasplab_core.store import Store, open_store, store_location

POINT_ARRAYS = ("points", "point_instance", "point_grasp")
IMAGE_ARRAYS = ("depth", "segmentation")
GRASP_ARRAYS = ("cam_from_grasp", "contacts", "contact_width", "col_label", "visible", "scene_grasp")


class ViewReader:
    """Random access to the views of a store of kind ``views``.

    Args:
        path: the views store (``SHARDS.zarr``).
        images: also return ``depth`` (H, W) and ``segmentation`` (H, W).
        features: also return ``point_features`` (N, C) when the store has them.

    Each item is a dict: ``points`` (N, 3) f4 camera frame, ``point_instance`` (N,) i2,
    ``point_grasp`` (N,) i4 (row in this item's grasps, -1 negative), ``intrinsics`` (3, 3),
    ``world_from_cam`` (4, 4), ``scene_index``, ``view_index`` and ``grasps``: a dict of the view's
    grasps (``cam_from_grasp`` (G, 4, 4), ``contacts`` (G, 2, 3), ``contact_width`` (G,) m, ``col_label``,
    ``visible``, ``scene_grasp``).
    """

    def __init__(self, path: str | Path, images: bool = False, features: bool = True) -> None:
        self.path = store_location(path)  # a local folder or an fsspec URL (s3://, gs://, https://...)
        self.images = images
        self.features = features
        self._open()

    def _open(self) -> None:
        self.store: Store = open_store(self.path, kind="views")
        v = self.store["views"]
        self._v, self._g = v, self.store["view_grasps"]
        self.scene_index = np.asarray(v["scene_index"][:])
        self.intrinsics = np.asarray(v["intrinsics"][:])
        self.world_from_cam = np.asarray(v["world_from_cam"][:])
        self.grasp_ends = np.asarray(v["grasp_ends"][:], np.int64)
        self.has_features = "point_features" in v
        self.feature_names = list(self.store.header.get("feature_names", []))
        self._check_small()

    def _check_small(self) -> None:
        """The per-view arrays every item uses, checked once: rigid camera poses, pinhole
        intrinsics, ends that add up (a store written by another tool may hold anything)."""
        where, hint = str(self.path), rebuild_hint(self.store.header)
        bad = np.flatnonzero(~rigid(self.world_from_cam))
        if bad.size:
            raise StoreError(f"{where}: views/world_from_cam of view {int(bad[0])} is not a rigid transform "
                             f"({bad.size} views); {hint}")
        k = self.intrinsics
        bad = np.flatnonzero(~(np.isfinite(k).all(axis=(1, 2)) & (k[:, 0, 0] > 0) & (k[:, 1, 1] > 0)
                               & np.all(k[:, 2] == [0, 0, 1], axis=1)))
        if bad.size:
            raise StoreError(f"{where}: views/intrinsics of view {int(bad[0])} is not a pinhole matrix; {hint}")
        e = self.grasp_ends
        n_g = self.store.n("view_grasps")
        if e.size and (np.any(np.diff(e) < 0) or e[0] < 0 or e[-1] != n_g):
            raise StoreError(f"{where}: views/grasp_ends do not add up to the {n_g} view grasps; {hint}")


    def __getstate__(self) -> dict[str, Any]:
        return {"path": self.path, "images": self.images, "features": self.features}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._open()

    def __len__(self) -> int:
        return len(self.scene_index)

    def grasp_slice(self, i: int) -> slice:
        """Rows of view ``i`` in the view_grasps group."""
        return slice(int(self.grasp_ends[i - 1]) if i > 0 else 0, int(self.grasp_ends[i]))

    def __getitem__(self, i: int) -> dict[str, Any]:
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"view {i} out of range for {n} views in {self.path}")
        i = int(i) % n
        item: dict[str, Any] = {k: np.asarray(self._v[k][i]) for k in POINT_ARRAYS}
        if self.images:
            item.update({k: np.asarray(self._v[k][i]) for k in IMAGE_ARRAYS})
        if self.features and self.has_features:
            item["point_features"] = np.asarray(self._v["point_features"][i])
        gs = self.grasp_slice(i)
        item["grasps"] = {k: np.asarray(self._g[k][gs]) for k in GRASP_ARRAYS}
        item.update(intrinsics=self.intrinsics[i], world_from_cam=self.world_from_cam[i],
                    scene_index=int(self.scene_index[i]), view_index=i)
        return item

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return self.iterate()

    def iterate(self, shuffle: bool = False, seed: int = 0) -> Iterator[dict[str, Any]]:
        """Views in order, or in a seeded random order."""
        order = np.random.default_rng(seed).permutation(len(self)) if shuffle else range(len(self))
        for i in order:
            yield self[int(i)]


def rigid(t: np.ndarray, tol: float = 1e-4) -> np.ndarray:
    """(n,) bool: which of the (n, 4, 4) transforms are finite and rigid (rotation, last row 0 0 0 1)."""
    t = np.asarray(t, np.float64)
    ok = np.isfinite(t).all(axis=(1, 2))
    r = np.where(ok[:, None, None], t[:, :3, :3], 0.0)
    err = np.abs(r @ np.swapaxes(r, 1, 2) - np.eye(3)).max(axis=(1, 2))
    last = np.abs(np.where(ok[:, None], t[:, 3], 0.0) - [0, 0, 0, 1]).max(axis=1)
    return ok & (err < tol) & (last < tol) & (np.linalg.det(r) > 0)
