"""Where frames and predictions come from: our views stores, or a GraspNet-1Billion root on disk.

**Embedded** (``--data SHARDS.zarr``): frame ``v`` is view ``v`` of a views store; its scene and the
meshes come from :class:`grasplab_core.scenes.SceneReader` (the scenes store the views were rendered
from, its object library). Predictions live in a folder with one file per view, camera frame of that view:

* ``%06d.npy``: (n, 17) GraspNet-1Billion rows (score, width, height, depth, R row-major with
  columns approach / width / height, translation, object id); or
* ``%06d.npz``: ours, ``cam_from_grasp`` (n, 4, 4) Panda hand poses (ACRONYM frame), ``opening`` (n,)
  the gripper opening, m (the rows' width) and ``score`` (n,), converted with
  :func:`grasplab_core.grasps.pose_to_graspnet` (a file of version 1 names the opening ``width``).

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
from grasplab_core.graspnet import SPLITS, GraspNetLayout, model_file
from grasplab_core.gripper import MAX_OPENING
from grasplab_core.sampling import voxel_downsample

from grasplab_evaluation.ap import Frame, FrameObject
from grasplab_evaluation.geometry import ForceClosure, SdfForceClosure, table_points
from grasplab_evaluation.protocol import Protocol

GRASPNET_SPLITS = SPLITS
"""GraspNet-1Billion's splits (:data:`grasplab_core.graspnet.SPLITS`)."""


# --- predictions ----------------------------------------------------------------------------------

def load_rows(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Prediction rows (n, 17) of one frame, their row numbers in the file, and the warnings (never raises).

    The rows keep the file's dtype when it is float32 or float64 (graspnetAPI clips the widths in
    the array as loaded, so a float32 dump clips to float32(0.1)); anything else becomes float64.
    """
    from grasplab_core.artefacts import read_artefact
    from grasplab_core.errors import InputError
    from grasplab_core.grasps import pose_to_graspnet

    none = np.zeros((0, 17)), np.zeros(0, np.int64)
    if not path.exists():
        return *none, [f"{path}: missing, the frame scores 0"]
    try:
        if path.suffix == ".npz":
            z = read_artefact(path, "grasps", ("cam_from_grasp", "opening", "score"))
            rows = pose_to_graspnet(z["cam_from_grasp"], z["opening"], z["score"])
        else:
            rows = read_artefact(path, "graspnet_rows")[""]
    except InputError as e:  # any unreadable or malformed file: the frame scores zero
        return *none, [f"{e}; the frame scores 0"]
    except Exception as e:  # noqa: BLE001 - e.g. a non-rotation in the poses: the frame scores zero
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


@dataclass
class EmbeddedSource:
    """Frames = the views of one of our views stores."""

    views: str

    def __post_init__(self) -> None:
        from grasplab_core.errors import StoreError
        from grasplab_core.reader import ViewReader
        from grasplab_core.scenes import SceneReader
        from grasplab_core.store import check_references

        r = ViewReader(self.views)  # files checked against the manifest, camera poses rigid
        self.n = len(r)
        self.scene_index = r.scene_index
        self.world_from_cam = r.world_from_cam
        # the scenes and their library, found relative to the views (a moved tree) or where they were, and
        # still what the views were rendered from (content digests; every mesh's hash before its first use)
        self.scenes = SceneReader.of_views(r)
        problems = check_references(self.scenes.path, self.scenes.header)
        if problems:
            raise StoreError(problems[0])
        self.scenes_path = self.scenes.path
        if self.n and int(self.scene_index.max()) >= len(self.scenes):
            raise StoreError(f"{self.views}: views/scene_index reaches scene {int(self.scene_index.max())}, but "
                             f"{self.scenes_path} holds {len(self.scenes)} scenes; render the views again")
        self.split = self.scenes.split
        self.library = str(self.scenes.library)
        self.identity = {"views": str(Path(self.views).resolve()), "scenes": str(Path(self.scenes_path).resolve()),
                         "library": self.library, "split": self.split,
                         "views_digest": r.store.header.get("content_digest"),
                         "render_config": r.store.header.get("config"), "variant": self.scenes.header.get("variant")}

    def keys(self) -> list[str]:
        return [f"{v:06d}" for v in range(self.n)]

    def frame(self, key: str, proto: Protocol) -> Frame:
        v = int(key)
        scene = self.scenes.scene(int(self.scene_index[v]))
        cam_from_world = np.linalg.inv(self.world_from_cam[v])
        objects = []
        for o in scene.objects:
            pts, fc = _model(str(o.mesh), proto.model_voxel)
            t = cam_from_world @ o.world_from_object
            objects.append(FrameObject(o.name, pts @ t[:3, :3].T + t[:3, 3], t, fc))
        ext = scene.support_extents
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

def transform_points(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(n, 3) ``pose @ [p, 1]`` computed as graspnetAPI's ``transform_points`` (one matrix product)."""
    homog = np.concatenate([points, np.ones((len(points), 1), points.dtype)], axis=-1)
    if len(points) == 1:  # numpy takes another BLAS path for one column; the reference never has one
        return np.matmul(pose, np.concatenate([homog, homog]).T).T[:1, :3]
    return np.matmul(pose, homog.T).T[:, :3]


