"""``datagen label``: label given grasp poses with our physics (ACRONYM files, or our own).

Input: one ACRONYM-layout ``.h5`` file or a folder of them (ACRONYM's own files with FleX labels,
or a ``datagen grasps`` folder). Each file's object is found in the library by name (the file's
stem, which is the library name of an ACRONYM object) or by the file it came from. Output folder::

    OUT/config.json        LabelConfig (library, input, physics constants)
    OUT/physics.json       the effective PhysicsConfig (a rerun with other constants is refused)
    OUT/<name>.h5          a copy of the input file with grasps/qualities/pybullet/* written
                           (every other simulator's labels, e.g. FleX's, untouched) and the
                           physics constants in its ``grasplab`` attribute
    OUT/summary.json       per object: grasps, our success rate, and for every other label
                           source in the file its success rate, agreement and Cohen's kappa
    OUT/.parts/            finished chunks of a run in progress (a rerun resumes from them)

A label is a function of the pose, the object and the physics constants only (each grasp is
simulated in a world of its own), so chunking, workers and order change nothing.
"""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path, atomic_write_text

from grasplab_datagen.config import Config, ConfigError, option
from grasplab_datagen.grasps.acronym_h5 import MOTION_KEYS
from grasplab_datagen.grasps.fidelity import kappa

CHUNK = 100
"""Grasps per task."""


@dataclass(frozen=True, kw_only=True)
class LabelConfig(Config):
    """``datagen label`` configuration."""

    library: str = option(doc="library folder (with library.zarr and hulls)")
    grasps: str = option(doc="an ACRONYM-layout .h5 file or a folder of them")
    limit: int | None = option(None, ge=1, doc="only the first N grasps of each file")
    physics: dict[str, float] = option(default_factory=dict, doc="PhysicsConfig overrides")

    def check(self) -> None:
        from grasplab_core.config import did_you_mean

        from grasplab_datagen.grasps.physics import PhysicsConfig

        known = {f.name for f in fields(PhysicsConfig)}
        bad = sorted(set(self.physics) - known)
        if bad:
            raise ConfigError(f"unknown physics constant {bad[0]!r}{did_you_mean(bad[0], known)}; known: "
                              f"{', '.join(sorted(known))}")


def physics_config(overrides: dict[str, Any]) -> Any:
    """A :class:`PhysicsConfig` with ``overrides`` applied (types as declared)."""
    from grasplab_datagen.grasps.physics import PhysicsConfig

    types = {f.name: f.type for f in fields(PhysicsConfig)}
    def as_type(k: str, v: Any) -> Any:
        t = types[k]
        return bool(v) if t in ("bool", bool) else int(v) if t in ("int", int) else float(v)

    cast = {k: as_type(k, v) for k, v in overrides.items()}
    return PhysicsConfig(**cast)


def grasp_files(path: str | Path) -> list[Path]:
    """The ``.h5`` files of ``path`` (a file or a folder).

    Raises:
        InputError: when there is none.
    """
    p = Path(path)
    if p.is_file():
        if p.suffix != ".h5":
            raise InputError(f"--grasps {p}: not an .h5 file; give an ACRONYM-layout .h5 file or a folder of them")
        return [p]
    files = sorted(p.glob("*.h5")) if p.is_dir() else []
    if not files and p.is_dir() and (p / "grasps").is_dir():  # an ACRONYM root
        files = sorted((p / "grasps").glob("*.h5"))
    if not files:
        raise InputError(f"--grasps {p}: no .h5 grasp files there; give an ACRONYM-layout .h5 file or a folder "
                         "of them (ACRONYM's grasps/ folder or a `datagen grasps` output)")
    return files


def match_objects(files: list[Path], rows: list[dict[str, Any]]) -> dict[Path, dict[str, Any]]:
    """Library row of each grasp file: by name (the file stem) or by provenance (``acronym:<file>``).

    Raises:
        InputError: naming the files with no object in the library.
    """
    by_name = {r["name"]: r for r in rows}
    by_source = {r.get("source", ""): r for r in rows}
    out, missing = {}, []
    for f in files:
        r = by_name.get(f.stem) or by_source.get(f"acronym:{f.name}")
        if r is None:
            missing.append(f.name)
        elif not r["hull_path"]:
            raise InputError(f"{f.name}: library object {r['name']} has no convex hulls; rebuild the library "
                             "without --no-hulls")
        else:
            out[f] = r
    if missing:
        shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
        raise InputError(f"--library: no object for {shown}; build the library from the same source "
                         "(e.g. `datagen objects --source acronym --root ROOT`)")
    return out


def label_chunk(args: tuple[dict[str, Any], str, np.ndarray, dict[str, Any]]) -> dict[str, np.ndarray]:
    """Physics labels of one chunk of poses (a Dask task)."""
    row, library, poses, overrides = args
    from grasplab_datagen.grasps.physics import ShakeSimulator
    from grasplab_datagen.objects.hulls import read_hull_obj

    hulls = read_hull_obj(Path(library) / row["hull_path"])
    t0 = time.process_time()
    with ShakeSimulator(hulls, row["mass"], np.asarray(row["com"]), row["friction"], physics_config(overrides),
                        inertia=np.asarray(row["inertia"])) as sim:
        r = sim.label(poses)
    out = {"success": r.success, "failure": r.failure.astype("U16"), "cpu_seconds": np.float64(time.process_time() - t0)}
    out.update({k: getattr(r, k) for k in MOTION_KEYS})
    return out


