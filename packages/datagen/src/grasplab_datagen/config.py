"""Run configurations of every datagen command (pydantic, frozen, unknown keys rejected).

Each command saves the resolved configuration as ``config.json`` next to its outputs.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field


class Config(BaseModel):
    """Base: frozen, strict about unknown keys, JSON round-trip."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    def digest(self) -> str:
        """Short hash of the configuration (what a resumed run must match)."""
        return hashlib.sha256(self.model_dump_json().encode()).hexdigest()[:16]

    def save(self, path: str | Path) -> None:
        """Write as JSON (atomically)."""
        path = Path(path)
        tmp = path.with_name(f".tmp-{path.name}")
        tmp.write_text(json.dumps(self.model_dump(mode="json"), indent=2) + "\n")
        tmp.replace(path)


class LibraryConfig(Config):
    """``datagen objects``: build an object library.

    Sizes follow ACRONYM's habit of graspable household objects; density and friction are
    ACRONYM's (150 kg/m^3, 1.0).
    """

    source: str = Field("pybullet", description="'pybullet', 'acronym' or a folder of meshes")
    root: str | None = Field(None, description="ACRONYM root (with grasps/ and meshes/) for source 'acronym'")
    units_scale: float = Field(1.0, gt=0, description="mesh units -> m for a folder source")
    keep_scale: bool = Field(False, description="a folder source keeps its size (units_scale only): no rescaling")
    graspable_only: bool = Field(False, description="drop objects whose smallest extent exceeds the Panda's "
                                                    "0.08 m opening (by default every object is kept)")
    limit: int | None = Field(None, ge=1, description="keep only the first N objects per split group (for demos)")
    similar_fraction: float = Field(0.1, ge=0, le=1, description="share of generator objects held out as 'similar'")
    min_size: float = Field(0.05, gt=0, description="smallest largest-extent after normalisation, m")
    max_size: float = Field(0.2, gt=0, description="largest largest-extent after normalisation, m")
    grasp_size: float = Field(0.07, gt=0, description="smallest extent must fit the 0.08 m Panda opening: at most this, m")
    dilation: float = Field(5e-4, ge=0, description="offset that welds touching bodies, m")
    density: float = Field(150.0, gt=0, description="kg/m^3 (ACRONYM)")
    friction: float = Field(1.0, gt=0, description="Coulomb friction (ACRONYM)")
    min_pose_probability: float = Field(0.02, ge=0, description="stable poses below this probability are dropped")
    max_stable_poses: int = Field(10, ge=1)
    hulls: bool = Field(True, description="compute coacd convex hulls for physics")
    coacd_threshold: float = Field(0.04, gt=0, description="coacd concavity threshold (0.08 bridges a mug's cavity)")
    coacd_max_hulls: int = Field(64, ge=1)
    seed: int = 0
