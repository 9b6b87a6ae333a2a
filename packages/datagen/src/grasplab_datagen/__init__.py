"""grasplab-datagen: where grasps are born (objects/, grasps/), placed in clutter (scenes/),
rendered (render/) and written as shards through grasplab-core."""

__version__ = "0.1.0"
