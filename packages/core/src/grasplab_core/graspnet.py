"""The GraspNet-1Billion layout, read in one place (datagen, models and evaluation all read it here).

The published layout (and graspnetAPI's conventions)::

    ROOT/scenes/scene_%04d/object_id_list.txt          the scene's object ids
    ROOT/scenes/scene_%04d/<camera>/annotations/%04d.xml  per frame: every <obj>'s obj_id, pos_in_world,
                                                       ori_in_world (quaternion w x y z), model -> camera
    ROOT/scenes/scene_%04d/<camera>/camera_poses.npy   (F, 4, 4) camera poses relative to frame 0
    ROOT/scenes/scene_%04d/<camera>/cam0_wrt_table.npy (4, 4) frame 0's camera in the table frame
    ROOT/scenes/scene_%04d/<camera>/{depth,label,crv}/%04d.png, meta/%04d.mat
    ROOT/models/%03d/{textured.obj, nontextured.ply, textured.sdf}
    DUMP/scene_%04d/<camera>/%04d.npy                  predictions as graspnet-baseline dumps them

``<camera>`` is ``realsense`` or ``kinect``; the splits are graspnetAPI's scene ranges
(:data:`SPLITS`). Depth images are uint16 in millimetres (``factor_depth`` of the meta, 1000);
labels are obj_id + 1 (0 = background); a meta holds ``poses`` (3, 4, N) object -> camera,
``cls_indexes`` (1, N) = obj_id + 1, ``intrinsic_matrix`` and ``factor_depth``. Annotation poses
are parsed as graspnetAPI parses them (:func:`graspnet_pose`: to the last bit, float32), so every
package sees the objects where graspnetAPI does. Every missing or unreadable file is one
:class:`~grasplab_core.errors.InputError` naming it.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from grasplab_core.errors import InputError

SPLITS: dict[str, range] = {"seen": range(100, 130), "similar": range(130, 160), "novel": range(160, 190),
                            "test": range(100, 190), "train": range(0, 100)}
"""Scene ids of GraspNet-1Billion's splits (graspnetAPI)."""
CAMERAS = ("realsense", "kinect")
INTRINSICS = {"realsense": (1280, 720, 927.17, 927.37, 651.32, 349.62),
              "kinect": (1280, 720, 631.55, 631.21, 638.43, 366.50)}
"""graspnetAPI's fixed intrinsics (``utils.get_camera_intrinsic``): width, height, fx, fy, cx, cy."""


def graspnet_pose(position: list[float], quaternion: list[float]) -> np.ndarray:
    """(4, 4) float32 model -> camera pose as graspnetAPI parses an annotation ``<obj>``.

    graspnetAPI turns the quaternion (w, x, y, z) into static-xyz Euler angles, to degrees and
    back, then into a rotation matrix, and stores the pose in float32 (``xmlReader`` +
    ``parse_posevector``, with transforms3d's formulas). The same arithmetic here, operation for
    operation, so that every package sees the same object poses as graspnetAPI to the last bit.
    """
    w, x, y, z = (float(v) for v in quaternion)
    nq = w * w + x * x + y * y + z * z
    if nq < np.finfo(np.float64).eps:
        m = np.eye(3)
    else:
        s = 2.0 / nq
        X, Y, Z = x * s, y * s, z * s
        wX, wY, wZ = w * X, w * Y, w * Z
        xX, xY, xZ = x * X, x * Y, x * Z
        yY, yZ, zZ = y * Y, y * Z, z * Z
        m = np.array([[1.0 - (yY + zZ), xY - wZ, xZ + wY], [xY + wZ, 1.0 - (xX + zZ), yZ - wX],
                      [xZ - wY, yZ + wX, 1.0 - (xX + yY)]])
    cy = math.sqrt(m[0, 0] * m[0, 0] + m[1, 0] * m[1, 0])
    if cy > np.finfo(float).eps * 4.0:
        ax, ay, az = math.atan2(m[2, 1], m[2, 2]), math.atan2(-m[2, 0], cy), math.atan2(m[1, 0], m[0, 0])
    else:
        ax, ay, az = math.atan2(-m[1, 2], m[1, 1]), math.atan2(-m[2, 0], cy), 0.0
    ai, aj, ak = (a * (180.0 / np.pi) / 180.0 * np.pi for a in (ax, ay, az))
    si, sj, sk = math.sin(ai), math.sin(aj), math.sin(ak)
    ci, cj, ck = math.cos(ai), math.cos(aj), math.cos(ak)
    cc, cs, sc, ss = ci * ck, ci * sk, si * ck, si * sk
    pose = np.zeros((4, 4), np.float32)
    pose[:3, :3] = [[cj * ck, sj * sc - cs, sj * cc + ss], [cj * sk, sj * ss + cc, sj * cs - sc], [-sj, cj * si, cj * ci]]
    pose[:3, 3] = [float(v) for v in position]
    pose[3, 3] = 1
    return pose


