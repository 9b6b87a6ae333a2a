"""grasplab-core: the contract shared by datagen, models and evaluation.

It holds the versioned on-disk schema (:mod:`grasplab_core.spec`, :mod:`grasplab_core.store`),
the Franka Panda gripper (:mod:`grasplab_core.gripper`) and the grasp-frame conversions
(:mod:`grasplab_core.grasps`). It depends on numpy, zarr and fsspec only; the extras add trimesh
(``meshes``: the real gripper meshes), Pillow (``images``: PNG depth images) and click (``cli``: the
command-line runner the three tools share).
"""

from grasplab_core.version import SCHEMA_VERSION

__version__ = "1.0.0"
__all__ = ["SCHEMA_VERSION", "__version__"]
