"""Off-screen depth and instance segmentation by ray casting (Open3D, no display, no OpenGL)."""

from __future__ import annotations

import numpy as np

from grasplab_datagen.render.cameras import Intrinsics

NO_HIT = -1


class SceneRaycaster:
    """Triangle meshes in the world frame, each with a segmentation label; built once per scene.

    Args:
        meshes: ``(vertices (V, 3), faces (F, 3), label)`` in the world frame; labels are the
            segmentation values (0 support, k + 1 for the scene's k-th object).
        threads: ray-casting threads (1 inside a Dask worker that owns one core; 0 = all).
    """

    def __init__(self, meshes: list[tuple[np.ndarray, np.ndarray, int]], threads: int = 1) -> None:
        import open3d as o3d

        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        labels = []
        self.faces = [np.asarray(f, np.int64) for _, f, _ in meshes]
        for v, f, label in meshes:
            self.scene.add_triangles(o3d.core.Tensor(np.asarray(v, np.float32)),
                                     o3d.core.Tensor(np.asarray(f, np.uint32)))
            labels.append(label)
        self.labels = np.asarray(labels, np.int16)
        self.threads = threads
        self._dirs: dict[Intrinsics, np.ndarray] = {}

    def _cam_dirs(self, K: Intrinsics) -> np.ndarray:
        """(H*W, 3) f4 camera-frame ray directions with z = 1 (so the hit distance is the depth)."""
        if K not in self._dirs:
            u, v = np.meshgrid(np.arange(K.width, dtype=np.float64), np.arange(K.height, dtype=np.float64))
            self._dirs[K] = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], -1).reshape(-1, 3).astype(np.float32)
        return self._dirs[K]

    def render(self, K: Intrinsics, world_from_cam: np.ndarray, hits: bool = False) -> tuple[np.ndarray, ...]:
        """Depth and segmentation of one view.

        Args:
            K: intrinsics.
            world_from_cam: (4, 4) OpenCV camera pose.

        Returns:
            depth (H, W) f4 in m along the optical axis (0 where no surface), and segmentation
            (H, W) i2 (:data:`NO_HIT` where no surface); with ``hits`` also a dict of per-pixel
            ``geometry`` (H*W,) (mesh index, -1 none), ``triangle`` (H*W,) and barycentric ``uv``
            (H*W, 2) (hit = (1 - u - v) a + u b + v c).
        """
        dirs = self._cam_dirs(K)
        rays = np.empty((len(dirs), 6), np.float32)
        rays[:, :3] = world_from_cam[:3, 3]
        np.matmul(dirs, world_from_cam[:3, :3].T.astype(np.float32), out=rays[:, 3:])
        r = self.scene.cast_rays(self._o3d.core.Tensor.from_numpy(rays), nthreads=self.threads)
        t = r["t_hit"].numpy().reshape(K.height, K.width)
        gid = r["geometry_ids"].numpy().reshape(K.height, K.width)
        lut = np.append(self.labels, np.int16(NO_HIT))
        seg = lut[np.minimum(gid, len(self.labels))]
        depth = np.where(seg != NO_HIT, t, np.float32(0.0))
        if not hits:
            return depth.astype(np.float32, copy=False), seg
        g = np.where(seg.reshape(-1) != NO_HIT, gid.reshape(-1).astype(np.int64), -1)
        info = {"geometry": g, "triangle": r["primitive_ids"].numpy().reshape(-1).astype(np.int64),
                "uv": r["primitive_uvs"].numpy().reshape(-1, 2)}
        return depth.astype(np.float32, copy=False), seg, info
