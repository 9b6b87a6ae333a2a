"""Where frames and predictions come from: our views stores, or a GraspNet-1Billion root on disk.

**Embedded** (``--data SHARDS.zarr``): frame ``v`` is view ``v`` of a views store; its scene comes
from the scenes store named in the views header, the meshes from that scene store's object
library. Predictions live in a folder with one file per view, camera frame of that view:

* ``%06d.npy``: (n, 17) GraspNet-1Billion rows (score, width, height, depth, R row-major with
  columns approach / width / height, translation, object id); or
* ``%06d.npz``: ours, ``cam_from_grasp`` (n, 4, 4) Panda hand poses (ACRONYM frame), ``width`` (n,)
  and ``score`` (n,), converted with :func:`grasplab_core.grasps.pose_to_graspnet`.

**GraspNet-1Billion** (``--graspnet-root ROOT --camera realsense|kinect``): the published layout
(``scenes/scene_%04d/<camera>/annotations/%04d.xml``, ``camera_poses.npy``, ``cam0_wrt_table.npy``,
``models/%03d/nontextured.ply`` and ``textured.obj``); predictions as graspnet-baseline dumps them,
``DUMP/scene_%04d/<camera>/%04d.npy``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.grasps import quaternion_matrix
from grasplab_core.sampling import voxel_downsample

from grasplab_evaluation.ap import Frame, FrameObject
from grasplab_evaluation.geometry import ForceClosure, SdfForceClosure, table_points
from grasplab_evaluation.protocol import Protocol

GRASPNET_SPLITS = {"seen": range(100, 130), "similar": range(130, 160), "novel": range(160, 190),
                   "test": range(100, 190), "train": range(0, 100)}


# --- predictions ----------------------------------------------------------------------------------

def load_rows(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Prediction rows (n, 17) of one frame, their row numbers in the file, and the warnings (never raises).

    The rows keep the file's dtype when it is float32 or float64 (graspnetAPI clips the widths in
    the array as loaded, so a float32 dump clips to float32(0.1)); anything else becomes float64.
    """
    from grasplab_core.grasps import pose_to_graspnet

    none = np.zeros((0, 17)), np.zeros(0, np.int64)
    if not path.exists():
        return *none, [f"{path}: missing, the frame scores 0"]
    try:
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in ("cam_from_grasp", "width", "score") if k not in z.files]
                if missing:
                    return *none, [f"{path}: missing keys {missing}, the frame scores 0"]
                rows = pose_to_graspnet(z["cam_from_grasp"], z["width"], z["score"])
        else:
            rows = np.load(path, allow_pickle=False)
    except Exception as e:  # any unreadable file: the frame scores zero
        return *none, [f"{path}: unreadable ({type(e).__name__}: {e}), the frame scores 0"]
    rows = np.asarray(rows)
    if rows.dtype not in (np.float32, np.float64):
        try:
            rows = rows.astype(np.float64)
        except (TypeError, ValueError):
            return *none, [f"{path}: dtype {rows.dtype}, expected float GraspNet rows; the frame scores 0"]
    if rows.size == 0:
        return *none, [f"{path}: no grasps, the frame scores 0"]
    if rows.ndim != 2 or rows.shape[1] != 17:
        return *none, [f"{path}: shape {rows.shape}, expected (n, 17) GraspNet rows; the frame scores 0"]
    warn = []
    bad_nan = ~np.isfinite(rows).all(axis=1)
    rot = rows[:, 4:13].astype(np.float64).reshape(-1, 3, 3)
    with np.errstate(invalid="ignore"):
        err = np.abs(rot @ np.swapaxes(rot, 1, 2) - np.eye(3)).max(axis=(1, 2))
        det = np.linalg.det(np.where(np.isfinite(rot), rot, 0))
    bad_rot = ~bad_nan & ((err > 1e-3) | (det < 0))
    for name, bad in (("NaN or inf values", bad_nan), ("a non-orthonormal rotation", bad_rot)):
        if bad.any():
            first = np.flatnonzero(bad)[:5].tolist()
            warn.append(f"{path}: {int(bad.sum())} rows with {name} (rows {first}...) dropped")
    ok = np.flatnonzero(~(bad_nan | bad_rot))
    return rows[ok], ok, warn


# --- embedded datasets ----------------------------------------------------------------------------

@lru_cache(maxsize=4096)
def _mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    m = trimesh.load(path, force="mesh", process=False)
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


@lru_cache(maxsize=4096)
def _model(path: str, voxel: float, density: float = 5e4) -> tuple[np.ndarray, ForceClosure]:
    """Voxelised area-uniform surface samples (object frame) and the force-closure tester of a mesh."""
    from grasplab_core.sampling import sample_triangles

    v, f = _mesh(path)
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    pts, _ = sample_triangles(tri, max(2000, int(area * density)), np.random.default_rng(0))
    return voxel_downsample(np.concatenate([pts, v]), voxel), ForceClosure(v, f)


