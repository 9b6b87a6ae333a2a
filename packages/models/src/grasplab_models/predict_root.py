"""Predictions of any model over a GraspNet-1Billion root, as graspnet-baseline dumps them.

``models predict --graspnet-root ROOT --camera C --split S --out DUMP`` runs Contact-GraspNet,
Contact-GraspNet-CRV (which also reads the frame's GraspNet-CRV curvature image) or the GraspNet
baseline on every frame of the split (:class:`~grasplab_models.graspnet.root.GraspNetFrames`) and
writes ``DUMP/scene_%04d/<camera>/%04d.npy``: (n, 17) float32 GraspNet rows, the files
``evaluation ap --graspnet-root`` (and graspnetAPI) read.

Resumable: each frame's file is written atomically (a file on disk is a finished frame) and
``DUMP/predict.progress.json`` records the run's settings (model, checkpoint digest, thresholds,
seed...). A rerun with the same settings predicts only the frames without a file; a rerun with
other settings is refused (``restart`` starts over). ``predict.json`` (the frames and settings) is
written last, when every frame is there. Each frame's random draws are seeded by ``(seed, scene,
frame)``, so the dump does not depend on the order, on interruptions or on ``--scene`` subsets.
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_write_text
from grasplab_core.gripper import MAX_OPENING

PROGRESS = "predict.progress.json"


def file_digest(path: str | Path) -> str:
    """sha256 of a checkpoint file (the run folder's ``checkpoint.pt`` for a folder), first 16 hex digits."""
    p = Path(path)
    if p.is_dir():
        p = p / "checkpoint.pt"
    h = hashlib.sha256()
    with open(p, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def frame_seed(seed: int, key: str) -> int:
    """The seed of one frame ``"%04d/%04d"``: independent of the order frames are predicted in."""
    s, a = (int(x) for x in key.split("/"))
    return int(np.random.SeedSequence([seed, s, a]).generate_state(1)[0])


def _save_rows(path: Path, rows: np.ndarray) -> None:
    from grasplab_core.artefacts import write_artefact

    write_artefact(path, "graspnet_rows", {"": np.asarray(rows, np.float32).reshape(-1, 17)})


def _frame_done(path: Path) -> bool:
    """A frame file that is there and whole (its header's promise of bytes kept)."""
    if not path.is_file():
        return False
    try:
        fmt = np.lib.format
        with open(path, "rb") as f:
            version = fmt.read_magic(f)
            read = fmt.read_array_header_2_0 if version == (2, 0) else fmt.read_array_header_1_0
            shape, _, dtype = read(f)
            need = f.tell() + int(np.prod(shape)) * dtype.itemsize
        return path.stat().st_size >= need and len(shape) == 2 and shape[1] == 17
    except (OSError, ValueError):
        return False


def predict_graspnet_root(checkpoint: str | Path, root: str | Path, camera: str, split: str, out: str | Path,
                          n_grasps: int = 2048, s_high: float = 0.23, s_low: float = 0.19,
                          collision: str | None = None, opening: float | str | None = MAX_OPENING,
                          local_regions: bool = False, points: int = 20000, seed: int = 0,
                          scenes: list[int] | None = None, restart: bool = False,
                          progress: bool = True) -> dict[str, Any]:
    """Predict every frame of a GraspNet-1Billion split (see the module docstring).

    Args:
        checkpoint: a Contact-GraspNet (plain or CRV) or GraspNet run folder / checkpoint.
        root, camera, split: the dataset root, 'realsense' | 'kinect', and the split.
        out: the dump folder.
        n_grasps, s_high, s_low, local_regions, opening: Contact-GraspNet's inference settings
            (:func:`~grasplab_models.observe.predict_observation`).
        collision: drop grasps 'mfcm' or a Collision-GraspNet run calls colliding.
        points: points sampled from each depth image.
        seed: base seed of the per-frame draws.
        scenes: only these scenes of the split.
        restart: remove an earlier run's files first instead of resuming.

    Returns:
        A summary: n_frames, frames predicted now and resumed, grasps, seconds per frame, settings.

    Raises:
        InputError: no frames, a CRV model without curvature images, or a dump of another run.
    """
    from grasplab_core.predictions import MANIFEST, write_manifest
    from tqdm import tqdm

    from grasplab_models.checkpoints import read_checkpoint
    from grasplab_models.graspnet.root import GraspNetFrames

    kind = read_checkpoint(checkpoint, ("contact-graspnet", "graspnet"), "`models predict --graspnet-root`")["model_type"]
    frames = GraspNetFrames(root, camera, split, scenes)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if kind == "graspnet":
        from grasplab_models.graspnet.train import load_graspnet

        model = load_graspnet(checkpoint)
        features = 0
    else:
        from grasplab_models.contact.train import load_contact

        model = load_contact(checkpoint)
        features = model.cfg.features
    settings = {"model": kind, "checkpoint": str(Path(checkpoint).resolve()), "checkpoint_digest": file_digest(checkpoint),
                "graspnet_root": str(Path(root).resolve()), "camera": camera, "split": split, "points": points,
                "seed": seed, "collision": collision, "features": "curvature" if features else None}
    if kind == "contact-graspnet":
        settings.update(n_grasps=n_grasps, s_high=s_high, s_low=s_low, opening=opening, local_regions=local_regions)
    if collision not in (None, "mfcm"):
        settings["collision_digest"] = file_digest(collision)
    keys = frames.keys()
    paths = {k: frames.dump_path(out, k) for k in keys}
    prog = out / PROGRESS
    if restart:
        (out / MANIFEST).unlink(missing_ok=True)
        for p in paths.values():
            p.unlink(missing_ok=True)
    elif prog.exists() or (out / MANIFEST).exists():
        src = prog if prog.exists() else out / MANIFEST
        try:
            old = json.loads(src.read_text())
        except (OSError, ValueError):
            raise InputError(f"{src}: damaged; rerun with --restart to start the dump over") from None
        diff = sorted(k for k in settings if old.get(k) != settings[k])
        if diff:
            raise InputError(f"{out} holds predictions made with other settings ({', '.join(diff)}: "
                             f"{old.get(diff[0])!r} there, {settings[diff[0]]!r} now); use another --out, or "
                             "--restart to replace them")
    elif any(p.exists() for p in paths.values()):
        raise InputError(f"{out} holds frame files but no {PROGRESS}; they are not known to be this run's: use "
                         "another --out, or --restart to replace them")
    (out / MANIFEST).unlink(missing_ok=True)  # complete only once every frame is there again
    atomic_write_text(prog, json.dumps(settings, indent=2, default=str))

    check = None
    if collision:
        from grasplab_models.predict import collision_post_filter

        check = collision_post_filter(collision)
    todo = [k for k in keys if not _frame_done(paths[k])]
    t0 = time.perf_counter()
    n = 0
    for key in tqdm(todo, desc=f"predict {kind} on GraspNet-1Billion {split} ({camera})", unit="frame",
                    disable=not progress, dynamic_ncols=True):
        obs = frames.observation(key)
        fs = frame_seed(seed, key)
        if kind == "graspnet":
            from grasplab_models.graspnet.train import predict_graspnet_view

            pts, _ = obs.points(points, seed=fs)
            g = predict_graspnet_view(model, pts, seed=fs)
            if check is not None and len(g["score"]):
                keep = ~check(pts, g["cam_from_grasp"], g["opening"])
                g = {k: v[keep] for k, v in g.items()}
            rows = g["rows"]
        else:
            from grasplab_models.observe import predict_observation

            crv = frames.curvature(key) if features else None
            g = predict_observation(model, obs, n_grasps=n_grasps, local_regions=local_regions, s_high=s_high,
                                    s_low=s_low, collision=check, seed=fs, points=points, opening=opening,
                                    features=crv)
            rows = g["rows"]
        _save_rows(paths[key], rows)
        n += len(rows)
    secs = time.perf_counter() - t0
    summary = {**settings, "n_frames": len(keys), "predicted_now": len(todo), "resumed": len(keys) - len(todo),
               "grasps_now": n, "seconds_per_frame": secs / max(len(todo), 1)}
    write_manifest(out, keys, None, None, **summary)
    prog.unlink(missing_ok=True)
    return summary
