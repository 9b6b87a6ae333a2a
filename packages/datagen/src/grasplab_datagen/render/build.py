"""``datagen render``: scenes -> training views in chunked Zarr shards, in parallel, resumably.

Per view (thesis §4.1.2.2, §4.3.1 Fig. 4.11, §5.1.2.1): a camera on the quarter sphere above the
support (:mod:`.cameras`), depth and instance segmentation by ray casting (:mod:`.raycast`),
optional depth noise, ``N`` points sampled from the back-projected depth with their instance
ids, and contact mapping (:func:`.points.map_contacts`): a point is positive when a contact of a
collision-free grasp lies within ``r``, and inherits that grasp; a grasp is *visible* when one
of its contacts has a point within ``r`` (a perturbed COL grasp is visible when its source is).
The view keeps its visible grasps (all of them with ``all_grasps``) in the camera frame.

Layout while running::

    SHARDS.zarr.partial/           the store, views preallocated; each Dask task fills the rows of
                                   its views (big arrays are chunked one view each, so concurrent
                                   writers never share a chunk)
    SHARDS.zarr.tasks/config.json  RenderConfig (a resumed run must match)
    SHARDS.zarr.tasks/task-0000003.npz   a finished task's small per-view arrays and grasps

When every task is done, the small arrays and the ragged view grasps are written in order, the
store is validated and renamed to ``SHARDS.zarr``, and the tasks folder is removed. A killed run
keeps the finished tasks; the rerun does the others and ends with the same bytes as one
uninterrupted run (every view is seeded by ``(seed, scene, view)`` alone).
"""

from __future__ import annotations

import json
import shutil
import threading
import time
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path
from grasplab_core.version import SCHEMA_VERSION

from grasplab_datagen.config import Config, ConfigError, option

TASKS_SUFFIX = ".tasks"


@dataclass(frozen=True, kw_only=True)
class RenderConfig(Config):
    """``datagen render`` configuration."""

    dataset: str = option(doc="scenes dataset folder (or its scenes.zarr)")
    scenes: int | None = option(None, ge=1, doc="render the first N scenes (all when None)")
    views_per_scene: int = option(4, ge=1)
    camera: str = option("realsense", doc="intrinsics preset or JSON file")
    intrinsics: dict[str, float] = option(default_factory=dict, doc="the resolved intrinsics (filled in)")
    distance: tuple[float, float] = option((0.7, 1.3), doc="camera distance to the support centre, m")
    elevation_deg: tuple[float, float] = option((30.0, 90.0), doc="camera elevation range, degrees")
    azimuth_deg: tuple[float, float] = option((0.0, 360.0), doc="camera azimuth range, degrees")
    points: int = option(20000, ge=1, doc="points sampled per view")
    contact_radius: float = option(0.005, gt=0, doc="contact mapping radius r, m")
    depth_noise: bool = option(False, doc="Gaussian depth noise, clip, 3x3 blur")
    noise_sigma: float = option(0.001, ge=0)
    noise_clip: float = option(0.005, ge=0)
    all_grasps: bool = option(False, doc="keep every scene grasp per view, not only the visible ones")
    features: str | None = option(None, doc="'curvature': per-point curvature RGB (ACRONYM-FORK01-CRV) as feature channels")
    crv_radius: float = option(0.01, gt=0, doc="curvature ball radius r, m")
    crv_bound: float = option(0.1, gt=0, doc="curvature normalisation bound b")
    scenes_per_task: int = option(4, ge=1)
    seed: int = 0


def scenes_store_path(dataset: str | Path) -> Path:
    """The scenes store of a dataset folder (or the store itself)."""
    p = Path(dataset)
    return p / "scenes.zarr" if (p / "scenes.zarr").exists() else p


GRASP_KEYS = ("world_from_grasp", "contacts", "contact_width", "col_label", "col_kind", "collision_free", "source_grasp")


