"""grasplab-core: the contract shared by datagen, models and evaluation.

It holds the versioned on-disk schema (:mod:`grasplab_core.spec`, :mod:`grasplab_core.store`),
the Franka Panda gripper (:mod:`grasplab_core.gripper`) and the grasp-frame conversions
(:mod:`grasplab_core.grasps`). It depends on numpy, zarr and pydantic only; trimesh is needed
only to load the real gripper meshes.
"""

from grasplab_core.version import SCHEMA_VERSION

__version__ = "1.0.0"
__all__ = ["SCHEMA_VERSION", "__version__"]
