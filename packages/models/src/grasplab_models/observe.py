"""Contact-GraspNet on a real depth image: whole-scene or local-region inference, and a picture.

Local regions (thesis §4.1.2.3, Contact-GraspNet's ``--local_regions``): for every segment of
the segmentation, a cube centred at the segment's centroid with an edge of twice the segment's
largest extent, clamped to [0.3, 0.6] m, is cut from the whole cloud; the model predicts on the
crop, and only grasps whose contact lies on the segment (its nearest cloud point carries the
segment's label) are kept. Every output grasp records its segment (0 for whole-scene grasps).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path
from grasplab_core.gripper import MAX_OPENING
from grasplab_core.observation import Observation

REGION_EDGE = (0.3, 0.6)
"""Clamp of the local-region cube edge, m."""


def region_boxes(points: np.ndarray, labels: np.ndarray) -> dict[int, tuple[np.ndarray, float]]:
    """Segment id -> (cube centre (3,), edge) for every segment > 0 of a labelled cloud."""
    out = {}
    for s in np.unique(labels[labels > 0]):
        p = points[labels == s]
        extent = float((p.max(0) - p.min(0)).max())
        out[int(s)] = (p.mean(0), float(np.clip(2 * extent, *REGION_EDGE)))
    return out


def predict_observation(model: Any, obs: Observation, n_grasps: int = 2048, local_regions: bool = False,
                        s_high: float = 0.23, s_low: float = 0.19, collision: str | Any | None = None,
                        seed: int = 0, points: int = 20000, opening: float | str | None = MAX_OPENING,
                        features: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Grasps for one depth image, camera frame.

    Args:
        model: a loaded Contact-GraspNet.
        obs: the observation; ``local_regions`` needs its segmentation.
        n_grasps: per scene, or per segment with local regions (the thesis fills up to 2048).
        collision: optional post-filter: 'mfcm', a Collision-GraspNet run, or a function from
            :func:`grasplab_models.predict.collision_post_filter`.
        points: cloud size sampled from the depth image (the thesis' 20000).
        opening: the ``opening`` written (:func:`~grasplab_models.contact.net.apply_opening`): a
            fixed opening (the Panda approaches open, 0.08), 'predicted' or 'contact'; the
            predicted contact width is kept as ``contact_width``.
        features: (H, W, C) per-pixel feature channels aligned with the depth (the GraspNet-CRV
            curvature colours, in [0, 1]) for a model trained with them (CRV); read at the
            sampled pixels.

    Returns:
        ``cam_from_grasp`` (G, 4, 4), ``opening`` (G,) m, ``contact_width`` (G,) m, ``score`` (G,),
        ``contact`` (G, 3), ``segment`` (G,) int64, ``rows`` (G, 17) GraspNet-1Billion rows, and
        ``points`` (N, 3) / ``point_labels`` (N,) the cloud used.
    """
    from scipy.spatial import cKDTree

    from grasplab_models.contact.net import apply_opening, predict_view

    pix = obs.sample_pixels(points, seed=seed)
    pts, labels = obs.points(points, seed=seed)
    feats = None
    if model.cfg.features:
        if features is None:
            raise InputError(f"this checkpoint takes {model.cfg.features} point feature channels (CRV); give the "
                             "curvature image of the depth (--crv, GraspNet-CRV) or predict on a views store "
                             "rendered with --features curvature")
        f = np.asarray(features)
        if f.shape[:2] != obs.depth.shape or f.reshape(*f.shape[:2], -1).shape[2] != model.cfg.features:
            raise InputError(f"the feature image has shape {f.shape}; this model needs ({obs.depth.shape[0]}, "
                             f"{obs.depth.shape[1]}, {model.cfg.features}) aligned with the depth")
        feats = f.reshape(-1, model.cfg.features)[pix].astype(np.float32)
    parts = []
    if local_regions:
        if obs.segmentation is None:
            raise InputError("--local-regions needs --segmap (a segmentation of the depth image)")
        boxes = region_boxes(pts, labels)
        if not boxes:
            raise InputError("--segmap has no segment > 0; local regions need object segments")
        tree = cKDTree(pts)
        for k, (seg, (c, edge)) in enumerate(sorted(boxes.items())):
            crop = np.all(np.abs(pts - c) <= edge / 2, axis=1)
            g = predict_view(model, pts[crop], n_grasps, s_high=s_high, s_low=s_low, seed=seed + k,
                             features=None if feats is None else feats[crop])
            _, near = tree.query(g["contact"])
            keep = labels[near] == seg
            parts.append({**{key: v[keep] for key, v in g.items()}, "segment": np.full(int(keep.sum()), seg)})
    else:
        g = predict_view(model, pts, n_grasps, s_high=s_high, s_low=s_low, seed=seed, features=feats)
        parts.append({**g, "segment": np.zeros(len(g["score"]), np.int64)})
    out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    out["cam_from_grasp"] = out["cam_from_grasp"].reshape(-1, 4, 4)
    out["contact"] = out["contact"].reshape(-1, 3)
    out = apply_opening(out, opening)
    if collision is not None:
        from grasplab_models.predict import collision_post_filter

        check = collision_post_filter(collision) if isinstance(collision, str) else collision
        col = check(pts, out["cam_from_grasp"], out["opening"])
        out = {k: v[~col] for k, v in out.items()}
    from grasplab_core.grasps import pose_to_graspnet

    out["rows"] = pose_to_graspnet(out["cam_from_grasp"], out["opening"], out["score"])  # GraspNet-1Billion (G, 17)
    out["points"], out["point_labels"] = pts, labels
    return out


