"""Run the reference evaluator (graspnetAPI 1.2.11) on scenes of a GraspNet-layout root.

Runs inside the separate venv of scripts/setup_graspnetapi.sh. Usage:

    python graspnet_ref_eval.py time   ROOT DUMP CAMERA OUT.npz SCENE [SCENE ...]
    python graspnet_ref_eval.py record ROOT DUMP CAMERA OUT.npz SCENE [SCENE ...]
    python graspnet_ref_eval.py explain ROOT DUMP CAMERA OUT.json REQUEST.json

``time`` calls graspnetAPI's own ``GraspNetEval.eval_scene`` untouched and writes the per-frame
accuracy arrays ``res`` (scenes, 256, 50, 6) and the CPU seconds of each scene (model loading
included, the interpreter's imports not). ``record`` runs the same ``eval_scene`` with graspnetAPI's
functions wrapped (their results passed on unchanged) and also writes the per-grasp record of every
frame, rows numbered as in the prediction file:

* ``survivors`` (n, 3): frame, row, object (position in the annotation) of each grasp kept by NMS;
* ``evaluated`` (m, 6): frame, row, object, collision, empty, score (min mu, -1 failure) of each
  grasp that reached the collision and force-closure checks; collision is the finger / palm test
  alone (graspnetAPI's own mask, which ORs in the empty test; for empty grasps its
  ``collision_detection`` again with ``empty_thresh=0``).

The wrappers cost little next to the force-closure checks; ``bench_eval.py`` times both modes on
one set to show it.

``frame`` is ``scene * 1000 + annotation id``.
"""

import sys
import time

import numpy as np
from graspnetAPI import GraspNet, GraspNetEval


def _evaluator(root: str, camera: str, scenes: list) -> GraspNetEval:
    # GraspNetEval.__init__ does not pass sceneIds on; build it on the 'custom' split by hand
    ge = GraspNetEval.__new__(GraspNetEval)
    GraspNet.__init__(ge, root, camera, "custom", sceneIds=scenes)
    return ge


def _instrument(log: dict) -> None:
    """Wrap graspnetAPI's nms, nearest-point assignment, collision check and eval_grasp to log them."""
    import graspnetAPI.graspnet_eval as ge_mod
    import graspnetAPI.utils.eval_utils as eu
    from graspnetAPI.grasp import GraspGroup

    nms, closest, collision, eval_grasp = GraspGroup.nms, eu.compute_closest_points, eu.collision_detection, \
        ge_mod.eval_grasp

    def nms_logged(self, *a, **k):
        out = nms(self, *a, **k)
        log["nms_in"], log["nms_out"] = np.asarray(self.grasp_group_array, np.float64), out.grasp_group_array.copy()
        return out

    def closest_logged(a, b):
        idx = closest(a, b)
        log["closest"] = idx
        return idx

    def collision_logged(grasp_list, model_list, dexnet_models, poses, scene_points, outlier=0.05, empty_thresh=10,
                         return_dexgrasps=False):
        out = collision(grasp_list, model_list, dexnet_models, poses, scene_points, outlier=outlier,
                        empty_thresh=empty_thresh, return_dexgrasps=return_dexgrasps)
        # the finger / palm test alone, needed only where the grasp is also empty (elsewhere the mask is it)
        empties = [np.asarray(g)[np.asarray(e, bool)] if len(g) else g for g, e in zip(grasp_list, out[1], strict=True)]
        pure = collision(empties, model_list, dexnet_models, poses, scene_points, outlier=outlier, empty_thresh=0)[0]
        coll = []
        for m, e, p in zip(out[0], out[1], pure, strict=True):
            c = np.array(m, bool)
            if len(c):
                c[np.asarray(e, bool)] = np.asarray(p, bool)
            coll.append(c)
        log["cd"] = ([np.array(g) for g in grasp_list], out[1], coll)
        return out

    def eval_grasp_logged(grasp_group, models, *a, **k):
        out = eval_grasp(grasp_group, models, *a, **k)
        log["sizes"] = [len(m) for m in models]
        log["scores"] = out[1]
        log["frames"].append(_frame_record(log))
        return out

    GraspGroup.nms = nms_logged
    eu.compute_closest_points = closest_logged
    eu.collision_detection = collision_logged
    ge_mod.eval_grasp = eval_grasp_logged


def _frame_record(log: dict) -> tuple:
    rows_in = log["nms_in"]
    index = {}
    for i, r in enumerate(rows_in):
        index.setdefault(r.tobytes(), i)

    def rows_of(arr):
        return np.array([index[r.tobytes()] for r in np.asarray(arr, np.float64)], np.int64)

    owner = np.repeat(np.arange(len(log["sizes"])), log["sizes"])[log["closest"]]
    survivors = np.stack([rows_of(log["nms_out"]), owner], 1) if len(owner) else np.zeros((0, 2), np.int64)
    grasps, empty, pure = log["cd"]
    ev = []
    for i, g in enumerate(grasps):
        if len(g) == 0:
            continue
        ev.append(np.stack([rows_of(g), np.full(len(g), i), np.asarray(pure[i], float), np.asarray(empty[i], float),
                            np.asarray(log["scores"][i], float)], 1))
    evaluated = np.concatenate(ev) if ev else np.zeros((0, 5))
    return survivors, evaluated