def _read_ply_points(path: Path) -> np.ndarray:
    """(n, 3) float64 vertex positions of a PLY file (ASCII or binary), as Open3D reads them."""
    import open3d as o3d

    pts = np.asarray(o3d.io.read_point_cloud(str(path)).points, np.float64)
    if len(pts) == 0:
        raise InputError(f"{path}: no points (a GraspNet model's nontextured.ply holds its point model)")
    return pts


@lru_cache(maxsize=512)
def _graspnet_model(root: str, oid: int, voxel: float) -> tuple[np.ndarray, ForceClosure | SdfForceClosure]:
    ply, obj = model_file(root, oid, "nontextured.ply"), model_file(root, oid, "textured.obj")
    pts = voxel_downsample(_read_ply_points(ply), voxel)
    sdf = model_file(root, oid, "textured.sdf", required=False)
    if sdf.exists():  # the reference's contact model: dexnet on the signed-distance grid
        return pts, SdfForceClosure.from_file(str(sdf))
    v, f = _mesh(str(obj))
    return pts, ForceClosure(v, f)


class _Table:
    """The reference's 1 m table grid (125 x 125 x 6 points, table frame) and the part of it near a box."""

    def __init__(self, proto: Protocol) -> None:
        n_xy, n_z = int(1.0 / proto.table_grid), int(proto.table_thickness / proto.table_grid)
        self.x = np.linspace(0, 1.0, n_xy) - 0.5  # create_table_points(1, 1, 0.05, dx=-0.5, dy=-0.5, dz=-0.05)
        self.z = np.linspace(0, proto.table_thickness, n_z) - proto.table_thickness

    def near(self, cam_from_table: np.ndarray, boxes: list[tuple[np.ndarray, np.ndarray]]
             ) -> tuple[np.ndarray, list[np.ndarray]]:
        """Camera-frame table points that can lie in one of the camera-frame boxes [lo, hi] (a superset),
        (m, 3), and per box the rows of them that can lie in it.

        Each box is taken to the table frame (its corners' bounding box, widened by 1 um), the
        grid points inside any of them are moved to the camera frame by ``transform_points``:
        the same values as moving the whole grid, for a fraction of the work.
        """
        table_from_cam = np.linalg.inv(cam_from_table)
        shape = (len(self.x), len(self.x), len(self.z))
        ranges = []
        for lo, hi in boxes:
            corners = np.array([[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])])
            c = corners @ table_from_cam[:3, :3].T + table_from_cam[:3, 3]
            tlo, thi = c.min(0) - 1e-6, c.max(0) + 1e-6
            ix = np.flatnonzero((self.x >= tlo[0]) & (self.x <= thi[0]))
            iy = np.flatnonzero((self.x >= tlo[1]) & (self.x <= thi[1]))
            iz = np.flatnonzero((self.z >= tlo[2]) & (self.z <= thi[2]))
            ranges.append(None if not (len(ix) and len(iy) and len(iz)) else
                          (slice(ix[0], ix[-1] + 1), slice(iy[0], iy[-1] + 1), slice(iz[0], iz[-1] + 1)))
        sel = np.zeros(shape, bool)
        for r in ranges:
            if r is not None:
                sel[r] = True
        i, j, k = np.nonzero(sel)
        if not len(i):
            return np.zeros((0, 3)), [np.zeros(0, np.int64) for _ in boxes]
        row = np.full(shape, -1, np.int64)
        row[i, j, k] = np.arange(len(i))
        per_box = [np.zeros(0, np.int64) if r is None else row[r].reshape(-1) for r in ranges]
        return transform_points(np.stack([self.x[i], self.x[j], self.z[k]], 1), cam_from_table), per_box


