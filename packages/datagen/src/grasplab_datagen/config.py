"""Run configurations of every datagen command (:class:`grasplab_core.config.Config`: frozen dataclasses
validated when made, unknown keys rejected).

Each command saves the resolved configuration as ``config.json`` next to its outputs.
"""

from __future__ import annotations

from dataclasses import dataclass

from grasplab_core.config import Config, ConfigError, option

__all__ = ["Config", "ConfigError", "LibraryConfig", "option"]


@dataclass(frozen=True, kw_only=True)
class LibraryConfig(Config):
    """``datagen objects``: build an object library.

    Sizes follow ACRONYM's habit of graspable household objects; density and friction are
    ACRONYM's (150 kg/m^3, 1.0).
    """

    source: str = option("pybullet", doc="'pybullet', 'acronym' or a folder of meshes")
    root: str | None = option(None, doc="ACRONYM root (with grasps/ and meshes/) for source 'acronym'")
    units_scale: float = option(1.0, gt=0, doc="mesh units -> m for a folder source")
    keep_scale: bool = option(False, doc="a folder source keeps its size (units_scale only): no rescaling")
    graspable_only: bool = option(False, doc="drop objects whose smallest extent exceeds the Panda's "
                                                    "0.08 m opening (by default every object is kept)")
    limit: int | None = option(None, ge=1, doc="keep only the first N objects per split group (for demos)")
    similar_fraction: float = option(0.1, ge=0, le=1, doc="share of generator objects held out as 'similar'")
    min_size: float = option(0.05, gt=0, doc="smallest largest-extent after normalisation, m")
    max_size: float = option(0.2, gt=0, doc="largest largest-extent after normalisation, m")
    grasp_size: float = option(0.07, gt=0, doc="smallest extent must fit the 0.08 m Panda opening: at most this, m")
    dilation: float = option(5e-4, ge=0, doc="offset that welds touching bodies, m")
    density: float = option(150.0, gt=0, doc="kg/m^3 (ACRONYM)")
    friction: float = option(1.0, gt=0, doc="Coulomb friction (ACRONYM)")
    min_pose_probability: float = option(0.02, ge=0, doc="stable poses below this probability are dropped")
    max_stable_poses: int = option(10, ge=1)
    hulls: bool = option(True, doc="compute coacd convex hulls for physics")
    coacd_threshold: float = option(0.04, gt=0, doc="coacd concavity threshold (0.08 bridges a mug's cavity)")
    coacd_max_hulls: int = option(64, ge=1)
    seed: int = 0
