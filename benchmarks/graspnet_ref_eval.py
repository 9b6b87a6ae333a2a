"""Run the reference evaluator (graspnetAPI 1.2.11) on scenes of a GraspNet-layout root.

Runs inside the separate venv of scripts/setup_graspnetapi.sh. Usage:
    python graspnet_ref_eval.py ROOT DUMP CAMERA OUT.npz SCENE [SCENE ...]
Writes the per-frame accuracy arrays (scenes, 256, 50, 6) and the seconds per scene.
"""

import sys
import time

import numpy as np
from graspnetAPI import GraspNet, GraspNetEval


def main() -> None:
    root, dump, camera, out, *scenes = sys.argv[1:]
    scenes = [int(s) for s in scenes]
    # GraspNetEval.__init__ does not pass sceneIds on; build it on the 'custom' split by hand
    ge = GraspNetEval.__new__(GraspNetEval)
    GraspNet.__init__(ge, root, camera, "custom", sceneIds=scenes)
    res, secs = [], []
    for s in scenes:
        t = time.perf_counter()
        res.append(np.array(ge.eval_scene(scene_id=s, dump_folder=dump)))
        secs.append(time.perf_counter() - t)
    np.savez(out, res=np.array(res), seconds=np.array(secs))


if __name__ == "__main__":
    main()