@lru_cache(maxsize=8)
def _scenes_and_meshes(scenes_path: str, library: str) -> tuple[object, dict[str, str]]:
    """The scenes store and the library's name -> mesh path, opened once per process (not per frame)."""
    from grasplab_core.store import open_store

    lib = open_store(Path(library) / "library.zarr", kind="library")
    return (open_store(scenes_path, kind="scenes"),
            dict(zip(lib["objects"].strings("name"), lib["objects"].strings("mesh_path"), strict=True)))


@dataclass
class EmbeddedSource:
    """Frames = the views of one of our views stores."""

    views: str

    def __post_init__(self) -> None:
        from grasplab_core.reader import ViewReader
        from grasplab_core.store import open_store

        r = ViewReader(self.views)
        self.n = len(r)
        self.scene_index = r.scene_index
        self.world_from_cam = r.world_from_cam
        scenes_path = r.store.header.get("scenes_store")
        if not scenes_path or not Path(scenes_path).exists():
            raise InputError(f"{self.views}: its scenes store {scenes_path!r} is not there; evaluation needs it")
        self.scenes_path = scenes_path
        sc = open_store(scenes_path, kind="scenes")
        self.split = sc.header.get("config", {}).get("split")
        lib = Path(sc.header.get("library", ""))
        if not (lib / "library.zarr").exists():
            raise InputError(f"{scenes_path}: its library {lib} is not there; evaluation needs the meshes")
        self.library = str(lib)
        self.identity = {"views": str(Path(self.views).resolve()), "scenes": str(Path(scenes_path).resolve()),
                         "library": self.library, "split": self.split,
                         "render_config": r.store.header.get("config"), "variant": sc.header.get("variant")}

    def keys(self) -> list[str]:
        return [f"{v:06d}" for v in range(self.n)]

    def frame(self, key: str, proto: Protocol) -> Frame:
        v = int(key)
        sc, mesh_of = _scenes_and_meshes(self.scenes_path, self.library)
        k = int(self.scene_index[v])
        cam_from_world = np.linalg.inv(self.world_from_cam[v])
        os_ = sc.child_slice("scenes", "object_ends", k)
        names = sc["scene_objects"].strings("object_name")[os_]
        poses = np.asarray(sc["scene_objects"]["world_from_object"][os_])
        objects = []
        for name, pose in zip(names, poses, strict=True):
            pts, fc = _model(str(Path(self.library) / mesh_of[name]), proto.model_voxel)
            t = cam_from_world @ pose
            objects.append(FrameObject(name, pts @ t[:3, :3].T + t[:3, 3], t, fc))
        ext = np.asarray(sc["scenes"]["support_extents"][k])
        table = table_points(float(ext[0]), float(ext[1]), proto.table_thickness, proto.table_grid)
        table = table @ cam_from_world[:3, :3].T + cam_from_world[:3, 3]  # world = table frame (top at z = 0)
        return Frame(key, objects, table)

    def prediction_path(self, predictions: str, key: str) -> Path:
        d = Path(predictions)
        npy = d / f"{key}.npy"
        return npy if npy.exists() or not (d / f"{key}.npz").exists() else d / f"{key}.npz"

    def group_of(self, key: str) -> str:
        return f"scene_{int(self.scene_index[int(key)]):06d}"


# --- GraspNet-1Billion root -----------------------------------------------------------------------

