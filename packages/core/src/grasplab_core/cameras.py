"""Pinhole cameras: the intrinsics every package reads (rendered views, real depth images), and the presets.

Pixel ``(u, v)`` has its centre at ``(u, v)``; camera frames are OpenCV's (x right, y down, z forward);
lengths in pixels.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasplab_core.config import Config, Presets, option
from grasplab_core.errors import InputError


@dataclass(frozen=True)
class Intrinsics(Config):
    """A pinhole camera.

    Attributes:
        width, height: image size, px.
        fx, fy, cx, cy: focal lengths and principal point, px.
    """

    width: int = option(ge=1)
    height: int = option(ge=1)
    fx: float = option(gt=0)
    fy: float = option(gt=0)
    cx: float = option()
    cy: float = option()

    @property
    def matrix(self) -> np.ndarray:
        """(3, 3) K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, K: np.ndarray, width: int, height: int) -> Intrinsics:
        """From a (3, 3) pinhole matrix and the image size (px)."""
        K = np.asarray(K, np.float64).reshape(3, 3)
        return cls(int(width), int(height), float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]))


CAMERAS: Presets[Intrinsics] = Presets("camera", {
    # Contact-GraspNet's scene_renderer 'realsense' (640 x 480)
    "realsense": Intrinsics(640, 480, 616.365, 616.203, 310.259, 236.600),
    # Azure Kinect: Contact-GraspNet 'kinect_azure' = GraspNet-1Billion 'kinect' (1280 x 720)
    "kinect": Intrinsics(1280, 720, 631.549, 631.208, 638.435, 366.499),
    # GraspNet-1Billion RealSense D435 (1280 x 720)
    "graspnet-realsense": Intrinsics(1280, 720, 927.17, 927.37, 651.32, 349.62),
})
"""The camera presets by name."""


def load_intrinsics(spec: str | Path, option_name: str = "--camera", size: tuple[int, int] | None = None) -> Intrinsics:
    """The one reader of intrinsics: a preset name (:data:`CAMERAS`), a ``.json`` (``width height fx fy cx
    cy``, or ``fx fy cx cy`` / ``K`` with the size given), or a 3x3 matrix as ``.txt`` / ``.npy``.

    Args:
        spec: the preset or the file.
        option_name: the option that named it, in the message (``--camera``, ``--K``).
        size: (width, height) px of the image, for files that hold only the matrix (a real depth
            image's own size); a file's own width and height win.

    Raises:
        InputError: neither a preset nor a readable file of a pinhole camera (one line: what is wrong).
    """
    if isinstance(spec, str) and spec in CAMERAS:
        return CAMERAS[spec]
    p = Path(spec)
    if not p.exists():
        near = CAMERAS.did_you_mean(str(spec)) if "/" not in str(spec) and "." not in p.name else ""
        raise InputError(f"{option_name} {spec}: not a preset ({', '.join(CAMERAS)}) and no such file{near}")
    what = "width, height, fx, fy, cx, cy" if size is None else "fx, fy, cx, cy (or K)"
    try:
        if p.suffix == ".json":
            d = json.loads(p.read_text())
            K = np.asarray(d["K"], float) if "K" in d else np.array(
                [[d["fx"], 0, d["cx"]], [0, d["fy"], d["cy"]], [0, 0, 1]], float)
            w, h = (d["width"], d["height"]) if "width" in d or size is None else size
        else:
            K = np.load(p).astype(float) if p.suffix == ".npy" else np.loadtxt(p, dtype=float)
            if size is None:
                raise InputError(f"{option_name} {p}: a bare matrix has no image size; give a .json with {what}")
            w, h = size
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise InputError(f"{option_name} {p}: cannot read intrinsics ({type(e).__name__}: {e}); give a .json with "
                         f"{what}{'' if size is None else ' or a 3x3 matrix (.txt/.npy)'}") from None
    K = np.asarray(K, float).reshape(-1)
    if K.size != 9 or K[0] <= 0 or K[4] <= 0:
        raise InputError(f"{option_name} {p}: expected a 3x3 pinhole matrix with positive fx, fy; got {K.tolist()}")
    try:
        return Intrinsics.from_matrix(K, w, h)
    except (ValueError, TypeError) as e:
        raise InputError(f"{option_name} {p}: {e}") from None