def scene_geometries(scenes: Any, scene_ids: range) -> list[tuple[list[tuple[np.ndarray, np.ndarray, int]], dict[str, np.ndarray], slice]]:
    """World-frame meshes (support label 0, objects k+1) and the grasps of the scenes ``scene_ids``
    (consecutive) of a scenes store (a :class:`~grasplab_core.scenes.SceneReader`: meshes found and
    checked as every package finds them), read with one read per array for all of them.

    Returns:
        per scene ``(meshes, grasps, grasp_rows)``: meshes ``[(vertices (V, 3), faces (F, 3),
        label)]`` (m, world frame), grasps ``{key: (G, ...)}`` (:data:`GRASP_KEYS`) and the scene's
        rows of the ``grasps`` group.
    """
    import trimesh
    from grasplab_core.grasps import transform_points

    if len(scene_ids) == 0:
        return []
    if scene_ids.step != 1:
        raise ValueError("scene_geometries reads consecutive scenes")
    st = scenes.store
    g_rows = st.child_slice("scenes", "grasp_ends", slice(scene_ids.start, scene_ids.stop))
    g = st["grasps"]
    grasps_all = {key: np.asarray(g[key][g_rows]) for key in GRASP_KEYS}
    out = []
    for scene in scenes.scenes(scene_ids):
        box = trimesh.creation.box(scene.support_extents)
        box.apply_transform(scene.world_from_support)
        meshes = [(np.asarray(box.vertices), np.asarray(box.faces), 0)]
        for j, o in enumerate(scene.objects):
            v, f = scenes.mesh(o.name)
            meshes.append((transform_points(o.world_from_object, v), f, j + 1))
        gs = st.child_slice("scenes", "grasp_ends", scene.index)
        local = slice(gs.start - g_rows.start, gs.stop - g_rows.start)
        out.append((meshes, {key: a[local] for key, a in grasps_all.items()}, gs))
    return out


FEATURE_NAMES = {"curvature": ["crv_r_concavity", "crv_g_convexity", "crv_b"]}


def render_view(raycaster: Any, grasps: dict[str, np.ndarray], grasp_start: int, cfg: RenderConfig,
                scene: int, j: int, colours: list[np.ndarray | None] | None = None) -> dict[str, Any]:
    """One view of a scene: images, points, labels and grasps (camera frame), with timings."""
    from grasplab_core.cameras import Intrinsics
    from grasplab_core.grasps import invert_transform, transform_points

    from grasplab_datagen.render.cameras import sample_camera_poses
    from grasplab_datagen.render.points import DepthNoise, augment_depth, backproject, map_contacts, sample_pixels

    d = cfg.intrinsics
    K = Intrinsics.from_dict(d)
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, scene, j]))
    t0 = time.perf_counter()
    world_from_cam = sample_camera_poses(1, rng, cfg.distance, cfg.elevation_deg, cfg.azimuth_deg)[0]
    if colours is not None:
        depth, seg, hit = raycaster.render(K, world_from_cam, hits=True)
    else:
        depth, seg = raycaster.render(K, world_from_cam)
    if cfg.depth_noise:
        depth = augment_depth(depth, rng, DepthNoise(cfg.noise_sigma, cfg.noise_clip, True))
    t1 = time.perf_counter()
    pix = sample_pixels(depth, cfg.points, rng)
    pts = backproject(depth, K, pix)
    inst = seg.reshape(-1)[pix]
    feats = None
    if colours is not None:  # interpolate the hit triangle's vertex colours at every sampled pixel
        feats = np.zeros((len(pix), 3), np.float32)
        geo, tri, uv = hit["geometry"][pix], hit["triangle"][pix], hit["uv"][pix]
        for gi in np.unique(geo[geo >= 0]):
            col = colours[gi]
            if col is None:
                continue
            m = geo == gi
            f = raycaster.faces[gi][tri[m]]
            u, v = uv[m, 0:1], uv[m, 1:2]
            feats[m] = (1 - u - v) * col[f[:, 0]] + u * col[f[:, 1]] + v * col[f[:, 2]]
    cam_from_world = invert_transform(world_from_cam)
    contacts = transform_points(cam_from_world, grasps["contacts"].astype(np.float64))
    t2 = time.perf_counter()
    point_grasp, visible = map_contacts(pts, contacts, cfg.contact_radius, positive=grasps["collision_free"],
                                         pixels=pix, K=K)
    pert = np.flatnonzero(grasps["col_kind"] == 2)
    if len(pert):
        visible[pert] = visible[grasps["source_grasp"][pert] - grasp_start]
    t3 = time.perf_counter()
    keep = np.arange(len(visible)) if cfg.all_grasps else np.flatnonzero(visible)
    row = np.full(len(visible), -1, np.int64)
    row[keep] = np.arange(len(keep))
    pg = np.where(point_grasp >= 0, row[np.maximum(point_grasp, 0)], -1).astype(np.int32)
    vg = {"cam_from_grasp": (cam_from_world @ grasps["world_from_grasp"][keep].astype(np.float64)).astype(np.float32),
          "contacts": contacts[keep].astype(np.float32), "contact_width": grasps["contact_width"][keep],
          "col_label": grasps["col_label"][keep], "visible": visible[keep],
          "scene_grasp": (grasp_start + keep).astype(np.int64)}
    return {"depth": depth, "segmentation": seg, "points": pts.astype(np.float32), "point_instance": inst,
            "point_grasp": pg, **({"point_features": feats} if feats is not None else {}), "world_from_cam": world_from_cam, "intrinsics": K.matrix, "grasps": vg,
            "stats": {"scene": scene, "view": j, "render_seconds": t1 - t0, "points_seconds": t2 - t1,
                      "mapping_seconds": t3 - t2, "positives": int((pg >= 0).sum()),
                      "visible_grasps": int(visible.sum()), "scene_grasps": int(len(visible)),
                      "valid_pixels": int((depth > 0).sum())}}


