"""fcl geometry shared by the packages that check collisions (datagen's grasp and scene checks, evaluation's
full-mesh checks): one way to turn a triangle mesh into an fcl BVH.

python-fcl is imported only when called (``grasplab-core[collision]``); core itself checks nothing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from grasplab_core.errors import missing_extra

EXTRA = "collision"  # this module is core's [collision] extra (tests/boundaries/test_dependencies.py)


def bvh_model(vertices: np.ndarray, faces: np.ndarray) -> Any:
    """An ``fcl.BVHModel`` of a triangle mesh: vertices (V, 3) float64 in the mesh's frame (m), faces (F, 3).

    Raises:
        MissingExtraError: python-fcl is not installed (``grasplab-core[collision]``).
    """
    try:
        import fcl
    except ImportError as e:
        raise missing_extra(EXTRA, __name__, e) from None

    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, np.float64), np.asarray(faces, np.int32))
    m.endModel()
    return m
