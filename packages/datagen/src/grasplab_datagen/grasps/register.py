"""Register a folder of per-object grasp files with the shared schema (``grasps.zarr``).

The per-object ``.h5`` files stay the unit of work (one file per object, resumable, readable by
ACRONYM's own tools); ``GRASPS_DIR/grasps.zarr`` is a ``grasps`` store that indexes them and
holds every grasp pose and label as flat arrays (groups ``grasp_objects`` and
``object_grasps``, ragged by ``grasp_ends``). ``datagen grasps`` rewrites it at the end of
every run; ``datagen register-grasps`` makes one for any folder of ACRONYM files. Scenes read
the store when it is there (one open per process instead of one file per object).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.store import StoreWriter, open_store

STORE_NAME = "grasps.zarr"


def register_grasps(folder: str | Path, library: str | Path | None = None,
                    simulator: str | None = None) -> Path:
    """Write ``folder/grasps.zarr`` from the folder's ``*.h5`` files (atomically, replacing it).

    Args:
        folder: a folder of ACRONYM-layout grasp files, ``<object>.h5``.
        library: a library folder whose splits are recorded (None: taken from our files'
            summaries, else ``'unknown'``).
        simulator: the label source to read from files that hold several.

    Returns:
        The store's path.

    Raises:
        InputError: when the folder holds no grasp files or a file is not in ACRONYM's layout.
    """
    from grasplab_datagen.grasps.acronym_h5 import read_grasps

    folder = Path(folder)
    files = sorted(folder.glob("*.h5"))
    if not files:
        raise InputError(f"{folder}: no grasp files (*.h5) to register; make them with "
                         f"`datagen grasps --out {folder}` or copy ACRONYM's grasps/*.h5 there")
    splits: dict[str, str] = {}
    if library is not None:
        from grasplab_datagen.objects.library import library_rows

        splits = {r["name"]: r["split"] for r in library_rows(library)[1]}
    objects: dict[str, list[Any]] = {k: [] for k in ("name", "split", "grasp_file", "simulator", "success_rate")}
    poses, success, chord = [], [], []
    with_chord = True
    for f in files:
        g = read_grasps(f, simulator)
        summary = g.attrs.get("summary", {})
        objects["name"].append(f.stem)
        objects["split"].append(splits.get(f.stem, summary.get("split", "unknown")))
        objects["grasp_file"].append(f.name)
        objects["simulator"].append(g.simulator)
        objects["success_rate"].append(float(np.mean(g.success > 0)) if len(g.success) else 0.0)
        poses.append(np.asarray(g.transforms, np.float64).reshape(-1, 4, 4))
        success.append(np.asarray(g.success) > 0)
        with_chord &= "chord_width" in g.extra
        chord.append(np.asarray(g.extra.get("chord_width", np.zeros(len(g.success))), np.float32))
    ends = np.cumsum([len(s) for s in success]).astype(np.int64)
    extra = {"chord_width": np.concatenate(chord)} if with_chord else {}
    w = StoreWriter(folder / STORE_NAME, "grasps", attrs={"source_folder": str(folder.resolve())}, overwrite=True)
    with w:
        w.append("grasp_objects", **objects, grasp_ends=ends)
        w.append("object_grasps", obj_from_grasp=np.concatenate(poses), success=np.concatenate(success), **extra)
        return w.commit()


class GraspsIndex:
    """Read access to a registered grasps folder: per-object poses and labels.

    Args:
        folder: the grasps folder holding ``grasps.zarr``.

    Raises:
        StoreError / SchemaVersionError: when the store is missing, incomplete or of another major.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        st = open_store(self.folder / STORE_NAME, kind="grasps")
        o = st["grasp_objects"]
        self.names = o.strings("name")
        self.splits = o.strings("split")
        self.success_rate = np.asarray(o["success_rate"][:])
        ends = np.asarray(o["grasp_ends"][:])
        self._starts = np.concatenate([[0], ends[:-1]])
        self._ends = ends
        self._row = {n: i for i, n in enumerate(self.names)}
        self._g = st["object_grasps"]

    def __contains__(self, name: str) -> bool:
        return name in self._row

    def n_success(self, name: str) -> int:
        """Successful grasps of object ``name``."""
        i = self._row[name]
        return int(np.asarray(self._g["success"][self._starts[i]:self._ends[i]]).sum())

    def grasps(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(obj_from_grasp (n, 4, 4) float64, success (n,) bool)`` of object ``name``."""
        i = self._row[name]
        s, e = int(self._starts[i]), int(self._ends[i])
        return (np.asarray(self._g["obj_from_grasp"][s:e], np.float64),
                np.asarray(self._g["success"][s:e], bool))


def is_registered(folder: str | Path) -> bool:
    """Whether ``folder/grasps.zarr`` exists and is not older than any ``*.h5`` in the folder."""
    folder = Path(folder)
    store = folder / STORE_NAME
    if not store.exists():
        return False
    t = (store / "zarr.json").stat().st_mtime if (store / "zarr.json").exists() else 0.0
    return all(f.stat().st_mtime <= t for f in folder.glob("*.h5"))
