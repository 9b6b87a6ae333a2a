"""Train the GraspNet baseline on a GraspNet-1Billion root with the dataset's own labels.

Layout read (the published one): ``scenes/scene_XXXX/<camera>/{depth,label,meta}/%04d.*``
(uint16 depth in millimetres / ``factor_depth``; segmentation 0 = background, obj_id + 1;
YCB-style ``meta`` with ``poses`` (3, 4, N) object->camera, ``cls_indexes`` (1, N) = obj_id + 1,
``intrinsic_matrix``, ``factor_depth``), ``scenes/scene_XXXX/object_id_list.txt``,
``grasp_label/%03d_labels.npz`` (``points`` (Np, 3) object frame, ``offsets`` (Np, V, A, D, 3)
= [angle, depth, width], ``scores`` (Np, V, A, D) minimum friction coefficient (-1 or 0 = no
grasp), ``collision`` (Np, V, A, D) self-collision) and
``collision_label/scene_XXXX/collision_labels.npz`` (``arr_i`` per object of the id list).

Seed labels, as graspnet-baseline's ``process_grasp_labels``: every object seed takes the labels
of the nearest label point of the frame's objects (moved into the camera frame); a grasp is good
where 0 < mu, it collides neither with its object nor with the scene, and its width is at most
0.1 m; its score label is ``log(mu_max / mu)`` with ``mu_max`` the batch's largest good mu. The
view target is the best score over (angle, depth) per view; the seed's (view, angle, depth) is
its best grasp, kept when its score exceeds ``THRESH_BAD`` = 0.1. Tolerance labels are a separate
download in the release; without them the tolerance loss is left out (NaN targets are masked).

Label files are large (the release loads them all: its users report out-of-memory errors); here
each object's file is loaded once per process and only the seeds' rows are gathered.

Prediction (:class:`GraspNetFrames`): the frames of a split (``SPLITS``: graspnetAPI's scene
ranges) that have ``depth/`` and ``meta/`` files, read as an :class:`Observation`, with the
GraspNet-CRV curvature image (``crv/%04d.png``, ``datagen curvature --graspnet``) for CRV models;
predictions go where graspnet-baseline dumps them and ``evaluation ap --graspnet-root`` reads
them: ``DUMP/scene_%04d/<camera>/%04d.npy``, (n, 17) float32 GraspNet rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from grasplab_core.errors import InputError
from grasplab_core.graspnet import SPLITS, GraspNetLayout
from grasplab_core.observation import Observation

from grasplab_models.graspnet.net import GraspNetConfig, grasp_views, view_angle_to_matrix

THRESH_BAD = 0.1
"""Seeds whose best score label is at most this carry no operation label (graspnet-baseline)."""


class GraspNetFrames:
    """The frames of a GraspNet-1Billion split to predict on: every ``(scene, frame)`` with a depth
    image and a meta file, in scene then frame order (keys ``"%04d/%04d"``, as the evaluation's).

    Args:
        root: the dataset root.
        camera: 'realsense' or 'kinect'.
        split: seen | similar | novel | test | train (:data:`SPLITS`).
        scenes: only these scene ids of the split (None: all found on disk).

    Raises:
        InputError: unknown split or camera, or no frame of the split on disk.
    """

    def __init__(self, root: str | Path, camera: str, split: str, scenes: list[int] | None = None) -> None:
        if split not in SPLITS:
            raise InputError(f"--split {split}: GraspNet-1Billion splits are {', '.join(SPLITS)}")
        self.root, self.camera, self.split = Path(root), camera, split
        self.layout = GraspNetLayout(root, camera)  # the camera checked, scenes/ there
        ids = [s for s in SPLITS[split] if scenes is None or s in scenes]
        self.frames: list[tuple[int, int]] = []
        for s in ids:
            d = self.frame_dir(s)
            metas = {int(p.stem) for p in d.glob("meta/*.mat")}
            depths = {int(p.stem) for p in d.glob("depth/*.png")}
            self.frames.extend((s, a) for a in sorted(metas & depths))
        if not self.frames:
            raise InputError(f"--graspnet-root {root}: no frame of the {split} split (scenes "
                             f"{SPLITS[split].start}-{SPLITS[split].stop - 1}) has scenes/scene_XXXX/{camera}/"
                             "depth/NNNN.png and meta/NNNN.mat; expected the published GraspNet-1Billion layout")

    def frame_dir(self, scene: int) -> Path:
        return self.layout.camera_dir(scene)

    def keys(self) -> list[str]:
        return [f"{s:04d}/{a:04d}" for s, a in self.frames]

    def observation(self, key: str) -> Observation:
        s, a = (int(x) for x in key.split("/"))
        return self.layout.read_frame(s, a)[0]

    def curvature(self, key: str) -> np.ndarray:
        """(H, W, 3) float32 GraspNet-CRV colours in [0, 1] (the views stores' ``point_features`` scale).

        Raises:
            InputError: the image is missing (naming the command that writes it) or unreadable.
        """
        from PIL import Image

        s, a = (int(x) for x in key.split("/"))
        p = self.frame_dir(s) / "crv" / f"{a:04d}.png"
        if not p.exists():
            raise InputError(f"{p}: missing; a CRV model reads GraspNet-CRV images: write them with "
                             f"`datagen curvature {self.root} --graspnet --scene {s} --camera {self.camera}`")
        try:
            with Image.open(p) as im:
                img = np.asarray(im.convert("RGB"), np.float32) / 255.0
        except OSError as e:
            raise InputError(f"{p}: unreadable ({e}); rerun `datagen curvature --graspnet`") from None
        return img

    def dump_path(self, dump: str | Path, key: str) -> Path:
        """``DUMP/scene_%04d/<camera>/%04d.npy``: where graspnet-baseline dumps a frame's grasps."""
        s, a = key.split("/")
        return Path(dump) / f"scene_{s}" / self.camera / f"{a}.npy"


class GraspNetRoot:
    """Frames of a GraspNet-1Billion root as training items.

    Args:
        root: the dataset root.
        camera: 'realsense' or 'kinect'.
        scenes: scene ids to use (the release trains on 0-99).
        points: points sampled per frame.
    """

    def __init__(self, root: str | Path, camera: str = "realsense", scenes: range | list[int] = range(100),
                 points: int = 20000) -> None:
        self.root = Path(root)
        self.camera = camera
        self.layout = GraspNetLayout(root, camera)
        self.points = points
        self.frames: list[tuple[int, int]] = []
        for s in scenes:
            d = self.root / "scenes" / f"scene_{s:04d}" / camera / "meta"
            self.frames.extend((s, int(p.stem)) for p in sorted(d.glob("*.mat")))
        if not self.frames:
            raise InputError(f"--graspnet-root {root}: no frames (scenes/scene_XXXX/{camera}/meta/*.mat) in scenes "
                             f"{list(scenes)[:3]}...; expected the published GraspNet-1Billion layout")
        self._labels: dict[int, dict[str, np.ndarray]] = {}
        self._collision: dict[int, dict[int, np.ndarray]] = {}

    def __len__(self) -> int:
        return len(self.frames)

    def _dir(self, scene: int) -> Path:
        return self.layout.camera_dir(scene)

    def item(self, i: int, rng: np.random.Generator) -> dict[str, Any]:
        """``points`` (P, 3) f32 camera frame, ``point_instance`` (P,) (obj_id + 1, 0 background),
        ``objects`` [(obj_id, cam_from_obj (4, 4))], ``scene``."""
        s, a = self.frames[i]
        d = self._dir(s)
        obs, meta = self.layout.read_frame(s, a)
        if obs.segmentation is None:
            raise InputError(f"{d / 'label' / f'{a:04d}.png'}: missing; training needs the segmentation")
        pts, inst = obs.points(self.points, seed=rng)
        poses = np.asarray(meta["poses"], float).reshape(3, 4, -1)
        ids = np.asarray(meta["cls_indexes"]).reshape(-1).astype(int) - 1
        objects = []
        for k, oid in enumerate(ids):
            t = np.eye(4)
            t[:3] = poses[:, :, k]
            objects.append((int(oid), t))
        return {"points": pts, "point_instance": inst, "objects": objects, "scene": s}

    def object_labels(self, obj_id: int) -> dict[str, np.ndarray]:
        if obj_id not in self._labels:
            p = self.root / "grasp_label" / f"{obj_id:03d}_labels.npz"
            try:
                z = np.load(p)
                self._labels[obj_id] = {k: z[k] for k in ("points", "offsets", "scores", "collision")}
            except (OSError, KeyError) as e:
                raise InputError(f"{p}: cannot read grasp labels ({e}); download grasp_label/ of GraspNet-1Billion") \
                    from None
        return self._labels[obj_id]

    def scene_collision(self, scene: int) -> dict[int, np.ndarray]:
        if scene not in self._collision:
            base = self.root / "scenes" / f"scene_{scene:04d}"
            ids = [int(x) for x in (base / "object_id_list.txt").read_text().split()]
            p = self.root / "collision_label" / f"scene_{scene:04d}" / "collision_labels.npz"
            try:
                z = np.load(p)
                self._collision[scene] = {oid: z[f"arr_{i}"] for i, oid in enumerate(ids)}
            except (OSError, KeyError) as e:
                raise InputError(f"{p}: cannot read collision labels ({e})") from None
        return self._collision[scene]


def root_labels(cfg: GraspNetConfig, root: GraspNetRoot, items: list[dict[str, Any]], seeds: torch.Tensor,
                seed_instance: torch.Tensor) -> dict[str, torch.Tensor]:
    """The same label dict as :func:`grasplab_models.graspnet.net.graspnet_labels`, from the dataset's own labels."""
    from scipy.spatial import cKDTree

    b, m, _ = seeds.shape
    v, a_n, d_n = cfg.num_view, cfg.num_angle, len(cfg.hmax)
    out = {"objectness": (seed_instance > 0).long(), "labelled": torch.zeros(b, m, dtype=torch.bool),
           "view_target": torch.zeros(b, m, v), "view": torch.zeros(b, m, dtype=torch.long),
           "angle": torch.zeros(b, m, dtype=torch.long), "depth": torch.zeros(b, m, dtype=torch.long),
           "width": torch.zeros(b, m), "tolerance": torch.full((b, m), float("nan")),
           "rot": torch.eye(3).repeat(b, m, 1, 1)}
    gathered = []
    for i, item in enumerate(items):
        on = np.flatnonzero(seed_instance[i].numpy() > 0)
        if not len(on) or not item["objects"]:
            gathered.append(None)
            continue
        pts, owner, row = [], [], []
        coll = root.scene_collision(item["scene"])
        for k, (oid, cam_from_obj) in enumerate(item["objects"]):
            lab = root.object_labels(oid)
            p = lab["points"] @ cam_from_obj[:3, :3].T + cam_from_obj[:3, 3]
            pts.append(p)
            owner.append(np.full(len(p), k))
            row.append(np.arange(len(p)))
        pts, owner, row = np.concatenate(pts), np.concatenate(owner), np.concatenate(row)
        _, j = cKDTree(pts).query(seeds[i, on].numpy())
        mu = np.zeros((len(on), v, a_n, d_n), np.float32)
        width = np.zeros_like(mu)
        for k, (oid, _) in enumerate(item["objects"]):
            sel = np.flatnonzero(owner[j] == k)
            if not len(sel):
                continue
            lab, r = root.object_labels(oid), row[j[sel]]
            bad = lab["collision"][r] | coll.get(oid, np.zeros_like(lab["collision"]))[r]
            w = lab["offsets"][r][..., 2]
            s = lab["scores"][r]
            mu[sel] = np.where((s > 0) & ~bad & (w <= 0.1), s, 0.0)
            width[sel] = w
        gathered.append((on, mu, width))
    good = [g[1][g[1] > 0] for g in gathered if g is not None]
    mu_max = max((float(x.max()) for x in good if len(x)), default=1.0)
    views = torch.from_numpy(grasp_views(v)).float()
    for i, g in enumerate(gathered):
        if g is None:
            continue
        on, mu, width = g
        score = np.where(mu > 0, np.log(mu_max / np.maximum(mu, 1e-12)), 0.0).astype(np.float32)
        out["view_target"][i, torch.from_numpy(on)] = torch.from_numpy(score.max(axis=(2, 3)))
        flat = score.reshape(len(on), -1)
        best = flat.argmax(1)
        keep = flat[np.arange(len(on)), best] > THRESH_BAD
        vv, aa, dd = np.unravel_index(best, (v, a_n, d_n))
        sel = torch.from_numpy(on[keep])
        out["labelled"][i, sel] = True
        out["view"][i, sel] = torch.from_numpy(vv[keep])
        out["angle"][i, sel] = torch.from_numpy(aa[keep])
        out["depth"][i, sel] = torch.from_numpy(dd[keep])
        out["width"][i, sel] = torch.from_numpy(width[np.arange(len(on)), vv, aa, dd][keep]).float()
        out["rot"][i, sel] = view_angle_to_matrix(-views[torch.from_numpy(vv[keep])], torch.zeros(int(keep.sum())))
    return out

