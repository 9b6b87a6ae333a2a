"""Ground truth for any prediction folder: every predicted grasp labelled against the full scene.

``evaluation label-predictions`` (thesis §5.3.2.1: "all predictions are analytically labeled as
colliding or valid in a mesh scene representation") takes the frames of a source (our views
store, ``--data``, or a GraspNet-1Billion root, ``--graspnet-root``: its ``models/`` and
annotations) and the prediction folder written for it (``models predict``), and gives every
predicted row, with no NMS and no cut:

* ``colliding`` (the class label of Table 5.8, 1 = colliding): the real Panda collision mesh,
  open at ``opening`` (0.08 m), touches an object mesh or the support / table box
  (:class:`~grasplab_evaluation.meshcheck.MeshScene`). The support is the scene's support box
  for our stores; for GraspNet-1Billion the table of the AP protocol (a 1 m square, 0.05 m
  thick, top at the table frame's z = 0);
* ``grasping``: at least ``min_points`` object surface samples lie between the finger pads
  (the re-check of Table 5.9);
* ``success``, with ``object``, ``protocol_collision``, ``empty`` and ``min_mu``: the grasp test
  of the GraspNet-1Billion AP protocol (:mod:`grasplab_evaluation.protocol`) applied to every row:
  assigned to the object owning the nearest model point, no model or table point in the gripper,
  at least ``empty_points`` between the fingers, and force closure at some friction coefficient
  of the protocol (``min_mu`` the smallest, -1 none). That is how GraspNet-1Billion labels its
  grasps (force closure on the object models) and how ``evaluation ap`` scores ours; the
  physics-simulated success of our own object grasps (datagen) is a property of dataset grasps,
  not of arbitrary poses, and is not re-run here.

Output ``.npz``: per row ``frame`` (the frame key), ``row`` (row number in the prediction file;
rows dropped for NaN or a bad rotation are absent), ``scene`` (scene id, for per-scene
bootstrap), ``score``, ``opening`` (the gripper opening, m: the rows' width), ``label`` (= colliding
as 0/1) and the fields above; 0-d
``source`` (JSON identity of the source and predictions), ``settings`` (JSON).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from grasplab_core import gripper as G
from grasplab_core.errors import InputError

from grasplab_evaluation.protocol import Protocol

GRASPNET_TABLE = (np.array([1.0, 1.0, 0.05]), 0.05)
"""GraspNet-1Billion's table as a box: extents (m) and thickness below the top (the protocol's grid)."""

FIELDS = ("frame", "row", "scene", "score", "opening", "label", "colliding", "grasping", "success", "object",
          "protocol_collision", "empty", "min_mu")


def frame_meshes(source: Any, key: str, frame: Any, opening: float = G.MAX_OPENING) -> tuple[Any, np.ndarray]:
    """The full-mesh scene of one frame and the transform that takes camera-frame poses into it.

    Args:
        source: an :class:`~grasplab_evaluation.sources.EmbeddedSource` or
            :class:`~grasplab_evaluation.sources.GraspNetSource`.
        key: the frame key.
        frame: ``source.frame(key, proto)`` (its objects' poses, for GraspNet-1Billion).

    Returns:
        (:class:`~grasplab_evaluation.meshcheck.MeshScene`, (4, 4) ``scene_from_cam``).
    """
    from grasplab_evaluation.meshcheck import MeshScene, scene_meshes
    from grasplab_evaluation.sources import EmbeddedSource, GraspNetSource

    if isinstance(source, EmbeddedSource):
        v = int(key)
        meshes, box = scene_meshes(source.scenes_path, int(source.scene_index[v]))
        return MeshScene(meshes, box, opening), np.asarray(source.world_from_cam[v], np.float64)
    if isinstance(source, GraspNetSource):
        s, a = (int(x) for x in key.split("/"))
        cam_from_table = source.layout.cam_from_table(s, a)
        ext, thick = GRASPNET_TABLE
        table_from_box = np.eye(4)
        table_from_box[2, 3] = -thick / 2
        meshes = []
        for o in frame.objects:
            p = source.layout.model_file(int(o.name), "textured.obj")
            meshes.append((str(p), np.asarray(o.cam_from_object, np.float64)))
        return MeshScene(meshes, (ext, cam_from_table @ table_from_box), opening), np.eye(4)
    raise TypeError(f"unknown source {type(source).__name__}")


def _label_frames(args: tuple[Any, str, list[str], Protocol, float, int]) -> list[dict[str, Any]]:
    from threadpoolctl import threadpool_limits

    source, predictions, keys, proto, opening, min_points = args
    out = []
    with threadpool_limits(1):
        for key in keys:
            out.append(label_frame(source, predictions, key, proto, opening, min_points))
    return out


def label_frame(source: Any, predictions: str, key: str, proto: Protocol = Protocol(),
                opening: float = G.MAX_OPENING, min_points: int = 5) -> dict[str, Any]:
    """The labels of one frame's prediction file (the fields of the module docstring, per row)."""
    from grasplab_core.grasps import graspnet_to_pose

    from grasplab_evaluation.ap import eval_frame
    from grasplab_evaluation.sources import load_rows

    rows, row_ids, warn = load_rows(source.prediction_path(predictions, key))
    n = len(rows)
    out: dict[str, Any] = {"frame": np.full(n, key), "row": np.asarray(row_ids, np.int64),
                           "scene": np.full(n, int(source.group_of(key).split("_")[-1]), np.int64),
                           "score": rows[:, 0].astype(np.float64), "opening": rows[:, 1].astype(np.float64),
                           "warnings": warn}
    if n:
        frame = source.frame(key, proto)
        # the protocol's per-grasp test on every row: no NMS (translation 0), no per-object or top-k cut
        every = replace(proto, nms_translation=0.0, per_object=n, top_k=n)
        det = eval_frame(rows, frame, every, row_ids).details
        mu = np.where(det["stage"] == 3, det["min_mu"], -1.0)
        out.update(object=det["object"].astype(np.int64), protocol_collision=det["collision"], empty=det["empty"],
                   min_mu=mu, success=(det["stage"] == 3) & ~det["collision"] & ~det["empty"] & (mu > 0))
        scene, scene_from_cam = frame_meshes(source, key, frame, opening)
        poses = scene_from_cam @ graspnet_to_pose(rows)[0]
        out["colliding"] = scene.collides(poses)
        out["grasping"] = scene.grasping(poses, min_points, opening)
    else:
        out.update(object=np.zeros(0, np.int64), protocol_collision=np.zeros(0, bool), empty=np.zeros(0, bool),
                   min_mu=np.zeros(0), success=np.zeros(0, bool), colliding=np.zeros(0, bool),
                   grasping=np.zeros(0, bool))
    out["label"] = out["colliding"].astype(np.int64)
    return out


def label_predictions(source: Any, predictions: str | Path, out: str | Path, proto: Protocol = Protocol(),
                      opening: float = G.MAX_OPENING, min_points: int = 5, workers: int = 1,
                      allow_missing: bool = False) -> dict[str, Any]:
    """Label every predicted grasp of a prediction folder (see the module docstring); writes ``out`` (.npz).

    Returns:
        A summary: frames, predictions, colliding, grasping, success counts, warnings.

    Raises:
        InputError: the prediction folder does not fit the source (checked whole first).
    """
    from grasplab_core.parallel import map_tasks

    from grasplab_evaluation.predictions import check_predictions

    predictions = str(predictions)
    warnings = check_predictions(source, predictions, allow_missing=allow_missing)
    groups: dict[str, list[str]] = {}
    for k in source.keys():
        groups.setdefault(source.group_of(k), []).append(k)
    parts = map_tasks(_label_frames, [(source, predictions, ks, proto, opening, min_points)
                                      for ks in groups.values()], workers, desc="label")
    frames = [f for p in parts for f in p]
    frames.sort(key=lambda f: str(f["frame"][0]) if len(f["frame"]) else "")
    cat = {k: np.concatenate([f[k] for f in frames]) if frames else np.zeros(0) for k in FIELDS}
    cat["frame"] = cat["frame"].astype(str)
    warnings += [w for f in frames for w in f["warnings"]]
    settings = {"opening": opening, "min_points": min_points, "protocol": proto.to_dict(),
                "protocol_digest": proto.digest(), "table": "support box" if not hasattr(source, "camera") else
                "GraspNet-1Billion table: 1 m square, 0.05 m thick"}
    ident = {**(getattr(source, "identity", {}) or {}), "predictions": str(Path(predictions).resolve())}
    from grasplab_core.artefacts import write_artefact

    out = write_artefact(out, "prediction_labels", cat, source=json.loads(json.dumps(ident, default=str)),
                         settings=settings)
    n = len(cat["row"])
    return {"frames": len(source.keys()), "predictions": n, "colliding": int(cat["colliding"].sum()),
            "grasping": int(cat["grasping"].sum()), "success": int(cat["success"].sum()),
            "warnings": warnings[:50], "warning_count": len(warnings), "out": str(out)}


def recheck_frames(source: Any, refined: str | Path, out: str | Path, opening: float = G.MAX_OPENING,
                   min_points: int = 5) -> dict[str, int]:
    """Re-check a ``models refine --labels`` file (per proposal ``frame``, ``original`` and refined
    ``pose``, camera frame) on the full meshes; writes the inputs of ``evaluation refine``.

    Raises:
        InputError: the file lacks its fields, or names frames the source does not have.
    """
    from grasplab_core.artefacts import read_artefact, write_artefact

    from grasplab_evaluation.meshcheck import REFINE_SETTINGS

    a = read_artefact(refined, "refinements")
    if "frame" not in a:
        raise InputError(f"--refined {refined}: refined held-out COL samples, not predictions (no frame keys); "
                         "re-check it with --data and the COL store")
    z = a.arrays
    frames = z["frame"].astype(str)
    pose, orig = z["pose"], z["original"]
    unknown = sorted(set(frames) - set(source.keys()))
    if unknown:
        raise InputError(f"--refined {refined}: frame {unknown[0]} is not a frame of this source; re-check it "
                         "against the data it was refined on")
    n = len(frames)
    free, grasp, orig_coll = np.zeros(n, bool), np.zeros(n, bool), np.zeros(n, bool)
    proto = Protocol()
    for key in np.unique(frames):
        m = np.flatnonzero(frames == key)
        scene, scene_from_cam = frame_meshes(source, key, source.frame(key, proto), opening)
        p = scene_from_cam @ pose[m]
        free[m] = ~scene.collides(p)
        grasp[m] = scene.grasping(p, min_points, opening)
        orig_coll[m] = scene.collides(scene_from_cam @ orig[m])
    res = {"attempted": z["attempted"], "accepted": z["accepted"], "collision_free": free, "grasping": grasp,
           "original_colliding": orig_coll, "label": z["label"], "frame": frames,
           **{k: z[k] for k in ("classifier_score", "scene", "row") if k in z}}
    write_artefact(out, "refinement_checks", res, **{k: a.attrs[k] for k in REFINE_SETTINGS if k in a.attrs})
    return {"proposals": n, "attempted": int(z["attempted"].sum()),
            "attempted_truly_colliding": int((z["attempted"] & orig_coll).sum())}