def read_feature_image(path: str | Path, shape: tuple[int, ...]) -> np.ndarray:
    """(H, W, 3) float32 curvature colours in [0, 1] from an RGB image aligned with a depth image of ``shape``.

    Raises:
        InputError: unreadable, or not of the depth's size.
    """
    from PIL import Image

    try:
        with Image.open(path) as im:
            img = np.asarray(im.convert("RGB"), np.float32) / 255.0
    except OSError as e:
        raise InputError(f"--crv {path}: cannot read it ({e}); expected an RGB .png (GraspNet-CRV)") from None
    if img.shape[:2] != tuple(shape[:2]):
        raise InputError(f"--crv {path}: {img.shape[1]}x{img.shape[0]} pixels, the depth is {shape[1]}x{shape[0]}; "
                         "give the curvature image of this depth image")
    return img


def fork_polylines(cam_from_grasp: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """(G, 6, 3) camera-frame vertices of each gripper's fork opened to ``opening`` (G,) m: stem, palm bar, two fingers."""
    from grasplab_core import gripper as G
    from grasplab_core.grasps import transform_points

    w = np.asarray(opening, float)[:, None] / 2
    z0, z1 = G.FINGER_BASE_DEPTH, G.TIP_DEPTH
    zeros = np.zeros_like(w)
    # tip L, base L, stem top, base R, tip R, plus the hand origin (stem bottom)
    local = np.stack([np.c_[-w, zeros, zeros + z1], np.c_[-w, zeros, zeros + z0], np.c_[zeros, zeros, zeros + z0],
                      np.c_[w, zeros, zeros + z0], np.c_[w, zeros, zeros + z1], np.c_[zeros, zeros, zeros]], axis=1)
    return transform_points(np.asarray(cam_from_grasp, float), local)


def plot_grasps(grasps: dict[str, np.ndarray], K: np.ndarray, out: str | Path, image_size: tuple[int, int],
                depth: np.ndarray | None = None, max_grasps: int = 100, title: str = "") -> Path:
    """PNG from the camera: the depth (or the cloud) in grey, grippers coloured by score.

    Args:
        grasps: as written by ``predict`` (``cam_from_grasp``, ``opening``, ``score``; ``points``
            optional when ``depth`` is given).
        K: (3, 3) intrinsics; image_size: (H, W).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm

    h, w = image_size
    fig, ax = plt.subplots(figsize=(8, 8 * h / w), dpi=100)
    if depth is not None:
        d = np.where(depth > 0, depth, np.nan)
        ax.imshow(d, cmap="gray_r", interpolation="nearest")
    elif "points" in grasps:
        p = grasps["points"]
        uv = p[:, :2] / p[:, 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        ax.scatter(uv[:, 0], uv[:, 1], s=0.3, c=p[:, 2], cmap="gray_r")
    order = np.argsort(-grasps["score"])[:max_grasps]
    lines = fork_polylines(grasps["cam_from_grasp"][order], grasps["opening"][order])
    scores = grasps["score"][order]
    norm = matplotlib.colors.Normalize(vmin=float(scores.min()) if len(scores) else 0, vmax=1.0)
    for poly, s in zip(lines, scores, strict=True):
        if (poly[:, 2] <= 0).any():
            continue
        uv = poly[:, :2] / poly[:, 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
        col = cm.viridis(norm(s))
        ax.plot(uv[:5, 0], uv[:5, 1], color=col, lw=1.2)
        ax.plot(uv[[2, 5], 0], uv[[2, 5], 1], color=col, lw=1.2)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_axis_off()
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, fraction=0.03, label="score")
    ax.set_title(title or f"{len(grasps['score'])} grasps (best {len(order)} drawn)")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    plt.close(fig)
    return out