_WARM = False  # whether this process has finished a render task (the first one pays the imports)
_READER: dict[str, Any] = {}  # this process' scenes readers of its latest runs: {run token: SceneReader}
_READER_LOCK = threading.Lock()  # a user's Dask workers may run tasks in threads


def task_path(out: Path, t: int) -> Path:
    return out.with_name(out.name + TASKS_SUFFIX) / f"task-{t:07d}.npz"


def _scenes_of_run(dataset: str, run: str) -> Any:
    """The scenes reader of ``dataset`` for render run ``run``: opened (and checked) by the run's first
    task in this process, then kept for its other tasks (a new run opens it again)."""
    from grasplab_core.scenes import SceneReader

    with _READER_LOCK:
        if run not in _READER:
            while len(_READER) >= 2:  # the oldest run's reader goes (two runs may share a worker)
                _READER.pop(next(iter(_READER)))
            _READER[run] = SceneReader(scenes_store_path(dataset))
        return _READER[run]


def render_task(args: tuple[dict[str, Any], str, int, list[int], str]) -> dict[str, Any]:
    """Render the views of scenes ``scene_ids`` (task ``t`` of render run ``run``), write their rows and
    the task file."""
    global _WARM
    cfg_dict, out, t, scene_ids, run = args
    cold = not _WARM
    from grasplab_core.store import RegionWriter

    from grasplab_datagen.render.raycast import SceneRaycaster

    cfg = RenderConfig(**cfg_dict)
    out_p = Path(out)
    t0, c0 = time.perf_counter(), time.process_time()
    scenes = _scenes_of_run(cfg.dataset, run)
    geoms = scene_geometries(scenes, range(scene_ids[0], scene_ids[-1] + 1))
    load = (time.perf_counter() - t0) / len(scene_ids)  # store open and reads, shared by the scenes
    views = []
    for k, (meshes, grasps, gs) in zip(scene_ids, geoms, strict=True):
        ts = time.perf_counter()
        rc = SceneRaycaster(meshes, threads=1)
        colours = None
        if cfg.features == "curvature":
            from grasplab_datagen.curvature.scene import scene_curvature

            colours = [None] + [c for _, _, c in scene_curvature(scenes, k, cfg.crv_radius, cfg.crv_bound)]
        scene_s = (load + time.perf_counter() - ts) / cfg.views_per_scene
        for j in range(cfg.views_per_scene):
            v = render_view(rc, grasps, gs.start, cfg, k, j, colours)
            v["stats"]["scene_seconds"] = scene_s
            v["stats"]["cold"] = cold
            views.append(v)
    t1 = time.perf_counter()
    v0 = t * cfg.scenes_per_task * cfg.views_per_scene
    w = RegionWriter.open(out_p)
    big = ["depth", "segmentation", "points", "point_instance", "point_grasp"]
    if cfg.features:
        big.append("point_features")
    w.write("views", v0, **{k: np.stack([v[k] for v in views]) for k in big})
    small = {"scene_index": np.repeat(np.asarray(scene_ids, np.int64), cfg.views_per_scene),
             "intrinsics": np.stack([v["intrinsics"] for v in views]),
             "world_from_cam": np.stack([v["world_from_cam"] for v in views]),
             "n_grasps": np.array([len(v["grasps"]["contact_width"]) for v in views], np.int64)}
    for key in views[0]["grasps"]:
        small[f"grasps/{key}"] = np.concatenate([v["grasps"][key] for v in views])
    for v in views:
        v["stats"]["write_seconds"] = (time.perf_counter() - t1) / len(views)
    small["stats"] = np.array(json.dumps([v["stats"] for v in views]))
    small["schema_version"] = np.array(SCHEMA_VERSION)  # a resumed run redoes tasks of another layout
    path = task_path(out_p, t)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **small)
    _WARM = True
    return {"task": t, "views": len(views), "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0,
            "cold": cold}


