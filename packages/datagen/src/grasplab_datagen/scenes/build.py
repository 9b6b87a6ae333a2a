"""``datagen scenes``: build an ACRONYM-FORK01 or -COL scene dataset, in parallel and resumably.

On-disk layout of a dataset folder ``DATASET``::

    DATASET/config.json                 ScenesConfig (saved before any work; a rerun must match)
    DATASET/parts/part-0000012.npz      scenes [12 P, 13 P) (P = scenes_per_part), written atomically
    DATASET/scenes.zarr                 the store (kind 'scenes'), assembled from the parts

Scene ``k`` is generated from ``SeedSequence([seed, k])`` alone (one child stream composes the
scene, another labels it), so it is the same whatever the number of workers, the part size, or
the variant: a fork01 and a col dataset with the same seed hold the same compositions. A killed
run leaves only whole parts; the rerun makes the missing ones and reassembles the store.
"""

from __future__ import annotations

import json
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path
from grasplab_core.grasps import TRUST_ANGLE, TRUST_TRANSLATION
from grasplab_core.version import SCHEMA_VERSION

from grasplab_datagen.config import Config, ConfigError, option

STORE_NAME = "scenes.zarr"


@dataclass(frozen=True, kw_only=True)
class ScenesConfig(Config):
    """``datagen scenes`` configuration (defaults: Contact-GraspNet's generator, thesis §4.1.2.5, §4.3.4)."""

    variant: Literal["fork01", "col"] = option("fork01", doc="FORK01 (collision-free grasps) or COL (1:1 labels)")
    library: str = option(doc="library folder (with library.zarr)")
    grasps: str = option(doc="folder of object grasp files (<object>.h5)")
    scenes: int = option(10000, ge=1, doc="number of scenes")
    split: str = option("seen", doc="library split the objects come from")
    min_objects: int = option(8, ge=1)
    max_objects: int = option(12, ge=1)
    support_extents: tuple[float, float, float] = option((0.6, 0.6, 0.6), doc="support box, m")
    margin: float = option(0.02, ge=0, doc="footprints stay this far inside the support top, m (ACRONYM erosion)")
    gap: float = option(0.002, ge=0, doc="objects rest this far above the support top, m (ACRONYM)")
    max_placement_tries: int = option(100, ge=1, doc="attempts per object (Contact-GraspNet)")
    min_grasps: int = option(2, ge=1, doc="objects need this many successful grasps with fork contacts")
    support_clearance: float = option(0.0, ge=0, doc="lower the support for the grasp check, m (CGN: 0.02)")
    check_own_object: bool = option(False, doc="also check object grasps against their own object")
    perturb_max_angle: float = option(TRUST_ANGLE, ge=0, doc="COL perturbation rotation bound, rad")
    perturb_max_translation: float = option(TRUST_TRANSLATION, ge=0, doc="COL perturbation translation bound, m")
    perturb_tries: int = option(20, ge=1, doc="COL perturbations per source grasp")
    scenes_per_part: int = option(16, ge=1, doc="scenes per parallel task / part file")
    seed: int = 0

    def check(self) -> None:
        if self.max_objects < self.min_objects:
            raise ConfigError(f"max_objects {self.max_objects} < min_objects {self.min_objects}")
        if min(self.support_extents) <= 0:
            raise ConfigError(f"support extents must be positive, got {self.support_extents}")

    def same_dataset(self, other: ScenesConfig) -> bool:
        """Whether two configurations describe the same scenes (the scene count may differ)."""
        return {**self.to_dict(), "scenes": 0} == {**other.to_dict(), "scenes": 0}


