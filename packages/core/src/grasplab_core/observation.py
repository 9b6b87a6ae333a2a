"""A real observation: a depth image + intrinsics (+ an optional segmentation) as a point cloud.

The models' ``predict`` / ``classify`` / ``refine`` / ``filter`` commands take either a view of
a store or files from a real camera; this module reads the files (torch-free) and turns them
into the camera-frame cloud the models see.

Files:

* depth: ``.npy`` (H, W) float metres, or a 16-bit ``.png`` in millimetres (``depth_scale``
  1000, RealSense / GraspNet-1Billion convention); 0 = no return. NaN, infinite or negative
  values are refused (write 0 where there is no return), and so is an image whose size does not
  fit ``K`` (its principal point must lie near the image centre, or, when the ``.json`` gives
  ``width`` and ``height``, the sizes must be equal): a transposed image, another resolution, or
  an (N, 3) point cloud saved as ``.npy``.
* intrinsics ``K``: a ``.txt`` / ``.npy`` 3x3 matrix, or a ``.json`` with ``fx, fy, cx, cy``
  (or ``K``).
* segmentation: ``.npy`` or ``.png`` (H, W) integer labels, 0 = background.

Frames: OpenCV camera (x right, y down, z forward), metres.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grasplab_core.errors import InputError


@dataclass
class Observation:
    """A depth image and what comes with it.

    Attributes:
        depth: (H, W) float32 depth along the optical axis, m (0 = no return).
        K: (3, 3) float64 pinhole intrinsics.
        segmentation: (H, W) int64 labels or None.
    """

    depth: np.ndarray
    K: np.ndarray
    segmentation: np.ndarray | None = None

    def points(self, n: int | None = None, seed: int | np.random.Generator = 0,
               max_depth: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
        """Back-projected camera-frame points and their segment labels.

        Args:
            n: sample this many valid pixels (with replacement only when there are fewer); None = all.
            seed: seed or Generator for the sampling.
            max_depth: ignore returns farther than this, m.

        Returns:
            ``points`` (M, 3) float32 and ``labels`` (M,) int64 (0 without a segmentation).
        """
        valid = self.sample_pixels(n, seed, max_depth)
        pts = backproject(self.depth, self.K, valid)
        labels = (self.segmentation.reshape(-1)[valid].astype(np.int64) if self.segmentation is not None
                  else np.zeros(len(valid), np.int64))
        return pts.astype(np.float32), labels

    def sample_pixels(self, n: int | None = None, seed: int | np.random.Generator = 0,
                      max_depth: float = 3.0) -> np.ndarray:
        """(M,) sorted flat indices of the valid pixels :meth:`points` back-projects (same arguments,
        same draw): per-pixel images aligned with the depth (curvature colours) are read at them."""
        flat = self.depth.reshape(-1)
        valid = np.flatnonzero((flat > 0) & (flat < max_depth))
        if len(valid) == 0:
            raise InputError("the depth image has no valid pixels (all 0, non-finite or beyond "
                             f"{max_depth} m); check the file and --depth-scale")
        if n is not None:
            rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            valid = np.sort(valid[rng.choice(len(valid), n, replace=len(valid) < n)])
        return valid


def backproject(depth: np.ndarray, K: np.ndarray, pixels: np.ndarray | None = None) -> np.ndarray:
    """(M, 3) float64 camera-frame points of flat pixel indices of ``depth`` (all valid pixels when None).

    Args:
        depth: (H, W) depth along the optical axis, m.
        K: (3, 3) pinhole intrinsics.
    """
    flat = depth.reshape(-1)
    if pixels is None:
        pixels = np.flatnonzero(flat > 0)
    v, u = np.divmod(pixels, depth.shape[1])
    z = flat[pixels].astype(np.float64)
    return np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=1)


def _read_image(path: Path, what: str) -> np.ndarray:
    if not path.exists():
        raise InputError(f"--{what} {path}: no such file")
    try:
        if path.suffix == ".npy":
            return np.load(path)
        from PIL import Image

        with Image.open(path) as im:
            return np.asarray(im)
    except Exception as e:  # noqa: BLE001 - any decoder error becomes one clear message
        raise InputError(f"--{what} {path}: cannot read it ({type(e).__name__}: {e}); "
                         "expected .npy or .png") from None


def load_observation(depth: str | Path, K: str | Path, segmentation: str | Path | None = None,
                     depth_scale: float | None = None) -> Observation:
    """Read a depth image, its intrinsics and an optional segmentation.

    Args:
        depth_scale: divide the stored values by this to get metres; None = 1 for float
            ``.npy`` files and 1000 (millimetres) for integer images.

    Raises:
        InputError: naming the file and what is wrong with it.
    """
    dpath = Path(depth)
    d = _read_image(dpath, "depth")
    if d.ndim != 2:
        raise InputError(f"--depth {dpath}: expected a single-channel (H, W) image, got shape {d.shape}")
    if min(d.shape) < MIN_SIDE:
        raise InputError(f"--depth {dpath}: shape {d.shape} is not a depth image (an (N, 3) point cloud?); expected "
                         f"(H, W) with both sides >= {MIN_SIDE}")
    if d.dtype.kind not in "fiu":
        raise InputError(f"--depth {dpath}: dtype {d.dtype}, expected float metres or integer millimetres")
    scale = depth_scale if depth_scale is not None else (1000.0 if np.issubdtype(d.dtype, np.integer) else 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        d = d.astype(np.float32) / np.float32(scale)
    bad = int((~np.isfinite(d)).sum())
    if bad:
        raise InputError(f"--depth {dpath}: {bad} pixels are NaN or infinite; write 0 for pixels without a return")
    neg = int((d < 0).sum())
    if neg:
        raise InputError(f"--depth {dpath}: {neg} pixels have negative depth (min {float(d.min()):.4g} m); depth is "
                         "the distance along the optical axis, 0 for no return")
    from grasplab_core.cameras import load_intrinsics

    K_ = load_intrinsics(K, "--K", size=(d.shape[1], d.shape[0])).matrix
    check_size(d.shape, K_, Path(K), dpath)
    seg = None
    if segmentation is not None:
        seg = _read_image(Path(segmentation), "segmap")
        if seg.shape != d.shape:
            raise InputError(f"--segmap {segmentation}: shape {seg.shape} differs from the depth's {d.shape}")
        seg = seg.astype(np.int64)
    return Observation(d, K_, seg)


MIN_SIDE = 16
CENTRE_TOLERANCE = 0.15
"""The principal point may sit this fraction of the image size off its centre (real cameras: < 0.03)."""


def check_size(shape: tuple[int, ...], K: np.ndarray, kpath: Path, dpath: Path) -> None:
    """Refuse a depth image whose size does not fit the intrinsics ``K``.

    Raises:
        InputError: naming both files, the image size and what ``K`` implies.
    """
    h, w = int(shape[0]), int(shape[1])
    if kpath.suffix == ".json":
        try:
            d = json.loads(kpath.read_text())
        except (OSError, ValueError):
            d = {}
        if "width" in d and "height" in d and (int(d["width"]), int(d["height"])) != (w, h):
            raise InputError(f"--depth {dpath} is {w}x{h} but --K {kpath} is for {int(d['width'])}x{int(d['height'])} "
                             "images; give the intrinsics of this camera mode")
    off_x, off_y = abs(K[0, 2] / w - 0.5), abs(K[1, 2] / h - 0.5)
    if off_x > CENTRE_TOLERANCE or off_y > CENTRE_TOLERANCE:
        raise InputError(f"--depth {dpath} is {w}x{h} but --K {kpath} puts the principal point at "
                         f"({K[0, 2]:.1f}, {K[1, 2]:.1f}), far from the image centre: K belongs to another image size "
                         "(or the image is transposed); give the K of this image")
