#!/usr/bin/env bash
# A separate venv with the reference evaluator graspnetAPI 1.2.11, for `make bench` only.
# Its pins need care (anchors note graspnet_eval §1.10): the vendored dexnet uses np.float / np.int,
# so numpy < 1.24; autolab_core is installed without its ROS-era dependencies.
set -euo pipefail
VENV=${1:-.venv-graspnetapi}
[ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c "from graspnetAPI import GraspNetEval" 2>/dev/null && exit 0
python3 -m venv "$VENV"
PIP="$VENV/bin/pip install -q"
$PIP "numpy==1.23.5" cython wheel setuptools
$PIP --no-deps graspnetapi==1.2.11
$PIP --no-build-isolation grasp_nms==1.0.2
$PIP "numpy==1.23.5" "open3d==0.18.0" "scipy==1.10.1" "trimesh<4" "transforms3d==0.3.1" tqdm Pillow \
  "opencv-python-headless<4.9" "scikit-image==0.21.0" "matplotlib<3.9" pywavefront "ruamel.yaml" scikit-learn \
  pyyaml colorlog multiprocess setproctitle cvxopt
$PIP --no-deps "autolab_core==1.1.1"
$PIP "numpy==1.23.5"
"$VENV/bin/python" -c "from graspnetAPI import GraspNetEval; print('graspnetAPI ready in $VENV')"