def explain(root: str, dump: str, camera: str, out: str, request: str) -> None:
    """Intermediate values of graspnetAPI's force-closure check for chosen grasps (``request``: a JSON
    list of ``[scene, annotation, row, object]``): the dexnet grasp (centre, axis), each jaw's line
    of action (grid coordinates) with its signed distances, the contact points and normals, the
    score. For finding the first step where another evaluator parts from it."""
    import json
    import os

    from graspnetAPI.grasp import GraspGroup
    from graspnetAPI.utils.config import get_config
    from graspnetAPI.utils.dexnet.grasping.grasp import ParallelJawPtGrasp3D
    from graspnetAPI.utils.dexnet.grasping.grasp_quality_config import GraspQualityConfigFactory
    from graspnetAPI.utils.eval_utils import collision_detection, get_grasp_score, transform_points, voxel_sample_points

    lines = []
    find = ParallelJawPtGrasp3D.find_contact

    def find_logged(line_of_action, obj, vis=False, strict=False):
        found, contact = find(line_of_action, obj, vis=vis, strict=strict)
        lines.append((np.array(line_of_action), np.array([obj.sdf[p] for p in line_of_action]), found,
                      None if contact is None else contact.point, None if contact is None or contact.normal is None
                      else contact.normal))
        return found, contact

    ParallelJawPtGrasp3D.find_contact = staticmethod(find_logged)
    config = get_config()
    fc_list = np.array([1.2, 1.0, 0.8, 0.6, 0.4, 0.2])
    cfgs = {}
    for v in fc_list:
        config["metrics"]["force_closure"]["friction_coef"] = round(v, 2)
        cfgs[round(v, 2)] = GraspQualityConfigFactory.create_config(config["metrics"]["force_closure"])
    req = json.loads(open(request).read())
    scenes = sorted({r[0] for r in req})
    ge = _evaluator(root, camera, scenes)
    recs = []
    cache = {}
    for scene, ann, row, obj in req:
        if scene not in cache:
            models, dexmodels, _ = ge.get_scene_models(scene, ann_id=0)
            cache = {scene: ([voxel_sample_points(m, 0.008) for m in models], dexmodels)}
        sampled, dexmodels = cache[scene]
        _, poses, _, _ = ge.get_model_poses(scene, ann)
        g = GraspGroup().from_npy(os.path.join(dump, f"scene_{scene:04d}", camera, f"{ann:04d}.npy")).grasp_group_array
        g[g[:, 1] < 0, 1] = 0
        g[g[:, 1] > 0.1, 1] = 0.1
        grasp = np.asarray(g[row:row + 1], np.float64)
        trans = [transform_points(m, poses[i]) for i, m in enumerate(sampled)]
        gl = [grasp if i == obj else np.zeros((0, 17)) for i in range(len(sampled))]
        _, _, dex = collision_detection(gl, trans, dexmodels, poses, np.concatenate(trans), return_dexgrasps=True)
        dg = dex[obj][0]
        lines.clear()
        found, contacts = dg.close_fingers(dexmodels[obj], check_approach=False)
        loa = lines[:2]
        score = get_grasp_score(dg, dexmodels[obj], fc_list, cfgs)
        recs.append({"key": [scene, ann, row, obj], "centre": dg.center.tolist(), "axis": dg.axis.tolist(),
                     "found": bool(found), "score": float(score),
                     "jaws": [{"grid": j[0].tolist(), "sdf": j[1].tolist(), "found": bool(j[2]),
                               "point": None if j[3] is None else np.asarray(j[3]).tolist(),
                               "normal": None if j[4] is None else np.asarray(j[4]).tolist()} for j in loa]})
    with open(out, "w") as f:
        json.dump(recs, f)


def main() -> None:
    if sys.argv[1] == "explain":
        explain(*sys.argv[2:7])
        return
    mode, root, dump, camera, out, *scenes = sys.argv[1:]
    scenes = [int(s) for s in scenes]
    log = {"frames": []}
    if mode == "record":
        _instrument(log)
    elif mode != "time":
        raise SystemExit(f"mode {mode!r}: expected 'time' or 'record'")
    ge = _evaluator(root, camera, scenes)
    res, secs, surv, ev = [], [], [], []
    for s in scenes:
        log["frames"] = []
        t = time.process_time()
        res.append(np.array(ge.eval_scene(scene_id=s, dump_folder=dump)))
        secs.append(time.process_time() - t)
        for a, (sv, e) in enumerate(log["frames"]):
            f = s * 1000 + a
            surv.append(np.concatenate([np.full((len(sv), 1), f), sv], 1))
            ev.append(np.concatenate([np.full((len(e), 1), f), e], 1))
    extra = {}
    if mode == "record":
        extra = {"survivors": np.concatenate(surv).astype(np.int64), "evaluated": np.concatenate(ev)}
    np.savez(out, res=np.array(res), cpu_seconds=np.array(secs), **extra)


if __name__ == "__main__":
    main()