def read_annotation(path: str | Path) -> list[tuple[int, np.ndarray]]:
    """(object id, (4, 4) float32 model -> camera pose) per ``<obj>`` of an annotation xml (:func:`graspnet_pose`)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise InputError(f"{path}: not a GraspNet annotation xml ({e})") from None
    out = []
    for obj in root.iter("obj"):
        try:
            oid = int(obj.findtext("obj_id"))
            pos = [float(x) for x in obj.findtext("pos_in_world").split()]
            quat = [float(x) for x in obj.findtext("ori_in_world").split()]
            if len(pos) != 3 or len(quat) != 4:
                raise ValueError
        except (TypeError, ValueError, AttributeError):
            raise InputError(f"{path}: an <obj> lacks obj_id / pos_in_world (3 numbers) / ori_in_world (4)") from None
        out.append((oid, graspnet_pose(pos, quat)))
    return out


def model_file(root: str | Path, obj: int, name: str = "textured.obj", required: bool = True) -> Path:
    """``ROOT/models/%03d/<name>`` (``textured.obj``, ``nontextured.ply``, ``textured.sdf``).

    Raises:
        InputError: ``required`` and the file is missing.
    """
    p = Path(root) / "models" / f"{obj:03d}" / name
    if required and not p.is_file():
        raise InputError(f"{p}: missing; a GraspNet-1Billion root needs models/{obj:03d}/{name}")
    return p


@lru_cache(maxsize=256)
def _camera_poses(camera_dir: str) -> tuple[np.ndarray, np.ndarray]:
    d = Path(camera_dir)
    try:
        poses = np.load(d / "camera_poses.npy", allow_pickle=False)
        align = np.load(d / "cam0_wrt_table.npy", allow_pickle=False)
    except (OSError, ValueError) as e:
        raise InputError(f"{d}: needs camera_poses.npy and cam0_wrt_table.npy ({e})") from None
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or align.shape != (4, 4):
        raise InputError(f"{d}: camera_poses.npy {poses.shape} / cam0_wrt_table.npy {align.shape}, expected (F, 4, 4) "
                         "and (4, 4)")
    return poses, align


class GraspNetLayout:
    """A GraspNet-1Billion root seen through one camera.

    Args:
        root: the dataset root (``scenes/``, ``models/``).
        camera: ``realsense`` or ``kinect``.

    Raises:
        InputError: an unknown camera, or no ``scenes/`` folder under ``root``.
    """

    def __init__(self, root: str | Path, camera: str = "realsense") -> None:
        if camera not in CAMERAS:
            raise InputError(f"--camera {camera}: GraspNet-1Billion cameras are {', '.join(CAMERAS)}")
        self.root, self.camera = Path(root), camera
        if not (self.root / "scenes").is_dir():
            raise InputError(f"--graspnet-root {root}: no scenes/ folder; expected the published GraspNet-1Billion layout")

    # --- paths ---------------------------------------------------------------------------------
    def scene_dir(self, scene: int) -> Path:
        return self.root / "scenes" / f"scene_{scene:04d}"

    def camera_dir(self, scene: int) -> Path:
        return self.scene_dir(scene) / self.camera

    def frame_file(self, scene: int, what: str, frame: int) -> Path:
        """``<camera>/<what>/%04d.<ext>``: ``what`` one of depth, label, crv (.png), meta (.mat), annotations (.xml)."""
        ext = {"depth": "png", "label": "png", "crv": "png", "meta": "mat", "annotations": "xml"}[what]
        return self.camera_dir(scene) / what / f"{frame:04d}.{ext}"

    def model_file(self, obj: int, name: str = "textured.obj", required: bool = True) -> Path:
        """:func:`model_file` of this root."""
        return model_file(self.root, obj, name, required)

    def dump_path(self, dump: str | Path, scene: int, frame: int) -> Path:
        """``DUMP/scene_%04d/<camera>/%04d.npy``: where graspnet-baseline dumps a frame's grasps."""
        return Path(dump) / f"scene_{scene:04d}" / self.camera / f"{frame:04d}.npy"

    # --- what is there -------------------------------------------------------------------------
    def split_scenes(self, split: str) -> list[int]:
        """The scene ids of ``split`` that have this camera's folder on disk.

        Raises:
            InputError: an unknown split.
        """
        if split not in SPLITS:
            raise InputError(f"--split {split}: GraspNet-1Billion splits are {', '.join(SPLITS)}")
        return [s for s in SPLITS[split] if self.camera_dir(s).is_dir()]

    def frames(self, scene: int, *what: str) -> list[int]:
        """The frame ids of a scene that have a file of every kind in ``what`` (default: an annotation)."""
        found = None
        for w in what or ("annotations",):
            ids = {int(p.stem) for p in self.frame_file(scene, w, 0).parent.glob(f"*{self.frame_file(scene, w, 0).suffix}")
                   if p.stem.isdigit()}
            found = ids if found is None else found & ids
        return sorted(found or ())

    def annotation(self, scene: int, frame: int) -> list[tuple[int, np.ndarray]]:
        """(object id, float32 model -> camera pose) of every object of a frame (:func:`read_annotation`)."""
        return read_annotation(self.frame_file(scene, "annotations", frame))

    def camera_poses(self, scene: int) -> tuple[np.ndarray, np.ndarray]:
        """(``camera_poses`` (F, 4, 4), ``cam0_wrt_table`` (4, 4)) of a scene, read once per process."""
        return _camera_poses(str(self.camera_dir(scene)))

    def cam_from_table(self, scene: int, frame: int) -> np.ndarray:
        """(4, 4) table -> camera of a frame: ``inv(cam0_wrt_table @ camera_poses[frame])`` (graspnetAPI's)."""
        poses, align = self.camera_poses(scene)
        if frame >= len(poses):
            raise InputError(f"{self.camera_dir(scene) / 'camera_poses.npy'}: {len(poses)} poses, no pose for frame {frame}")
        return np.linalg.inv(np.matmul(align, poses[frame]))

    def object_ids(self, scene: int) -> list[int]:
        """``object_id_list.txt`` of a scene."""
        p = self.scene_dir(scene) / "object_id_list.txt"
        try:
            return [int(x) for x in p.read_text().split()]
        except (OSError, ValueError) as e:
            raise InputError(f"{p}: unreadable ({e}); a GraspNet-1Billion scene lists its objects there") from None

    def read_frame(self, scene: int, frame: int) -> tuple[Any, dict[str, np.ndarray]]:
        """A frame's :class:`~grasplab_core.observation.Observation` (depth in m, the meta's intrinsics,
        the label image when there is one) and its meta (needs scipy and Pillow: ``grasplab-core[graspnet]``).

        Raises:
            InputError: naming the frame when a file is missing or unreadable.
        """
        import scipy.io
        from PIL import Image

        from grasplab_core.observation import Observation

        d = self.camera_dir(scene)
        try:
            meta = scipy.io.loadmat(self.frame_file(scene, "meta", frame))
            with Image.open(self.frame_file(scene, "depth", frame)) as im:
                depth = np.asarray(im).astype(np.float32) / float(np.asarray(meta["factor_depth"]).reshape(-1)[0])
            seg = None
            lab = self.frame_file(scene, "label", frame)
            if lab.exists():
                with Image.open(lab) as im:
                    seg = np.asarray(im).astype(np.int64)
            K = np.asarray(meta["intrinsic_matrix"], float).reshape(3, 3)
        except (OSError, KeyError, ValueError) as e:
            raise InputError(f"{d}: frame {frame:04d} is unreadable ({e}); expected depth/, meta/ (and label/) "
                             "files") from None
        if seg is not None and seg.shape != depth.shape:
            raise InputError(f"{self.frame_file(scene, 'label', frame)}: shape {seg.shape}, the depth is {depth.shape}")
        return Observation(depth, K, seg), meta