def render_dataset(cfg: RenderConfig, out: str | Path, workers: int = 1, scheduler: str | None = None,
                   overwrite: bool = False, progress: bool = True) -> Path:
    """Render (or resume rendering) ``cfg.dataset`` into the views store ``out``; returns its path.

    One process renders into ``out`` at a time (a second is refused at once, naming the first).
    """
    from grasplab_core.lock import output_lock

    with output_lock(out):
        return _render_dataset(cfg, Path(out), workers, scheduler, overwrite, progress)


def _render_dataset(cfg: RenderConfig, out: Path, workers: int, scheduler: str | None, overwrite: bool,
                    progress: bool) -> Path:
    from grasplab_core.cameras import load_intrinsics
    from grasplab_core.store import RegionWriter, read_header

    src = scenes_store_path(cfg.dataset)
    if not src.exists():
        raise InputError(f"--dataset {cfg.dataset}: no scenes store there; make one with `datagen scenes --out ...`")
    from grasplab_core.scenes import SceneReader

    st = SceneReader(src).store  # its library found (relative, then absolute) and still what it was composed from
    n_avail = st.n("scenes")
    if cfg.scenes is not None and cfg.scenes > n_avail:
        raise InputError(f"--scenes {cfg.scenes}: the dataset {cfg.dataset} holds only {n_avail} scenes")
    n_scenes = cfg.scenes or n_avail
    K = load_intrinsics(cfg.camera)
    cfg = cfg.replace(intrinsics=K.to_dict(), scenes=n_scenes)
    tasks_dir = out.with_name(out.name + TASKS_SUFFIX)
    if out.exists() and not overwrite:
        old = read_header(out).get("config")
        if old is not None and _digest_of(old) == cfg.digest():
            return out  # already rendered with these options
        raise InputError(f"{out} already exists (made with other options); pass --overwrite or choose another --out")
    cfg_path = tasks_dir / "config.json"
    if cfg_path.exists() and _saved_digest(cfg_path) != cfg.digest():
        if not overwrite and any(tasks_dir.glob("task-*.npz")):
            raise InputError(f"{tasks_dir} is an interrupted render with other options; rerun with those, "
                             "or pass --overwrite to start over")
        from grasplab_core.store import PARTIAL_SUFFIX

        shutil.rmtree(tasks_dir)
        shutil.rmtree(out.with_name(out.name + PARTIAL_SUFFIX), ignore_errors=True)
    stamp = tasks_dir / "scenes_digest"  # finished tasks are views of these scenes only
    digest = str(st.header.get("content_digest"))
    if tasks_dir.exists() and (not stamp.exists() or stamp.read_text() != digest) and any(tasks_dir.glob("task-*.npz")):
        from grasplab_core.store import PARTIAL_SUFFIX

        shutil.rmtree(tasks_dir)  # the scenes store changed since the interrupted run: nothing of it is reusable
        shutil.rmtree(out.with_name(out.name + PARTIAL_SUFFIX), ignore_errors=True)
    tasks_dir.mkdir(parents=True, exist_ok=True)
    cfg.save(cfg_path)
    stamp.write_text(digest)
    n_views = n_scenes * cfg.views_per_scene
    if cfg.features not in (None, *FEATURE_NAMES):
        raise InputError(f"--features {cfg.features}: expected one of {sorted(FEATURE_NAMES)}")
    dims = {"H": K.height, "W": K.width, "N": cfg.points}
    if cfg.features:
        dims["C"] = len(FEATURE_NAMES[cfg.features])
    w = RegionWriter(out, "views", dims=dims, rows={"views": n_views},
                     optional={"views": ["point_features"]} if cfg.features else None, overwrite=overwrite,
                     shard_rows={"views": cfg.scenes_per_task * cfg.views_per_scene})
    try:
        _render_and_commit(w, cfg, out, st, src, n_scenes, workers, scheduler, progress)
    finally:
        w.release()  # a no-op after the commit; after a failure the partial store stays for a resume
    shutil.rmtree(tasks_dir, ignore_errors=True)
    return out


