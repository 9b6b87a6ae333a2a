"""Virtual cameras: poses on a quarter sphere above the support (§4.3.1, §5.1.2.1); the intrinsics and their
presets are core's (:mod:`grasplab_core.cameras`).

Camera frame: OpenCV (x right, y down, z forward along the optical axis).

Poses: the camera sits at distance ``d ~ U[0.7, 1.3]`` m from the support centre (the top face's
centre, the world origin), looks at it, and keeps world z "up" in the image (no roll). Its
direction is uniform by *area* on the spherical cap of elevations in ``[30, 90]`` degrees over all
azimuths: that cap is exactly a quarter of the sphere (area ``2 pi (1 - sin 30) = pi``), the
"quarter sphere above the support" of the thesis. Contact-GraspNet's sampler meant elevations
30-150 degrees but divides by 180 without the factor pi, so its cameras actually sit at
9.5-47.7 degrees (anchors note cgn_acronym §1.2 Step E); here the ranges mean what they say.
"""

from __future__ import annotations

import numpy as np


def look_at(eye: np.ndarray, target: np.ndarray, up: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``world_from_cam`` (n, 4, 4) of OpenCV cameras at ``eye`` (n, 3) looking at ``target`` (3,).

    The image's "up" (-y) is the projection of ``up``; the camera must not look along ``up``
    exactly (a straight-down view falls back to world +y as the image's up).
    """
    eye = np.atleast_2d(np.asarray(eye, np.float64))
    up = np.asarray(up, np.float64)
    z = np.asarray(target, np.float64) - eye
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    ref = np.where(np.abs(z @ up)[:, None] > 1 - 1e-9, np.array([[0.0, 1.0, 0.0]]), up[None])
    x = np.cross(z, ref)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    out = np.zeros((len(eye), 4, 4))
    out[:, :3, 0], out[:, :3, 1], out[:, :3, 2], out[:, :3, 3] = x, y, z, eye
    out[:, 3, 3] = 1.0
    return out


def sample_camera_poses(n: int, rng: np.random.Generator, distance: tuple[float, float] = (0.7, 1.3),
                        elevation_deg: tuple[float, float] = (30.0, 90.0),
                        azimuth_deg: tuple[float, float] = (0.0, 360.0),
                        target: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> np.ndarray:
    """(n, 4, 4) ``world_from_cam`` uniform by area over the elevation/azimuth patch.

    Args:
        n: poses.
        rng: generator.
        distance: camera-target distance range, m.
        elevation_deg: elevation above the support plane, degrees (sampled uniform in sine).
        azimuth_deg: azimuth about world z, degrees.
        target: point looked at (the support centre).
    """
    lo, hi = np.radians(elevation_deg)
    el = np.arcsin(rng.uniform(np.sin(lo), np.sin(min(hi, np.radians(89.999))), n))
    az = np.radians(rng.uniform(*azimuth_deg, n))
    d = rng.uniform(*distance, n)
    eye = np.asarray(target) + d[:, None] * np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)
    return look_at(eye, np.asarray(target, np.float64))