def scene_streams(seed: int, k: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(compose, label) generators of scene ``k``."""
    a, b = np.random.SeedSequence([seed, k]).spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


class _LazyPool:
    """Sequence of ObjectAssets loaded on first access (per-process cache in ``assets``)."""

    def __init__(self, library: str, grasps: str, names: list[str]) -> None:
        self.library, self.grasps, self.names = library, grasps, names

    def __len__(self) -> int:
        return len(self.names)

    def __getitem__(self, i: int) -> Any:
        from grasplab_datagen.scenes.assets import load_assets

        return load_assets(self.library, self.grasps, self.names[i])


def make_scene(cfg: ScenesConfig, names: list[str], k: int) -> dict[str, Any]:
    """Compose and label scene ``k``; returns its rows (scene, objects, grasps) and timings."""
    from grasplab_datagen.scenes.compose import compose_scene, support_pose
    from grasplab_datagen.scenes.label import PerturbConfig, label_scene

    rng_c, rng_l = scene_streams(cfg.seed, k)
    ext = np.asarray(cfg.support_extents, np.float64)
    world_from_support = support_pose(ext)
    t0 = time.perf_counter()
    n_obj = int(rng_c.integers(cfg.min_objects, cfg.max_objects + 1))
    comp = compose_scene(_LazyPool(cfg.library, cfg.grasps, names), n_obj, ext, rng_c, gap=cfg.gap,
                         margin=cfg.margin, max_tries=cfg.max_placement_tries, min_grasps=cfg.min_grasps)
    t1 = time.perf_counter()
    g = label_scene(comp, ext, world_from_support, cfg.variant, rng_l,
                    PerturbConfig(cfg.perturb_max_angle, cfg.perturb_max_translation, cfg.perturb_tries),
                    check_own_object=cfg.check_own_object, support_clearance=cfg.support_clearance)
    t2 = time.perf_counter()
    return {
        "objects": {"object_index": np.array([a.index for a in comp.assets], np.int32),
                    "object_name": np.array([a.name for a in comp.assets], dtype=str),
                    "world_from_object": comp.world_from_object},
        "grasps": g.arrays,
        "stats": {**g.stats, "scene": k, "objects_wanted": n_obj, "objects": len(comp.assets),
                  "placement_tries": comp.tries, "given_up": comp.given_up,
                  "compose_seconds": t1 - t0, "label_seconds": t2 - t1, "seconds": t2 - t0},
    }


def part_path(out: Path, i: int) -> Path:
    """File of part ``i``."""
    return out / "parts" / f"part-{i:07d}.npz"


def make_part(args: tuple[dict[str, Any], list[str], str, int]) -> dict[str, Any]:
    """Generate the scenes of part ``i`` and write them atomically; returns the part's stats."""
    cfg_dict, names, out, i = args
    cfg = ScenesConfig(**cfg_dict)
    t0 = time.perf_counter()
    p = cfg.scenes_per_part
    scenes = [make_scene(cfg, names, k) for k in range(i * p, min((i + 1) * p, cfg.scenes))]
    arrays: dict[str, np.ndarray] = {"n_objects": np.array([len(s["objects"]["object_index"]) for s in scenes]),
                                     "n_grasps": np.array([len(s["grasps"]["contact_width"]) for s in scenes])}
    for group in ("objects", "grasps"):
        for key in scenes[0][group]:
            arrays[f"{group}/{key}"] = np.concatenate([s[group][key] for s in scenes])
    stats = [s["stats"] for s in scenes]
    arrays["stats"] = np.array(json.dumps(stats))
    arrays["schema_version"] = np.array(SCHEMA_VERSION)  # a resumed run redoes parts of another layout
    path = part_path(Path(out), i)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)
    return {"part": i, "scenes": len(scenes), "seconds": time.perf_counter() - t0}


def part_is_current(z: Any) -> bool:
    """Whether an open part (or render task) file was written with this schema (older ones name arrays
    differently, e.g. ``grasps/width`` before 2.0, and carry no stamp)."""
    return "schema_version" in z.files and str(z["schema_version"]) == SCHEMA_VERSION


