"""grasplab-evaluation: GraspNet-1Billion AP, collision and refinement metrics: score predictions against scenes stores.

Reads data only through grasplab-core (never imports grasplab_datagen).
"""

__version__ = "0.1.0"
SUPPORTED_SCHEMA = ">=1.0,<2"
"""Schema range this package reads (checked by grasplab_core on every open)."""