def _digest_of(saved: dict[str, Any]) -> str | None:
    """The digest of a saved render configuration (None when this version cannot read it: other options)."""
    try:
        return RenderConfig.from_dict(saved).digest()
    except ConfigError:
        return None


def _saved_digest(path: Path) -> str | None:
    """The digest of a saved RenderConfig (None when the file is damaged: a kill while writing it)."""
    try:
        return RenderConfig.from_dict(json.loads(path.read_text()), str(path)).digest()
    except (ValueError, TypeError, OSError, ConfigError):
        return None


class _GraspAppender:
    """The view grasps of the tasks, in order, appended in whole chunks of the group (an append that
    ends inside a chunk makes the next one rewrite it), at most :data:`APPEND_ROWS` rows held."""

    def __init__(self, writer: Any) -> None:
        from grasplab_core.spec import chunk_rows

        self.w, self.parts, self.rows, self.appended = writer, [], 0, False
        self.chunk = chunk_rows("view_grasps", "cam_from_grasp")

    def add(self, arrays: dict[str, np.ndarray]) -> None:
        self.parts.append(arrays)
        self.rows += len(next(iter(arrays.values())))
        if self.rows >= APPEND_ROWS:
            self._flush(whole_chunks=True)

    def _flush(self, whole_chunks: bool) -> None:
        if not self.parts:
            return
        cat = {k: np.concatenate([p[k] for p in self.parts]) for k in self.parts[0]}
        n = self.rows - self.rows % self.chunk if whole_chunks else self.rows
        if n or not self.appended:  # the first append clears what an interrupted commit may have left
            self.w.append("view_grasps", **{k: v[:n] for k, v in cat.items()})
            self.appended = True
        self.parts = [{k: v[n:] for k, v in cat.items()}] if n < self.rows else []
        self.rows -= n

    def finish(self) -> None:
        """Append what is left (the group's last, partial chunk)."""
        self._flush(whole_chunks=False)


APPEND_ROWS = 1 << 18  # view grasps held before an append (~46 MB): memory stays bounded for any store


def _task_is_current(path: Path) -> bool:
    """Whether a render task file is there and was written with this schema (else the task is redone)."""
    from grasplab_datagen.scenes.build import part_is_current

    if not path.exists():
        return False
    try:
        with np.load(path, allow_pickle=False) as z:
            return part_is_current(z)
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile):  # damaged (written atomically, so by hand)
        return False