def read_annotation(path: Path) -> list[tuple[int, np.ndarray]]:
    """(object id, 4x4 model->camera pose) per ``<obj>`` of a GraspNet annotation xml."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise InputError(f"{path}: not a GraspNet annotation xml ({e})") from None
    out = []
    for obj in root.iter("obj"):
        try:
            oid = int(obj.findtext("obj_id"))
            pos = np.array([float(x) for x in obj.findtext("pos_in_world").split()])
            quat = np.array([float(x) for x in obj.findtext("ori_in_world").split()])
        except (TypeError, ValueError, AttributeError):
            raise InputError(f"{path}: an <obj> lacks obj_id / pos_in_world / ori_in_world") from None
        t = np.eye(4)
        t[:3, :3] = quaternion_matrix(quat)
        t[:3, 3] = pos
        out.append((oid, t))
    return out


@lru_cache(maxsize=512)
def _graspnet_model(root: str, oid: int, voxel: float) -> tuple[np.ndarray, ForceClosure | SdfForceClosure]:
    import trimesh

    d = Path(root) / "models" / f"{oid:03d}"
    ply, obj = d / "nontextured.ply", d / "textured.obj"
    for p in (ply, obj):
        if not p.exists():
            raise InputError(f"{p}: missing; a GraspNet-1Billion root needs models/{oid:03d}/nontextured.ply and textured.obj")
    cloud = trimesh.load(ply, process=False)
    pts = np.asarray(cloud.vertices, np.float64)
    sdf = d / "textured.sdf"
    if sdf.exists():  # the reference's contact model: dexnet on the signed-distance grid
        return voxel_downsample(pts, voxel), SdfForceClosure.from_file(str(sdf))
    v, f = _mesh(str(obj))
    return voxel_downsample(pts, voxel), ForceClosure(v, f)


@dataclass
class GraspNetSource:
    """Frames of a GraspNet-1Billion root: every annotated frame of the split's scenes found on disk."""

    root: str
    camera: str
    split: str

    def __post_init__(self) -> None:
        if self.split not in GRASPNET_SPLITS:
            raise InputError(f"--split {self.split}: GraspNet-1Billion splits are {sorted(GRASPNET_SPLITS)}")
        if self.camera not in ("realsense", "kinect"):
            raise InputError(f"--camera {self.camera}: GraspNet-1Billion cameras are realsense and kinect")
        base = Path(self.root) / "scenes"
        if not base.is_dir():
            raise InputError(f"--graspnet-root {self.root}: no scenes/ folder; expected the published layout")
        self.scenes = [s for s in GRASPNET_SPLITS[self.split] if (base / f"scene_{s:04d}" / self.camera).is_dir()]
        missing = len(GRASPNET_SPLITS[self.split]) - len(self.scenes)
        if not self.scenes:
            raise InputError(f"--graspnet-root {self.root}: none of the {self.split} scenes "
                             f"{GRASPNET_SPLITS[self.split].start}-{GRASPNET_SPLITS[self.split].stop - 1} is there")
        if missing:
            warnings.warn(f"{missing} scenes of the {self.split} split are missing under {base}; evaluating "
                          f"{len(self.scenes)}", stacklevel=2)
        self.identity = {"graspnet_root": str(Path(self.root).resolve()), "camera": self.camera, "split": self.split,
                         "scenes": self.scenes}

    def _dir(self, scene: int) -> Path:
        return Path(self.root) / "scenes" / f"scene_{scene:04d}" / self.camera

    def keys(self) -> list[str]:
        out = []
        for s in self.scenes:
            anns = sorted(self._dir(s).glob("annotations/*.xml"))
            out.extend(f"{s:04d}/{int(a.stem):04d}" for a in anns)
        return out

    def frame(self, key: str, proto: Protocol) -> Frame:
        s, a = (int(x) for x in key.split("/"))
        d = self._dir(s)
        try:
            cam_poses = np.load(d / "camera_poses.npy")
            align = np.load(d / "cam0_wrt_table.npy")
        except OSError as e:
            raise InputError(f"{d}: needs camera_poses.npy and cam0_wrt_table.npy ({e})") from None
        order = [oid for oid, _ in read_annotation(d / "annotations" / "0000.xml")]
        poses = dict(read_annotation(d / "annotations" / f"{a:04d}.xml"))
        objects = []
        for oid in order:
            pts, fc = _graspnet_model(self.root, oid, proto.model_voxel)
            t = poses[oid]
            objects.append(FrameObject(str(oid), pts @ t[:3, :3].T + t[:3, 3], t, fc))
        cam_from_table = np.linalg.inv(align @ cam_poses[a])
        table = table_points(1.0, 1.0, proto.table_thickness, proto.table_grid)
        return Frame(key, objects, table @ cam_from_table[:3, :3].T + cam_from_table[:3, 3])

    def prediction_path(self, predictions: str, key: str) -> Path:
        s, a = key.split("/")
        return Path(predictions) / f"scene_{s}" / self.camera / f"{a}.npy"

    def group_of(self, key: str) -> str:
        return f"scene_{key.split('/')[0]}"


def write_oracle(views: str, out: str | Path, seed: int = 0, opening: float = 0.08) -> int:
    """Predictions from a views store's own ground truth (valid grasps) in our ``.npz`` format.

    Every view gets its valid (``col_label <= 0``) grasps with the Panda opening as width and a
    seeded random score; returns the number of files written. The AP of this oracle is the
    ceiling a perfect predictor of the dataset's labels reaches under the GraspNet protocol.
    """
    import os

    from grasplab_core.reader import ViewReader

    r = ViewReader(views)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    for i in range(len(r)):
        g = r[i]["grasps"]
        ok = g["col_label"] <= 0
        path = out / f"{i:06d}.npz"
        tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
        with open(tmp, "wb") as f:
            np.savez(f, cam_from_grasp=g["cam_from_grasp"][ok].astype(np.float64), width=np.full(int(ok.sum()), opening),
                     score=rng.random(int(ok.sum())))
        tmp.replace(path)
    return len(r)
