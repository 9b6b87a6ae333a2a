"""The tiny presets of the models' tests (seconds per training step on a CPU), defined once.

Imported by the tests of tests/models (their folder is on ``sys.path``) and by ``ddp_worker.py``.
"""

from grasplab_models.collision.net import PRESETS as COLLISION
from grasplab_models.collision.net import SALayer
from grasplab_models.contact.net import PRESETS as CONTACT
from grasplab_models.graspnet.net import PRESETS as GRASPNET

CONTACT_TINY = CONTACT["cpu-small"].replace(
    name="tiny", points=64, npoints=(32, 16, 8), nsamples=((8, 8, 8), (8, 8, 8), (4, 4, 4)),
    mlps=(((8, 16),) * 3, ((16, 16),) * 3, ((16, 32),) * 3), global_mlp=(32, 32),
    fp=((32, 32), (32, 32), (32, 32)), topk=16, batch=2, lr=5e-3)
"""Contact-GraspNet: 64 points, three small SA layers."""

COLLISION_TINY = COLLISION["cpu-small"].replace(
    name="tiny", scene_points=64, gripper_points=32, layers=(SALayer(16, (0.2, 0.4), (8, 8), ((8, 16), (8, 16))),),
    global_mlp=(32, 32), fc=(16,), dropout=0.0, batch=8, lr=5e-3)
"""Collision-GraspNet (faithful): 64 scene and 32 gripper points, one SA layer."""

GRASPNET_TINY = GRASPNET["cpu-small"].replace(
    name="tiny", points=400, sa_npoints=(128, 64, 32, 16), sa_nsamples=(8, 8, 8, 8), sa_radii=(0.02, 0.05, 0.1, 0.2),
    sa_mlps=((16, 32), (32, 32), (32, 32), (32, 32)), fp_mlps=((32,), (32,)), crop_nsample=16, crop_mlp=(16, 32),
    op_mlp=(32,), tol_mlp=(32,), num_view=60)
"""GraspNet: 400 points, 60 views."""