def read_part(path: Path) -> dict[str, Any]:
    """Load a part file written by :func:`make_part`."""
    with np.load(path, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    d["stats"] = json.loads(str(d["stats"]))
    return d


def eligible_objects(cfg: ScenesConfig) -> list[str]:
    """Names of the split's objects with a grasp file holding at least ``min_grasps`` successes.

    Raises:
        InputError: no library, a library without grasps, a split too small, a support too small.
    """
    from grasplab_datagen.objects.library import library_index
    from grasplab_datagen.scenes.assets import object_grasps

    gdir = Path(cfg.grasps)
    if not gdir.is_dir():
        raise InputError(f"--grasps {gdir}: no such folder; make grasps with "
                         f"`datagen grasps --library {cfg.library} --out {gdir}`")
    index = library_index(cfg.library)
    in_split = [n for n, r in index.items() if r["split"] == cfg.split]
    if not in_split:
        splits = sorted({r["split"] for r in index.values()})
        raise InputError(f"--split {cfg.split}: the library {cfg.library} has no such objects (splits: {splits})")
    found = {n: object_grasps(gdir, n) for n in in_split}
    with_file = [n for n in in_split if found[n] is not None]
    if not with_file:
        raise InputError(f"--grasps {gdir}: no grasp files for the {len(in_split)} '{cfg.split}' objects of "
                         f"{cfg.library}; run `datagen grasps --library {cfg.library} --split {cfg.split} --out {gdir}`")
    names = [n for n in with_file if int(found[n][1].sum()) >= cfg.min_grasps]
    if len(names) < cfg.min_objects:
        raise InputError(f"split '{cfg.split}' too small: {len(names)} objects have >= {cfg.min_grasps} successful "
                         f"grasps in {gdir} ({len(with_file)} have grasp files), but scenes need "
                         f"--min-objects {cfg.min_objects}; label more objects or lower --min-objects")
    # the support must have room for min_objects of the smallest footprints
    ext = np.array([index[n]["extents"] for n in names])
    foot = np.sort(ext, axis=1)[:, 0] * np.sort(ext, axis=1)[:, 1]  # most optimistic resting footprint
    usable = np.array(cfg.support_extents[:2]) - 2 * cfg.margin
    need = float(np.sort(foot)[: cfg.min_objects].sum())
    if usable.min() <= 0 or usable.prod() < need or usable.min() < np.sort(ext, axis=1)[:, 0].min():
        raise InputError(f"support too small: its usable top is {usable[0]:.3f} x {usable[1]:.3f} m "
                         f"(extents {cfg.support_extents} less the {cfg.margin} m margin), but "
                         f"{cfg.min_objects} of the smallest objects need at least {need:.4f} m^2; "
                         "use a larger --support or fewer --min-objects")
    return sorted(names)


def build_scenes(cfg: ScenesConfig, out: str | Path, workers: int = 1, scheduler: str | None = None,
                 progress: bool = True) -> Path:
    """Build (or resume) the dataset; returns the path of its ``scenes.zarr``.

    One process builds a dataset folder at a time (a second is refused at once, naming the first).
    """
    from grasplab_core.lock import output_lock

    with output_lock(out):
        return _build_scenes(cfg, Path(out), workers, scheduler, progress)


def _saved_config(path: Path) -> ScenesConfig | None:
    try:
        return ScenesConfig.from_dict(json.loads(path.read_text()), str(path))
    except (ValueError, TypeError, OSError):
        return None  # damaged (a kill while writing it): nothing was built from it


def _build_scenes(cfg: ScenesConfig, out: Path, workers: int, scheduler: str | None, progress: bool) -> Path:
    from grasplab_core.parallel import run_tasks

    cfg_path = out / "config.json"
    if cfg_path.exists():
        old = _saved_config(cfg_path)
        built = any((out / "parts").glob("part-*.npz")) or (out / STORE_NAME).exists()
        if built and (old is None or not old.same_dataset(cfg)):  # a run that made nothing blocks nothing
            raise InputError(f"{out} holds scenes made with another configuration ({cfg_path}); "
                             "use another --out, or the same options")
    names = eligible_objects(cfg)
    try:
        (out / "parts").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"--out {out}: cannot create it ({e.strerror})") from None
    cfg.save(cfg_path)
    p = cfg.scenes_per_part
    n_parts = -(-cfg.scenes // p)
    todo = []
    for i in range(n_parts):
        want = min((i + 1) * p, cfg.scenes) - i * p
        path = part_path(out, i)
        if path.exists():
            try:
                with np.load(path, allow_pickle=False) as z:
                    if len(z["n_objects"]) == want and part_is_current(z):
                        continue
            except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):
                pass  # damaged (parts are written atomically, so by hand): made again
        todo.append(i)  # missing, short, damaged, or written by a grasplab of another schema: (re)made
    t0 = time.perf_counter()
    args = [(cfg.to_dict(), names, str(out), i) for i in todo]
    for _ in run_tasks(make_part, args, workers=workers, scheduler=scheduler, desc="scene parts",
                       progress=progress):
        pass
    wall = time.perf_counter() - t0
    return assemble_store(cfg, out, n_parts, names, wall_seconds=wall, workers=workers if scheduler is None else None)


def assemble_store(cfg: ScenesConfig, out: Path, n_parts: int, names: list[str], wall_seconds: float,
                   workers: int | None) -> Path:
    """Write ``scenes.zarr`` from the part files (atomically, replacing an older store)."""
    from grasplab_core.store import StoreWriter

    ext = np.asarray(cfg.support_extents, np.float64)
    from grasplab_datagen.scenes.compose import support_pose

    wfs = support_pose(ext)
    stats: list[dict[str, Any]] = []
    obj_end = grasp_end = 0
    from grasplab_core.store import reference

    store_path = out / STORE_NAME
    refs = {"library": reference(Path(cfg.library) / "library.zarr")}
    if (Path(cfg.grasps) / "grasps.zarr").exists():
        refs["grasps"] = reference(Path(cfg.grasps) / "grasps.zarr")
    attrs = {"variant": cfg.variant, "config": cfg.to_dict(),
             "library": str(Path(cfg.library).resolve()), "grasps": str(Path(cfg.grasps).resolve()),
             "pool_objects": len(names), "references": refs}
    w = StoreWriter(store_path, "scenes", attrs=attrs, overwrite=True)
    with w:
        for i in range(n_parts):
            d = read_part(part_path(out, i))
            n_s = len(d["n_objects"])
            ks = np.array([s["scene"] for s in d["stats"]])
            oe = obj_end + np.cumsum(d["n_objects"])
            ge = grasp_end + np.cumsum(d["n_grasps"])
            w.append("scenes", support_extents=np.tile(ext, (n_s, 1)), world_from_support=np.tile(wfs, (n_s, 1, 1)),
                     seed=ks, object_ends=oe, grasp_ends=ge)
            w.append("scene_objects", **{k[8:]: v for k, v in d.items() if k.startswith("objects/")})
            g = {k[7:]: v for k, v in d.items() if k.startswith("grasps/")}
            starts = np.repeat(ge - d["n_grasps"], d["n_grasps"])
            g["source_grasp"] = np.where(g["source_grasp"] >= 0, g["source_grasp"] + starts, -1)
            w.append("grasps", **g)
            obj_end, grasp_end = int(oe[-1]), int(ge[-1])
            stats.extend(d["stats"])
        w.attrs["timing"] = _timing(stats, wall_seconds, workers, cfg.min_objects)
        w.commit()
    return store_path


