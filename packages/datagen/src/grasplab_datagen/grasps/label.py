"""``datagen grasps``: sample antipodal grasps per library object and label them with pybullet.

Output folder ``GRASPS_DIR``::

    GRASPS_DIR/config.json        GraspsConfig (sampler + physics constants, seed, library)
    GRASPS_DIR/physics.json       the effective PhysicsConfig (a rerun with other constants is refused)
    GRASPS_DIR/<object>.h5        ACRONYM layout, labels under grasps/qualities/pybullet/
    GRASPS_DIR/failures.json      objects skipped and why (rewritten at the end of each run)

An object whose ``.h5`` exists is skipped on a rerun (files are written under a temporary name
and renamed, so an existing file is complete). Each object's random stream is derived from
``(seed, object name)``: results do not depend on the number of workers or the order.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_write_text

from grasplab_datagen.config import Config, option
from grasplab_datagen.objects.library import library_rows

SIMULATOR = "pybullet"


@dataclass(frozen=True, kw_only=True)
class GraspsConfig(Config):
    """``datagen grasps`` configuration."""

    library: str = option(doc="library folder (with library.zarr)")
    grasps_per_object: int = option(2000, ge=1)
    split: str | None = option(None, doc="only objects of this split")
    limit: int | None = option(None, ge=1, doc="only the first N objects (demos)")
    friction: float | None = option(None, gt=0, doc="override the library's friction")
    mass_scale: float = option(1.0, gt=0, doc="multiply the library's masses (heavier objects)")
    seed: int = 0


def object_seed(seed: int, name: str) -> np.random.SeedSequence:
    """Per-object seed from the run seed and the object name."""
    return np.random.SeedSequence([seed, int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "big")])


def label_object(args: tuple[dict[str, Any], dict[str, Any], str]) -> dict[str, Any]:
    """Sample and simulate the grasps of one object; write its ``.h5``. Never raises for a bad object.

    Returns:
        summary dict: name, n, success rate, timings, or ``skipped`` with the reason.
    """
    row, cfg_dict, out = args
    import trimesh

    from grasplab_datagen.grasps.acronym_h5 import ObjectGrasps, write_grasps
    from grasplab_datagen.grasps.physics import PhysicsConfig, ShakeSimulator
    from grasplab_datagen.grasps.sampling import SamplingConfig, sample_antipodal
    from grasplab_datagen.objects.hulls import read_hull_obj

    cfg = GraspsConfig(**cfg_dict)
    path = Path(out) / f"{row['name']}.h5"
    summary: dict[str, Any] = {"name": row["name"], "split": row["split"]}
    if path.exists():
        from grasplab_datagen.grasps.acronym_h5 import read_grasps

        g = read_grasps(path)
        return {**summary, **g.attrs.get("summary", {}), "resumed": True}
    lib = Path(cfg.library)
    try:
        if not row["hull_path"]:
            raise ValueError("object has no convex hulls (rebuild the library without --no-hulls)")
        mesh = trimesh.load(lib / row["mesh_path"], force="mesh", process=False)
        hulls = read_hull_obj(lib / row["hull_path"])
        if len(mesh.faces) < 4 or not hulls:
            raise ValueError("degenerate geometry (no faces or no hulls)")
        rng = np.random.default_rng(object_seed(cfg.seed, row["name"]))
        t0 = time.process_time()  # CPU time of this worker process: per-core figures
        s = sample_antipodal(mesh.vertices, mesh.faces, cfg.grasps_per_object, seed=rng)
        t1 = time.process_time()
        friction = cfg.friction if cfg.friction is not None else row["friction"]
        mass = row["mass"] * cfg.mass_scale
        phys = PhysicsConfig()
        inertia = np.asarray(row["inertia"]) * cfg.mass_scale
        with ShakeSimulator(hulls, mass, np.asarray(row["com"]), friction, phys, inertia=inertia) as sim:
            r = sim.label(s.obj_from_grasp)
        t2 = time.process_time()
    except Exception as e:
        return {**summary, "skipped": f"{type(e).__name__}: {e}"}
    valid = r.failure == ""
    n = int(valid.sum())
    summary.update({
        "n": n, "tries": s.tries, "rejected": s.rejected, "exploded": int((~valid).sum()),
        "success_rate": float(r.success[valid].mean()) if n else 0.0,
        "sample_seconds": t1 - t0, "simulate_seconds": t2 - t1,
    })
    attrs = {"summary": summary, "sampling": asdict(SamplingConfig()), "physics": asdict(phys),
             "config": cfg.to_dict()}
    write_grasps(path, ObjectGrasps(
        transforms=s.obj_from_grasp[valid], success=r.success[valid], simulator=SIMULATOR,
        object_file=row["mesh_path"], object_scale=row["scale"], mass=mass, density=row["density"],
        friction=friction, volume=row["volume"], com=np.asarray(row["com"]), inertia=np.asarray(row["inertia"]),
        motion={k: getattr(r, k)[valid] for k in ("closing_linear", "closing_angular", "shaking_linear",
                                                  "shaking_angular")},
        extra={"chord_width": s.chord_width[valid], "contacts": s.contacts[valid]}, attrs=attrs))
    return summary


def label_library(cfg: GraspsConfig, out: str | Path, workers: int = 1, scheduler: str | None = None,
                  progress: bool = True) -> list[dict[str, Any]]:
    """Label every selected object of the library into ``out`` (resumable); returns per-object summaries."""
    from grasplab_core.parallel import run_tasks

    _, rows = library_rows(cfg.library)
    if cfg.split:
        rows = [r for r in rows if r["split"] == cfg.split]
    if cfg.limit:
        rows = rows[: cfg.limit]
    if not rows:
        raise InputError(f"--library {cfg.library}: no objects selected (split {cfg.split!r})")
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {out}: cannot create it ({e.strerror})") from None
    cfg_path = out / "config.json"
    if cfg_path.exists():
        old = GraspsConfig.from_dict(json.loads(cfg_path.read_text()), str(cfg_path))
        if old.replace(limit=None, split=None).digest() != \
                cfg.replace(limit=None, split=None).digest():
            raise InputError(f"{out} holds grasps made with another configuration ({cfg_path}); use another --out")
    from grasplab_datagen.grasps.physics import PhysicsConfig, record_physics

    record_physics(out, PhysicsConfig(), "grasps")
    cfg.save(cfg_path)
    t0 = time.perf_counter()
    results = list(run_tasks(label_object, [(r, cfg.to_dict(), str(out)) for r in rows], workers=workers,
                             scheduler=scheduler, desc="objects", progress=progress))
    wall = time.perf_counter() - t0
    results.sort(key=lambda s: s["name"])
    failures = [{"name": s["name"], "reason": s["skipped"]} for s in results if "skipped" in s]
    atomic_write_text(out / "failures.json", json.dumps({"failures": failures, "last_run_seconds": wall}, indent=2))
    if any("skipped" not in s for s in results):
        from grasplab_datagen.grasps.register import register_grasps

        register_grasps(out, library=cfg.library)
    return results


def grasps_summary(folder: str | Path) -> dict[str, Any]:
    """Success rate per object and split, timing and failures of a grasps folder."""
    from grasplab_datagen.grasps.acronym_h5 import read_grasps

    folder = Path(folder)
    files = sorted(folder.glob("*.h5"))
    if not files:
        raise InputError(f"{folder}: no grasp files (*.h5); make them with `datagen grasps --out {folder}`")
    per_object, by_split = [], {}
    sample_s = sim_s = 0.0
    n_total = 0
    for f in files:
        g = read_grasps(f)
        s = g.attrs.get("summary", {})
        rate = float(g.success.mean()) if len(g.success) else 0.0
        split = s.get("split", "unknown")
        per_object.append({"name": f.stem, "split": split, "n": len(g.success), "success_rate": rate})
        by_split.setdefault(split, []).append(rate)
        sample_s += s.get("sample_seconds", 0.0)
        sim_s += s.get("simulate_seconds", 0.0)
        n_total += len(g.success)
    fail_path = folder / "failures.json"
    failures = json.loads(fail_path.read_text())["failures"] if fail_path.exists() else []
    rates = np.array([p["success_rate"] for p in per_object])
    from grasplab_datagen.grasps.register import is_registered

    return {
        "registered": is_registered(folder),
        "objects": len(per_object), "grasps": n_total, "simulator": SIMULATOR,
        "success_rate": {"mean": float(rates.mean()), "median": float(np.median(rates)),
                         "p10": float(np.percentile(rates, 10)), "p90": float(np.percentile(rates, 90))},
        "success_rate_by_split": {k: float(np.mean(v)) for k, v in by_split.items()},
        "grasps_sampled_per_second": n_total / sample_s if sample_s else None,
        "grasps_simulated_per_second": n_total / sim_s if sim_s else None,
        "failures": failures, "per_object": per_object,
    }
