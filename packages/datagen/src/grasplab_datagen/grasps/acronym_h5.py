"""Read and write grasp files in ACRONYM's ``.h5`` layout (one file per object).

Keys (as in the released ACRONYM files; ``<sim>`` names the simulator that made the labels:
``flex`` for ACRONYM, ``pybullet`` for ours)::

    grasps/transforms                                    (n, 4, 4) f8  obj_from_grasp, m (mesh units x scale)
    grasps/qualities/<sim>/object_in_gripper             (n,) i8       0/1 success
    grasps/qualities/<sim>/object_motion_during_closing_linear    (n,) f8
    grasps/qualities/<sim>/object_motion_during_closing_angular   (n,) f8
    grasps/qualities/<sim>/object_motion_during_shaking_linear    (n,) f8
    grasps/qualities/<sim>/object_motion_during_shaking_angular   (n,) f8
    gripper/type  b'panda'      gripper/configuration  (1,) f8 [0.04]
    object/file  object/scale  object/mass  object/density  object/friction  object/volume
    object/com (3,)  object/inertia (3, 3)

grasplab adds ``grasps/grasplab/chord_width`` (n,), ``grasps/grasplab/contacts`` (n, 2, 3) and a
``grasplab`` attribute with the sampler/physics constants and counts; ACRONYM readers ignore them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path

MOTION_KEYS = ("closing_linear", "closing_angular", "shaking_linear", "shaking_angular")


@dataclass
class ObjectGrasps:
    """Grasps of one object.

    Attributes:
        transforms: (n, 4, 4) ``obj_from_grasp`` (Panda hand base, ACRONYM frame), m.
        success: (n,) int64 0/1.
        simulator: label provenance ('pybullet', 'flex').
        object_file, object_scale, mass, density, friction, volume, com, inertia: object properties.
        motion: per-grasp object motion arrays keyed by :data:`MOTION_KEYS` (may be empty).
        extra: grasplab's additions (chord_width, contacts) when present.
        attrs: the grasplab attribute (constants, counts, timing) when present.
    """

    transforms: np.ndarray
    success: np.ndarray
    simulator: str
    object_file: str
    object_scale: float
    mass: float = 0.0
    density: float = 0.0
    friction: float = 0.0
    volume: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    motion: dict[str, np.ndarray] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)


def write_grasps(path: str | Path, g: ObjectGrasps) -> Path:
    """Write ``g`` to ``path`` atomically (temporary name, then rename)."""
    import h5py

    path = Path(path)
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h:
        h["grasps/transforms"] = np.asarray(g.transforms, np.float64)
        q = f"grasps/qualities/{g.simulator}"
        h[f"{q}/object_in_gripper"] = np.asarray(g.success, np.int64)
        for k, v in g.motion.items():
            h[f"{q}/object_motion_during_{k}"] = np.asarray(v, np.float64)
        h["gripper/type"] = np.bytes_("panda")
        h["gripper/configuration"] = np.array([0.04])
        h["object/file"] = np.bytes_(g.object_file)
        for k in ("scale", "mass", "density", "friction", "volume"):
            h[f"object/{k}"] = float(getattr(g, k if k != "scale" else "object_scale"))
        h["object/com"] = np.asarray(g.com, np.float64)
        h["object/inertia"] = np.asarray(g.inertia, np.float64)
        for k, v in g.extra.items():
            h[f"grasps/grasplab/{k}"] = v
        h.attrs["grasplab"] = json.dumps(g.attrs)
    return path


def read_grasps(path: str | Path, simulator: str | None = None) -> ObjectGrasps:
    """Read an ACRONYM-layout grasp file (ours or ACRONYM's own).

    Args:
        path: the ``.h5`` file.
        simulator: which ``grasps/qualities/<sim>`` to read; None takes the only one present.

    Raises:
        InputError: when the file is not in ACRONYM's layout, naming what is missing.
    """
    import h5py

    path = Path(path)
    try:
        h = h5py.File(path, "r")
    except OSError as e:
        raise InputError(f"{path}: not an HDF5 file ({e}); expected an ACRONYM grasp file") from None
    with h:
        missing = [k for k in ("grasps/transforms", "grasps/qualities", "object/file", "object/scale") if k not in h]
        if missing:
            raise InputError(f"{path}: not in ACRONYM's layout, missing {missing}")
        sims = list(h["grasps/qualities"].keys())
        sim = simulator or (sims[0] if len(sims) == 1 else None)
        if sim is None or sim not in sims:
            raise InputError(f"{path}: choose the label source, one of {sims}")
        q = h[f"grasps/qualities/{sim}"]

        def scalar(key: str, default: float = 0.0) -> float:
            return float(h[key][()]) if key in h else default

        obj_file = h["object/file"][()]
        motion = {k: np.asarray(q[f"object_motion_during_{k}"][:]) for k in MOTION_KEYS
                  if f"object_motion_during_{k}" in q}
        extra = {k: np.asarray(v[:]) for k, v in h["grasps/grasplab"].items()} if "grasps/grasplab" in h else {}
        attrs = json.loads(h.attrs["grasplab"]) if "grasplab" in h.attrs else {}
        return ObjectGrasps(
            transforms=np.asarray(h["grasps/transforms"][:], np.float64),
            success=np.asarray(q["object_in_gripper"][:], np.int64),
            simulator=sim,
            object_file=obj_file.decode() if isinstance(obj_file, bytes) else str(obj_file),
            object_scale=scalar("object/scale", 1.0), mass=scalar("object/mass"),
            density=scalar("object/density"), friction=scalar("object/friction"),
            volume=scalar("object/volume"),
            com=np.asarray(h["object/com"][:]) if "object/com" in h else np.zeros(3),
            inertia=np.asarray(h["object/inertia"][:]) if "object/inertia" in h else np.zeros((3, 3)),
            motion=motion, extra=extra, attrs=attrs,
        )
