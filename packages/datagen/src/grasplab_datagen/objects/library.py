"""Build an object library: repaired watertight meshes, physical properties, stable poses, hulls.

On-disk layout of a library folder ``DIR``::

    DIR/config.json            the LibraryConfig it was built with
    DIR/records/<name>.json    one finished object (or the reason it was dropped); written last
    DIR/meshes/<name>.obj      repaired watertight mesh in metres (object frame)
    DIR/hulls/<name>.obj       coacd convex hulls, one body per hull
    DIR/library.zarr           the store (kind 'library') assembled from the records

A rerun skips objects whose record exists, so an interrupted build resumes.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.errors import GrasplabError, InputError, StoreError
from grasplab_core.files import atomic_path, atomic_write_text
from grasplab_core.store import StoreWriter, open_store, validate_store
from grasplab_core.version import SCHEMA_VERSION

from grasplab_datagen.config import LibraryConfig
from grasplab_datagen.objects.sources import (
    SourceObject,
    acronym_sources,
    folder_sources,
    hash_split,
    pybullet_sources,
)

STORE_NAME = "library.zarr"


def _atomic_export(mesh: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        mesh.export(tmp, file_type=path.suffix[1:])


def resolve_sources(cfg: LibraryConfig) -> list[SourceObject]:
    """The source objects of a configuration, with splits decided and ``limit`` applied."""
    if cfg.source == "pybullet":
        srcs = pybullet_sources()
    elif cfg.source == "acronym":
        if not cfg.root:
            raise InputError("--source acronym needs --root ACRONYM_ROOT (the folder with grasps/ and meshes/)")
        srcs = acronym_sources(cfg.root)
    else:
        srcs = folder_sources(cfg.source, cfg.units_scale, cfg.keep_scale)
    names = [s.name for s in srcs]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})[:5]
        raise InputError(f"duplicate object names {dup}; rename the files")
    out = []
    for s in srcs:
        split = s.split or hash_split(s.name, cfg.similar_fraction, cfg.seed)
        out.append(SourceObject(s.name, s.path, s.source, s.scale, split, s.normalize_size, s.mass, s.com))
    if cfg.limit is not None:
        kept: dict[str, int] = {}
        limited = []
        for s in out:
            if kept.get(s.split or "", 0) < cfg.limit:
                kept[s.split or ""] = kept.get(s.split or "", 0) + 1
                limited.append(s)
        out = limited
    return out


def size_factor(extents: np.ndarray, cfg: LibraryConfig) -> float:
    """Factor that brings a mesh into the graspable range.

    The largest extent goes into ``[min_size, max_size]`` and the smallest extent to at most
    ``grasp_size`` (so that the Panda's 0.08 m opening fits around it); the second rule wins.
    """
    e = np.asarray(extents, dtype=np.float64)
    s = 1.0
    if e.max() > cfg.max_size:
        s = cfg.max_size / e.max()
    elif e.max() < cfg.min_size:
        s = cfg.min_size / e.max()
    if e.min() * s > cfg.grasp_size:
        s = cfg.grasp_size / e.min()
    return float(s)


def stable_poses(mesh: Any, cfg: LibraryConfig) -> tuple[np.ndarray, np.ndarray]:
    """Resting poses on the plane z = 0 and their probabilities (trimesh), pruned and renormalised.

    Returns:
        support_from_object (P, 4, 4), probability (P,) summing to 1.
    """
    import trimesh

    transforms, probs = trimesh.poses.compute_stable_poses(mesh, n_samples=1, threshold=0.0)
    transforms, probs = np.asarray(transforms), np.asarray(probs, dtype=np.float64)
    if len(probs) == 0:
        raise ValueError("no stable pose found")
    order = np.argsort(-probs)[: cfg.max_stable_poses]
    keep = order[probs[order] >= cfg.min_pose_probability]
    if keep.size == 0:
        keep = order[:1]
    p = probs[keep]
    t = transforms[keep]
    # rest exactly on z = 0
    for i in range(len(t)):
        zmin = (mesh.vertices @ t[i, :3, :3].T + t[i, :3, 3])[:, 2].min()
        t[i, 2, 3] -= zmin
    return t, p / p.sum()


def convex_hulls(mesh: Any, cfg: LibraryConfig) -> list[Any]:
    """coacd convex decomposition (seeded; threshold and hull cap from LibraryConfig).

    The search settings (voxel resolution 2000, MCTS 100 iterations, depth 3, 20 nodes) and the
    0.04 threshold keep the hull surfaces within 2 mm of the mesh: on ACRONYM's mug 33 hulls fill
    103 cm^3 for the mesh's 87 cm^3, where the former 0.08 / 16 hulls filled 128 cm^3 and bridged
    the cavity (``benchmarks/bench_physics_fidelity.py`` measures what it does to the labels).
    """
    import coacd
    import trimesh

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
                            threshold=cfg.coacd_threshold, max_convex_hull=cfg.coacd_max_hulls,
                            preprocess_mode="off", resolution=2000, mcts_iterations=100,
                            mcts_max_depth=3, mcts_nodes=20, seed=cfg.seed)
    return [trimesh.Trimesh(v, f, process=True) for v, f in parts if len(v) >= 4]


def process_object(args: tuple[SourceObject, dict[str, Any], str]) -> dict[str, Any]:
    """Turn one source mesh into a library record (runs in a worker); never raises for bad meshes.

    Returns:
        the record (also written to ``records/<name>.json``); dropped objects carry ``dropped``.
    """
    src, cfg_dict, out = args
    cfg = LibraryConfig(**cfg_dict)
    out_dir = Path(out)
    rec_path = out_dir / "records" / f"{src.name}.json"
    if rec_path.exists():
        try:
            old = json.loads(rec_path.read_text())
            if isinstance(old, dict) and old.get("schema_version") == SCHEMA_VERSION:
                return old
        except json.JSONDecodeError:
            pass  # a damaged record is redone, and so is one of a grasplab of another schema (its fields differ)
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"name": src.name, "source": src.source, "split": src.split, "path": str(src.path)}
    try:
        rec.update(_build(src, cfg, out_dir))
    except Exception as e:  # every failure becomes a recorded reason, never a crash of the run
        from grasplab_datagen.objects.repair import RepairError

        kind = "repair" if isinstance(e, RepairError) else type(e).__name__
        rec["dropped"] = f"{kind}: {e}"
    rec["seconds"] = time.perf_counter() - t0
    rec["schema_version"] = SCHEMA_VERSION
    atomic_write_text(rec_path, json.dumps(rec))
    return rec


def _build(src: SourceObject, cfg: LibraryConfig, out_dir: Path) -> dict[str, Any]:
    import trimesh

    from grasplab_datagen.objects.repair import RepairError, repair_mesh

    try:
        loaded = trimesh.load(src.path, force="mesh")
        raw = trimesh.load(src.path, force="mesh", process=False)  # processing drops NaN vertices silently
    except Exception as e:
        raise RepairError(f"cannot be read as a mesh ({type(e).__name__}: {e}); check the file") from None
    bad = int((~np.isfinite(np.asarray(raw.vertices, np.float64))).any(axis=1).sum()) if len(raw.vertices) else 0
    if bad:
        raise RepairError(f"{src.path} has {bad} NaN or infinite vertices; fix the file (a repair would "
                          "invent the missing surface)")
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise RepairError("file holds no triangles")
    loaded.apply_scale(src.scale)
    mesh, report = repair_mesh(loaded, dilation=cfg.dilation)
    factor = size_factor(mesh.extents, cfg) if src.normalize_size else 1.0
    mesh.apply_scale(factor)
    if cfg.graspable_only and float(mesh.extents.min()) > G.MAX_OPENING:
        raise RepairError(f"too wide for the Panda (--graspable-only): smallest extent {mesh.extents.min():.3f} m "
                          f"> {G.MAX_OPENING} m")
    t_sp, p_sp = stable_poses(mesh, cfg)
    mesh_rel = f"meshes/{src.name}.obj"
    _atomic_export(mesh, out_dir / mesh_rel)
    hull_rel, n_hulls = "", 0
    if cfg.hulls:
        from grasplab_datagen.objects.hulls import write_hull_obj

        hulls = convex_hulls(mesh, cfg)
        hull_rel, n_hulls = f"hulls/{src.name}.obj", len(hulls)
        write_hull_obj(out_dir / hull_rel, [h.vertices for h in hulls])
    props = mesh.copy()
    props.density = cfg.density
    mass, com, inertia, density = float(props.mass), np.asarray(props.center_mass), np.asarray(props.moment_inertia), \
        cfg.density
    if src.mass is not None:  # the source's own mass (ACRONYM): the density follows, the inertia scales with it
        density = src.mass / float(mesh.volume)
        inertia = inertia * (src.mass / mass)
        mass = src.mass
    if src.com is not None:  # the source's centre of mass (ACRONYM), the inertia moved there (parallel axes)
        c = np.asarray(src.com, np.float64)
        d = com - c
        inertia = inertia + mass * ((d @ d) * np.eye(3) - np.outer(d, d))
        com = c
    return {
        "mesh_path": mesh_rel,
        "hull_path": hull_rel,
        "n_hulls": n_hulls,
        "scale": src.scale * factor,
        "density": density,
        "friction": cfg.friction,
        "mass": mass,
        "volume": float(mesh.volume),
        "com": com.tolist(),
        "inertia": inertia.tolist(),
        "extents": np.asarray(mesh.extents).tolist(),
        "n_vertices": len(mesh.vertices),
        "repair": asdict(report),
        "stable_poses": t_sp.tolist(),
        "stable_probs": p_sp.tolist(),
    }


def build_library(cfg: LibraryConfig, out: str | Path, workers: int = 1, scheduler: str | None = None,
                  progress: bool = True, overwrite: bool = False) -> Path:
    """Build (or resume) a library in folder ``out`` and assemble its store.

    Raises:
        InputError: bad source or unwritable output, or a library built with another config.
    """
    from grasplab_core.parallel import run_tasks

    out = Path(out)
    try:
        for sub in ("records", "meshes", "hulls"):
            (out / sub).mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise InputError(f"--out {out}: cannot write there ({e.strerror}); choose a writable folder") from None
    cfg_path = out / "config.json"
    built = any((out / "records").glob("*.json")) or (out / STORE_NAME).exists()  # a failed run built nothing
    if cfg_path.exists() and not overwrite and built:
        try:
            old = LibraryConfig.from_dict(json.loads(cfg_path.read_text()), str(cfg_path)).digest()
        except (ValueError, TypeError):
            old = None
        if old != cfg.digest():
            raise InputError(f"{out} was built with another configuration ({cfg_path}); "
                             "use another --out, or --overwrite to rebuild")
    if overwrite:
        for p in (out / "records").glob("*.json"):
            p.unlink()
    cfg.save(cfg_path)
    sources = resolve_sources(cfg)
    t0 = time.perf_counter()
    cfg_dict = cfg.to_dict()
    records = list(run_tasks(process_object, [(s, cfg_dict, str(out)) for s in sources],
                             workers=workers, scheduler=scheduler, desc="objects", progress=progress))
    wall = time.perf_counter() - t0
    order = {s.name: i for i, s in enumerate(sources)}
    records.sort(key=lambda r: order[r["name"]])
    return assemble_store(out, cfg, records, wall)


_STORE_LAYOUT = 1
"""What :func:`assemble_store` writes from the records: raise it with any change to that, so that a rerun
rewrites a store kept from before (its ``records_digest`` covers this number)."""


def assemble_store(out: Path, cfg: LibraryConfig, records: list[dict[str, Any]], wall: float) -> Path:
    """Write ``library.zarr`` from the records (kept ones as rows, dropped ones in the header).

    A rerun whose records and config are those of the complete store already there (every object
    resumed) leaves that store as it is: rewriting it would give it a new content digest (its
    header's timings) and so invalidate every grasps, scenes and views store built from it.
    """
    digest = hashlib.sha256(json.dumps([SCHEMA_VERSION, _STORE_LAYOUT, cfg.to_dict(),
                                        [{k: v for k, v in r.items() if k != "seconds"} for r in records]],
                                       sort_keys=True).encode()).hexdigest()
    if (out / STORE_NAME).exists():
        try:
            same = open_store(out / STORE_NAME, kind="library").header.get("records_digest") == digest
        except GrasplabError:
            same = False  # incomplete, damaged, of another schema or not a library: written again below
        if same and not validate_store(out / STORE_NAME):  # every byte and mesh hash checked, else rewritten
            return out / STORE_NAME
    kept = [r for r in records if "dropped" not in r]
    dropped = [{"name": r["name"], "source": r["source"], "reason": r["dropped"]} for r in records if "dropped" in r]
    if not kept:
        reasons = sorted({d["reason"] for d in dropped})[:3]
        raise InputError(f"no object survived the repair ({len(dropped)} dropped: {'; '.join(reasons)})")
    header = {
        "created_by": "datagen objects",
        "config": cfg.to_dict(),
        "dropped": dropped,
        "build_seconds_wall": wall,
        "object_seconds_total": float(sum(r.get("seconds", 0.0) for r in records)),
        "records_digest": digest,
    }
    meshes = [r[k] for r in kept for k in ("mesh_path", "hull_path") if r[k]]  # hashed in the store's manifest
    w = StoreWriter(out / STORE_NAME, "library", attrs=header, overwrite=True, external=meshes)
    with w:
        n_poses = np.array([len(r["stable_probs"]) for r in kept])
        w.append(
            "objects",
            name=[r["name"] for r in kept], split=[r["split"] for r in kept],
            source=[r["source"] for r in kept], mesh_path=[r["mesh_path"] for r in kept],
            hull_path=[r["hull_path"] for r in kept], scale=[r["scale"] for r in kept],
            mass=[r["mass"] for r in kept], density=[r["density"] for r in kept],
            friction=[r["friction"] for r in kept], volume=[r["volume"] for r in kept],
            com=[r["com"] for r in kept], inertia=[r["inertia"] for r in kept],
            extents=[r["extents"] for r in kept], n_vertices=[r["n_vertices"] for r in kept],
            n_hulls=[r["n_hulls"] for r in kept], stable_pose_ends=np.cumsum(n_poses),
        )
        w.append("stable_poses",
                 support_from_object=np.concatenate([np.asarray(r["stable_poses"]) for r in kept]),
                 probability=np.concatenate([np.asarray(r["stable_probs"]) for r in kept]))
        return w.commit()


def library_summary(path: str | Path) -> dict[str, Any]:
    """Summary of a library folder or store: kept, dropped (by reason), sizes, splits, timing."""
    path = Path(path)
    store_path = path / STORE_NAME if (path / STORE_NAME).exists() else path
    try:
        store = open_store(store_path, kind="library")
    except StoreError as e:
        raise InputError(f"{path}: {e}") from None
    o = store["objects"]
    ext = np.asarray(o["extents"][:])
    splits = np.array(o.strings("split"))
    nv = np.asarray(o["n_vertices"][:])
    dropped = store.header.get("dropped", [])
    by_reason: dict[str, int] = {}
    for d in dropped:
        key = d["reason"].split(";")[0].split("(")[0].strip()
        by_reason[key] = by_reason.get(key, 0) + 1
    n_poses = np.diff(np.concatenate([[0], np.asarray(o["stable_pose_ends"][:])]))
    return {
        "path": str(store_path),
        "schema_version": store.header["schema_version"],
        "objects_kept": int(len(splits)),
        "objects_dropped": len(dropped),
        "dropped_by_reason": by_reason,
        "dropped": dropped,
        "splits": {s: int((splits == s).sum()) for s in ("seen", "similar", "novel")},
        "largest_extent_m": _stats(ext.max(axis=1)),
        "smallest_extent_m": _stats(ext.min(axis=1)),
        "mass_kg": _stats(np.asarray(o["mass"][:])),
        "vertices": _stats(nv.astype(float)),
        "hulls": _stats(np.asarray(o["n_hulls"][:]).astype(float)),
        "stable_poses": _stats(n_poses.astype(float)),
        "build_seconds_wall": store.header.get("build_seconds_wall"),
        "object_seconds_total": store.header.get("object_seconds_total"),
    }


def _stats(x: np.ndarray) -> dict[str, float]:
    return {"min": float(x.min()), "median": float(np.median(x)), "max": float(x.max())}


def read_library(library: str | Path) -> dict[str, dict[str, Any]]:
    """The one reader of a library folder's objects: name -> row (index, name, split, mesh and hull paths
    relative to the folder, physical properties: mass kg, friction, com (3,) m and inertia (3, 3) in the object
    frame, scale, density kg/m^3, volume m^3, extents (3,) m, its stable poses (P, 4, 4) ``support_from_object``
    and their probabilities (P,)).

    Raises:
        InputError: no library store in the folder.
    """
    lib = Path(library)
    store_path = lib / STORE_NAME
    if not store_path.exists():
        raise InputError(f"--library {lib}: no library.zarr there; build one with `datagen objects --out {lib}`")
    st = open_store(store_path, kind="library")
    o = st["objects"]
    names, splits = o.strings("name"), o.strings("split")
    meshes, hulls = o.strings("mesh_path"), o.strings("hull_path")
    mass, friction, com = o["mass"][:], o["friction"][:], o["com"][:]
    scale, density, volume, inertia = o["scale"][:], o["density"][:], o["volume"][:], o["inertia"][:]
    extents = np.asarray(o["extents"][:])
    ends = np.asarray(o["stable_pose_ends"][:])
    poses = np.asarray(st["stable_poses"]["support_from_object"][:])
    probs = np.asarray(st["stable_poses"]["probability"][:])
    out = {}
    for i, name in enumerate(names):
        s = 0 if i == 0 else int(ends[i - 1])
        out[name] = {"index": i, "name": name, "split": splits[i], "mesh_path": meshes[i], "hull_path": hulls[i],
                     "mass": float(mass[i]), "friction": float(friction[i]), "com": com[i].tolist(),
                     "scale": float(scale[i]), "density": float(density[i]), "volume": float(volume[i]),
                     "inertia": inertia[i].tolist(), "extents": extents[i],
                     "stable_poses": poses[s:ends[i]], "stable_probs": probs[s:ends[i]]}
    return out


@lru_cache(maxsize=8)
def _library_cached(library: str, stamp: int) -> dict[str, dict[str, Any]]:
    return read_library(library)


def library_index(library: str) -> dict[str, dict[str, Any]]:
    """:func:`read_library`, read once per process and library version (rows shared: do not modify them)."""
    head = Path(library) / STORE_NAME / "zarr.json"
    return _library_cached(str(library), head.stat().st_mtime_ns if head.exists() else 0)


def library_rows(library: str | Path) -> tuple[Path, list[dict[str, Any]]]:
    """The library folder and one row per object (:func:`read_library`, fresh copies)."""
    return Path(library), list(read_library(library).values())