def relabel(cfg: LabelConfig, out: str | Path, workers: int = 1, scheduler: str | None = None,
            progress: bool = True) -> list[dict[str, Any]]:
    """Label every file of ``cfg.grasps`` with our physics into ``out`` (resumable).

    Returns:
        one summary per object (as in ``summary.json``).
    """
    import h5py
    from grasplab_core.parallel import run_tasks

    from grasplab_datagen.grasps.label import library_rows

    phys = physics_config(cfg.physics)
    _, rows = library_rows(cfg.library)
    files = grasp_files(cfg.grasps)
    matched = match_objects(files, rows)
    out = Path(out)
    parts = out / ".parts"
    try:
        parts.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {out}: cannot create it ({e.strerror}); choose a writable folder") from None
    cfg_path = out / "config.json"
    if cfg_path.exists():
        try:
            old = LabelConfig.from_dict(json.loads(cfg_path.read_text()), str(cfg_path)).digest()
        except (ValueError, TypeError):
            old = None
        if old != cfg.digest():
            raise InputError(f"--out {out} holds labels made with another configuration ({cfg_path}); "
                             "use another --out")
    from grasplab_datagen.grasps.physics import record_physics

    record_physics(out, phys)
    cfg.save(cfg_path)
    poses: dict[Path, np.ndarray] = {}
    for f in files:
        with h5py.File(f, "r") as h:
            t = np.asarray(h["grasps/transforms"][:], np.float64)
        poses[f] = t[: cfg.limit] if cfg.limit else t
    tasks, keys = [], []
    for f in files:
        for k, s in enumerate(range(0, len(poses[f]), CHUNK)):
            part = parts / f"{f.stem}.{k:05d}.npz"
            keys.append((f, part))
            if not part.exists():
                tasks.append(((matched[f], cfg.library, poses[f][s:s + CHUNK], cfg.physics), part))
    for _ in run_tasks(_label_task, tasks, workers=workers, scheduler=scheduler, desc="grasps", progress=progress):
        pass  # each task writes its part file
    summaries = []
    for f in files:
        chunks = [np.load(p) for g, p in keys if g == f]
        lab = {k: np.concatenate([c[k] for c in chunks]) for k in ("success", "failure", *MOTION_KEYS)}
        cpu = float(sum(float(c["cpu_seconds"]) for c in chunks))
        with h5py.File(f, "r") as h:
            others = {s: np.asarray(h[f"grasps/qualities/{s}/object_in_gripper"][: len(lab['success'])])
                      for s in h["grasps/qualities"] if s != "pybullet"}
        summary: dict[str, Any] = {"name": f.stem, "object": matched[f]["name"], "grasps": int(len(lab["success"])),
                                   "exploded": int((lab["failure"] != "").sum()),
                                   "success_rate": float(lab["success"].mean()) if len(lab["success"]) else 0.0,
                                   "cpu_seconds": cpu,
                                   "labels_per_cpu_second": len(lab["success"]) / cpu if cpu else None}
        for s, ref in others.items():
            po, k = kappa(ref, lab["success"])
            summary[s] = {"success_rate": float(ref.mean()), "agreement": po, "kappa": k}
        _write_labelled(f, out / f.name, lab, asdict(phys), cfg, len(poses[f]))
        summaries.append(summary)
    atomic_write_text(out / "summary.json", json.dumps({"objects": summaries, "physics": asdict(phys)}, indent=2) + "\n")
    shutil.rmtree(parts, ignore_errors=True)
    return summaries


def _label_task(item: tuple[tuple, Path]) -> Path:
    args, part = item
    res = label_chunk(args)
    with atomic_path(part) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **res)
    return part


def _write_labelled(src: Path, dst: Path, lab: dict[str, np.ndarray], physics: dict[str, Any], cfg: LabelConfig,
                    n: int) -> None:
    """Copy ``src`` to ``dst`` with our labels under ``grasps/qualities/pybullet`` (atomically)."""

    with atomic_path(dst) as tmp:
        shutil.copyfile(src, tmp)
        _relabel_h5(tmp, lab, physics, cfg, n)


def _relabel_h5(tmp: Path, lab: dict[str, np.ndarray], physics: dict[str, Any], cfg: LabelConfig, n: int) -> None:
    import h5py

    with h5py.File(tmp, "r+") as h:
        total = h["grasps/transforms"].shape[0]
        if n < total:  # --limit: keep only the labelled grasps, so that every array has one row per grasp
            per_grasp = []
            h["grasps"].visititems(lambda name, obj: per_grasp.append(f"grasps/{name}")
                                   if isinstance(obj, h5py.Dataset) and obj.shape[:1] == (total,) else None)
            for key in per_grasp:
                data = h[key][:n]
                del h[key]
                h[key] = data
        if "grasps/qualities/pybullet" in h:
            del h["grasps/qualities/pybullet"]
        q = h.create_group("grasps/qualities/pybullet")
        q["object_in_gripper"] = lab["success"].astype(np.int64)
        for k in MOTION_KEYS:
            q[f"object_motion_during_{k}"] = lab[k].astype(np.float64)
        attrs = json.loads(h.attrs["grasplab"]) if "grasplab" in h.attrs else {}
        attrs["pybullet_labels"] = {"physics": physics, "config": cfg.to_dict()}
        h.attrs["grasplab"] = json.dumps(attrs)