def _timing(stats: list[dict[str, Any]], wall: float, workers: int | None, min_objects: int) -> dict[str, Any]:
    sec = np.array([s["seconds"] for s in stats])
    checks = sum(s["checks"] for s in stats)
    coll = sum(s["collide_seconds"] for s in stats)
    return {
        "scenes": len(stats),
        "seconds_per_scene": {"mean": float(sec.mean()), "median": float(np.median(sec)), "max": float(sec.max())},
        "compose_seconds_per_scene": float(np.mean([s["compose_seconds"] for s in stats])),
        "label_seconds_per_scene": float(np.mean([s["label_seconds"] for s in stats])),
        "grasp_checks": int(checks), "grasp_checks_per_second": checks / coll if coll else None,
        "candidates_per_scene": float(np.mean([s["candidates"] for s in stats])),
        "collision_free_fraction": float(sum(s["collision_free"] for s in stats) / max(1, sum(s["candidates"] for s in stats))),
        "placement_tries_per_scene": float(np.mean([s["placement_tries"] for s in stats])),
        "objects_given_up": int(sum(s["given_up"] for s in stats)),
        "scenes_short_of_objects": int(sum(s["objects"] < s["objects_wanted"] for s in stats)),
        "scenes_below_min_objects": int(sum(s["objects"] < min_objects for s in stats)),
        "last_run_wall_seconds": wall, "last_run_workers": workers,
    }


def scenes_summary(path: str | Path) -> dict[str, Any]:
    """Counts, objects and grasps per scene, label ratios and timings of a scenes store."""
    from grasplab_core.store import open_store

    p = Path(path)
    store = p / STORE_NAME if (p / STORE_NAME).exists() else p
    st = open_store(store, kind="scenes")
    h = st.header
    n_obj = np.diff(np.concatenate([[0], st.ends("scenes", "object_ends")]))
    gends = st.ends("scenes", "grasp_ends")
    n_g = np.diff(np.concatenate([[0], gends]))
    g = st["grasps"]
    label, kind = np.asarray(g["col_label"][:]), np.asarray(g["col_kind"][:])
    scene_of = np.repeat(np.arange(len(n_g)), n_g)

    def per_scene(mask: np.ndarray) -> np.ndarray:
        return np.bincount(scene_of[mask], minlength=len(n_g))

    def stats(a: np.ndarray) -> dict[str, float]:
        a = np.asarray(a, float)
        if not len(a):
            return {"min": 0.0, "mean": 0.0, "max": 0.0}
        return {"min": float(a.min()), "mean": float(a.mean()), "max": float(a.max())}

    out: dict[str, Any] = {
        "path": str(store), "schema_version": h["schema_version"], "variant": h.get("variant"),
        "scenes": st.n("scenes"), "scene_objects": st.n("scene_objects"), "grasps": st.n("grasps"),
        "objects_per_scene": stats(n_obj), "grasps_per_scene": stats(n_g),
        "distinct_objects": len(set(st["scene_objects"].strings("object_name"))),
        "pool_objects": h.get("pool_objects"),
        "collision_free_fraction_of_candidates": h.get("timing", {}).get("collision_free_fraction"),
    }
    if h.get("variant") == "col":
        valid, c1, c2 = per_scene(kind == 0), per_scene(kind == 1), per_scene(kind == 2)
        out["col"] = {
            "valid": int(valid.sum()), "colliding": int((label == 1).sum()),
            "colliding_in_clutter": int(c1.sum()), "perturbed": int(c2.sum()),
            "valid_fraction": float((label == 0).mean()) if len(label) else 0.0,
            "scenes_with_1_to_1": int((valid == c1 + c2).sum()),
            "scenes_with_half_half": int((c1 == c2).sum()),
        }
    out["timing"] = h.get("timing", {})
    return out