@dataclass
class GraspNetSource:
    """Frames of a GraspNet-1Billion root: every annotated frame of the split's scenes found on disk.

    Frames are built as graspnetAPI's ``eval_scene`` builds them: the objects and their order
    from annotation 0, poses from each frame's annotation (float32, :func:`grasplab_core.graspnet.graspnet_pose`), model
    points voxelised once and moved by ``transform_points``, the table grid moved by the inverse
    of ``cam0_wrt_table @ camera_poses[frame]`` (only the part that can reach an object's crop).
    """

    root: str
    camera: str
    split: str

    def __post_init__(self) -> None:
        self.layout = GraspNetLayout(self.root, self.camera)
        self.scenes = self.layout.split_scenes(self.split)
        missing = len(SPLITS[self.split]) - len(self.scenes)
        if not self.scenes:
            raise InputError(f"--graspnet-root {self.root}: none of the {self.split} scenes "
                             f"{SPLITS[self.split].start}-{SPLITS[self.split].stop - 1} is there")
        if missing:
            warnings.warn(f"{missing} scenes of the {self.split} split are missing under {self.layout.root / 'scenes'}; "
                          f"evaluating {len(self.scenes)}", stacklevel=2)
        self.identity = {"graspnet_root": str(Path(self.root).resolve()), "camera": self.camera, "split": self.split,
                         "scenes": self.scenes}
        self._order: dict[int, list[int]] = {}

    def _dir(self, scene: int) -> Path:
        return self.layout.camera_dir(scene)

    def keys(self) -> list[str]:
        return [f"{s:04d}/{a:04d}" for s in self.scenes for a in self.layout.frames(s)]

    def _scene_order(self, s: int) -> list[int]:
        """The object order of a scene (annotation 0), read once."""
        if s not in self._order:
            self._order = {s: [oid for oid, _ in self.layout.annotation(s, 0)]}  # scenes come one after the other
        return self._order[s]

    def frame(self, key: str, proto: Protocol) -> Frame:
        s, a = (int(x) for x in key.split("/"))
        order = self._scene_order(s)
        ann = self.layout.annotation(s, a)
        if [oid for oid, _ in ann] != order:
            raise InputError(f"{self.layout.frame_file(s, 'annotations', a)}: its objects {[o for o, _ in ann]} are "
                             f"not those of annotation 0000 {order} in the same order (graspnetAPI pairs them by position)")
        objects = []
        for oid, pose in ann:
            pts, fc = _graspnet_model(self.root, oid, proto.model_voxel)
            objects.append(FrameObject(str(oid), transform_points(pts, pose), pose, fc))
        cam_from_table = self.layout.cam_from_table(s, a)
        m = proto.crop_margin
        boxes = [(o.model_points.min(0) - m, o.model_points.max(0) + m) for o in objects]
        table, near = _TABLES.setdefault(proto.table_grid, _Table(proto)).near(cam_from_table, boxes)
        return Frame(key, objects, table, near)

    def prediction_path(self, predictions: str, key: str) -> Path:
        s, a = (int(x) for x in key.split("/"))
        return self.layout.dump_path(predictions, s, a)

    def group_of(self, key: str) -> str:
        return f"scene_{key.split('/')[0]}"


_TABLES: dict[float, _Table] = {}


def write_oracle(views: str, out: str | Path, seed: int = 0, opening: float = MAX_OPENING) -> int:
    """Predictions from a views store's own ground truth (valid grasps) in our ``.npz`` format.

    Every view gets its valid (``col_label <= 0``) grasps with the Panda opening as ``opening`` and a
    seeded random score; returns the number of files written. The AP of this oracle is the
    ceiling a perfect predictor of the dataset's labels reaches under the GraspNet protocol.
    """
    from grasplab_core.artefacts import write_artefact
    from grasplab_core.predictions import clear_predictions
    from grasplab_core.reader import ViewReader

    r = ViewReader(views)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    clear_predictions(out)
    rng = np.random.default_rng(seed)
    for i in range(len(r)):
        g = r[i]["grasps"]
        ok = g["col_label"] <= 0
        write_artefact(out / f"{i:06d}.npz", "grasps", {
            "cam_from_grasp": g["cam_from_grasp"][ok].astype(np.float64), "opening": np.full(int(ok.sum()), opening),
            "score": rng.random(int(ok.sum()))})
    from grasplab_core.predictions import write_manifest

    write_manifest(out, [f"{i:06d}" for i in range(len(r))], views, r.store.header.get("content_digest"),
                   model="oracle", seed=seed)
    return len(r)