def _render_and_commit(w: Any, cfg: RenderConfig, out: Path, st: Any, src: Path, n_scenes: int, workers: int,
                       scheduler: str | None, progress: bool) -> None:
    """Render the tasks not done yet, then write the small arrays and the view grasps and commit."""
    from grasplab_core.parallel import run_tasks
    from grasplab_core.store import reference

    p = cfg.scenes_per_task
    n_tasks = -(-n_scenes // p)
    todo = [t for t in range(n_tasks) if not _task_is_current(task_path(out, t))]
    t0 = time.perf_counter()
    run = uuid.uuid4().hex  # the workers open the scenes store once per run (their first task), not per task
    args = [(cfg.to_dict(), str(out), t, list(range(t * p, min((t + 1) * p, n_scenes))), run) for t in todo]
    done = list(run_tasks(render_task, args, workers=workers, scheduler=scheduler, desc="render tasks",
                          progress=progress))
    wall = time.perf_counter() - t0
    small: dict[str, list[np.ndarray]] = {"scene_index": [], "intrinsics": [], "world_from_cam": [], "n_grasps": []}
    grasps = _GraspAppender(w)
    stats: list[dict[str, Any]] = []
    for t in range(n_tasks):
        with np.load(task_path(out, t), allow_pickle=False) as z:
            for key in small:
                small[key].append(z[key])
            grasps.add({k[7:]: z[k] for k in z.files if k.startswith("grasps/")})
            stats.extend(json.loads(str(z["stats"])))
    grasps.finish()
    cat = {k: np.concatenate(v) for k, v in small.items()}
    w.write("views", 0, scene_index=cat["scene_index"], intrinsics=cat["intrinsics"],
            world_from_cam=cat["world_from_cam"], grasp_ends=np.cumsum(cat["n_grasps"]))
    w.commit(attrs={"config": cfg.to_dict(), "scenes_store": str(src.resolve()),
                    "references": {"scenes": reference(src)},
                    "feature_names": FEATURE_NAMES.get(cfg.features or "", []),
                    "variant": st.header.get("variant"), "timing": _timing(stats, done, wall, workers, scheduler)})


def _timing(stats: list[dict[str, Any]], done: list[dict[str, Any]], wall: float, workers: int,
            scheduler: str | None) -> dict[str, Any]:
    """Per-view costs. A task is one process on one core (ray casting with one thread), so its
    time per view, from opening the scenes store to renaming its task file, is the end-to-end
    cost per core: the larger of its wall and CPU seconds (helper threads, such as Zarr's, count
    against it). The stages split it (``scene``: reading the scenes and building the
    ray-casting scene; ``write``: the Zarr rows). The first task of each process pays the imports
    (open3d, trimesh, scipy), a start-up cost rather than a per-view one, so the figures are
    over the other tasks when there are any (``cold_tasks`` counts the first ones). Tasks of an
    earlier, interrupted run are in the stages but not in ``seconds_per_view``."""
    warm = [s for s in stats if not s.get("cold", False)] or stats

    def mean(k: str) -> float:
        return float(np.mean([s.get(k, 0.0) for s in warm]))

    runs = [d for d in done if not d.get("cold", False)] or done
    n_done = sum(d["views"] for d in runs)
    stage_sum = sum(mean(f"{k}_seconds") for k in ("scene", "render", "points", "mapping", "write"))
    per_view = sum(d["seconds"] for d in runs) / n_done if n_done else stage_sum
    cpu = sum(d["cpu_seconds"] for d in runs) / n_done if n_done else None
    return {"views": len(stats), "seconds_per_view": per_view, "cpu_seconds_per_view": cpu,
            "views_per_second_per_core": 1.0 / max(per_view, cpu or 0.0),
            "stages_seconds_per_view": stage_sum, "cold_tasks": sum(1 for d in done if d.get("cold", False)),
            "warm_tasks": sum(1 for d in done if not d.get("cold", False)),
            "scene_seconds_per_view": mean("scene_seconds"), "render_seconds_per_view": mean("render_seconds"),
            "points_seconds_per_view": mean("points_seconds"), "mapping_seconds_per_view": mean("mapping_seconds"),
            "write_seconds_per_view": mean("write_seconds"),
            "positives_per_view": mean("positives"), "visible_grasps_per_view": mean("visible_grasps"),
            "last_run_wall_seconds": wall, "last_run_workers": None if scheduler else workers}


def views_summary(path: str | Path) -> dict[str, Any]:
    """Views, points, positives per view, label balance, bytes and chunking of a views store."""
    from grasplab_core.reader import ViewReader

    r = ViewReader(path)
    st = r.store
    n = len(r)
    g = st["view_grasps"]
    label = np.asarray(g["col_label"][:])
    n_g = np.diff(np.concatenate([[0], r.grasp_ends]))
    pos = []
    for i in range(min(n, 64)):  # positives from the labels of (up to) the first 64 views
        pos.append(int((np.asarray(st["views"]["point_grasp"][i]) >= 0).sum()))
    size = sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())
    chunks = {k: list(st["views"][k].chunks) for k in st["views"]}
    shards = {k: list(st["views"][k].shards) for k in st["views"] if st["views"][k].shards}
    out = {"path": str(path), "schema_version": st.header["schema_version"], "variant": st.header.get("variant"),
           "views": n, "scenes": int(len(np.unique(r.scene_index))), "dims": st.dims,
           "points_per_view": st.dims.get("N"), "grasps_per_view": {"mean": float(n_g.mean()) if n else 0.0,
                                                                   "min": int(n_g.min()) if n else 0,
                                                                   "max": int(n_g.max()) if n else 0},
           "positive_points_per_view": {"mean": float(np.mean(pos)) if pos else 0.0,
                                        "fraction": float(np.mean(pos)) / st.dims["N"] if pos else 0.0,
                                        "views_counted": len(pos)},
           "bytes": size, "bytes_per_view": size / n if n else 0, "files": sum(1 for f in Path(path).rglob("*") if f.is_file()),
           "chunks": chunks, "shards": shards,
           "timing": st.header.get("timing", {})}
    if (label >= 0).any():
        out["col_labels"] = {"valid": int((label == 0).sum()), "colliding": int((label == 1).sum()),
                             "valid_fraction": float((label == 0).mean())}
    return out
