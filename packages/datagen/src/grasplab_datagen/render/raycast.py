"""Off-screen depth and instance segmentation by ray casting (Open3D, no display, no OpenGL)."""

from __future__ import annotations

import numpy as np
from grasplab_core.cameras import Intrinsics

NO_HIT = -1
EDGE_MARGIN = 1e-5  # m: rays this close to an edge of the support's triangles are cast, not computed

_RAYS: dict[int, np.ndarray] = {}
_PIXELS: dict[Intrinsics, np.ndarray] = {}


def _ray_buffer(n: int) -> np.ndarray:
    """A (n, 6) f4 scratch array for ray origins and directions, kept between views."""
    if n not in _RAYS:
        _RAYS.clear()
        _RAYS[n] = np.empty((n, 6), np.float32)
    return _RAYS[n]


class SceneRaycaster:
    """Triangle meshes in the world frame, each with a segmentation label; built once per scene.

    All meshes go into one Open3D geometry (one BVH: its build, on the first cast, is about half
    the cost of one BVH per mesh, and casts are faster too); a triangle's mesh and label are
    looked up from the primitive id. Only the pixels inside the image rectangle that bounds the
    projected mesh boxes are cast (the others cannot hit anything). When the first mesh is a box
    (the support), only the pixels inside the other meshes' silhouette polygons are cast
    (:meth:`object_pixels`), and the box is intersected analytically elsewhere
    (:meth:`_render_with_box`; the same images, depth within float rounding).

    Args:
        meshes: ``(vertices (V, 3), faces (F, 3), label)`` in the world frame; labels are the
            segmentation values (0 support, k + 1 for the scene's k-th object).
        threads: ray-casting threads (1 inside a Dask worker that owns one core; 0 = all).
    """

    def __init__(self, meshes: list[tuple[np.ndarray, np.ndarray, int]], threads: int = 1) -> None:
        import open3d as o3d

        self._o3d = o3d
        self.faces = [np.asarray(f, np.int64) for _, f, _ in meshes]
        self.labels = np.asarray([label for _, _, label in meshes], np.int16)
        n_f = np.array([len(f) for f in self.faces], np.int64)
        self._tri_ends = np.cumsum(n_f)  # (M,) end offsets of each mesh's triangles in the merged geometry
        self._tri_label = np.append(np.repeat(self.labels, n_f), np.int16(NO_HIT))  # (F + 1,), last: no hit
        self._verts = [np.asarray(v, np.float32) for v, _, _ in meshes]
        self._scene = None
        corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], np.float64)
        boxes = [(v.min(0), v.max(0)) for v in self._verts if len(v)]
        self._corners = np.concatenate([lo + corners * (hi - lo) for lo, hi in boxes]) if boxes else np.zeros((0, 3))
        # a first mesh that is a box (the support) is intersected analytically; the others get the BVH
        self._box = _as_box(self._verts[0], self.faces[0]) if meshes else None
        if self._box is not None:
            obj = [(v.min(0), v.max(0)) for v in self._verts[1:] if len(v)]
            self._obj_corners = (np.concatenate([lo + corners * (hi - lo) for lo, hi in obj]) if obj
                                 else np.zeros((0, 3)))
            obj_verts = [v for v in self._verts[1:] if len(v)]  # the BVH's own (f4) vertices, in f8
            self._obj_verts = np.concatenate(obj_verts).astype(np.float64) if obj_verts else np.zeros((0, 3))
            self._obj_ends = np.cumsum([len(v) for v in obj_verts], dtype=np.int64)  # (M,) end offsets
            self._obj_starts = self._obj_ends - [len(v) for v in obj_verts]
        self.threads = threads

    def _build(self, which: range) -> object:
        """An Open3D scene of the meshes ``which`` merged into one geometry (None when they have no triangles)."""
        o3d = self._o3d
        verts = [self._verts[i] for i in which]
        faces = [self.faces[i] for i in which]
        if not sum(len(f) for f in faces):
            return None
        v_off = np.cumsum([0] + [len(v) for v in verts[:-1]])
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(np.concatenate(verts)),
                            o3d.core.Tensor(np.concatenate([f + o for f, o in zip(faces, v_off, strict=True)])
                                            .astype(np.uint32)))
        return scene

    @property
    def scene(self) -> object:
        """The Open3D scene of every mesh (one geometry), built on first use."""
        if self._scene is None:
            self._scene = self._build(range(len(self.faces)))
            if self._scene is None:
                self._scene = self._o3d.t.geometry.RaycastingScene()
        return self._scene

    def _cam_pixels(self, K: Intrinsics) -> np.ndarray:
        """(H, W, 4) f4 homogeneous camera-frame ray directions ``(x, y, 1, 1)``, with z = 1 (so
        the hit distance is the depth); one product with a (4, 6) matrix gives origin and
        direction of every ray."""
        if K not in _PIXELS:  # module-level: one per camera, shared by every scene of the process
            u, v = np.meshgrid(np.arange(K.width, dtype=np.float64), np.arange(K.height, dtype=np.float64))
            one = np.ones_like(u)
            if len(_PIXELS) > 8:
                _PIXELS.clear()
            _PIXELS[K] = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, one, one], -1).astype(np.float32)
        return _PIXELS[K]

    def image_window(self, K: Intrinsics, world_from_cam: np.ndarray,
                     corners: np.ndarray | None = None) -> tuple[slice, slice]:
        """Rows and columns of the image that can see a mesh: the pixel rectangle bounding the
        projections of the meshes' world-axis boxes (the whole image when a box corner is not in
        front of the camera); ``corners`` (8M, 3) another set of box corners."""
        full = (slice(0, K.height), slice(0, K.width))
        corners = self._corners if corners is None else corners
        if len(corners) == 0:
            return slice(0, 0), slice(0, 0)
        R, t = world_from_cam[:3, :3], world_from_cam[:3, 3]
        c = (corners - t) @ R  # camera frame
        if (c[:, 2] <= 1e-6).any():
            return full
        u = K.fx * c[:, 0] / c[:, 2] + K.cx
        v = K.fy * c[:, 1] / c[:, 2] + K.cy
        # pixel (i, j) casts through (j, i): keep every pixel whose centre can fall inside the box
        c0, c1 = int(np.clip(np.floor(u.min()) - 1, 0, K.width)), int(np.clip(np.ceil(u.max()) + 2, 0, K.width))
        r0, r1 = int(np.clip(np.floor(v.min()) - 1, 0, K.height)), int(np.clip(np.ceil(v.max()) + 2, 0, K.height))
        return slice(r0, r1), slice(c0, c1)

    def render(self, K: Intrinsics, world_from_cam: np.ndarray, hits: bool = False) -> tuple[np.ndarray, ...]:
        """Depth and segmentation of one view.

        Args:
            K: intrinsics.
            world_from_cam: (4, 4) OpenCV camera pose.

        Returns:
            depth (H, W) f4 in m along the optical axis (0 where no surface), and segmentation
            (H, W) i2 (:data:`NO_HIT` where no surface); with ``hits`` also a dict of per-pixel
            ``geometry`` (H*W,) (mesh index, -1 none), ``triangle`` (H*W,) (the mesh's own face
            index) and barycentric ``uv`` (H*W, 2) (hit = (1 - u - v) a + u b + v c).
        """
        if self._box is not None and not hits:
            return self._render_with_box(K, world_from_cam)
        rows, cols = self.image_window(K, world_from_cam)
        h, w = rows.stop - rows.start, cols.stop - cols.start
        depth = np.zeros((K.height, K.width), np.float32)
        seg = np.full((K.height, K.width), NO_HIT, np.int16)
        if hits:
            prim = np.full(K.height * K.width, len(self._tri_label) - 1, np.int64)
            uv = np.zeros((K.height * K.width, 2), np.float32)
        if h * w:
            rays = _ray_buffer(K.height * K.width)[: h * w]  # reused: fresh pages cost more than the maths
            to_rays = np.zeros((4, 6), np.float32)  # (x, y, 1, 1) -> (origin, R (x, y, 1))
            to_rays[3, :3] = world_from_cam[:3, 3]
            to_rays[:3, 3:] = world_from_cam[:3, :3].T
            np.matmul(self._cam_pixels(K)[rows, cols], to_rays, out=rays.reshape(h, w, 6))
            r = self.scene.cast_rays(self._o3d.core.Tensor.from_numpy(rays), nthreads=self.threads)
            # one geometry: a miss is the invalid id 2**32 - 1, clipped to the lookup's last entry
            p = np.minimum(r["primitive_ids"].numpy().reshape(h, w), np.uint32(len(self._tri_label) - 1))
            s = self._tri_label[p]
            seg[rows, cols] = s
            depth[rows, cols] = np.where(s != NO_HIT, r["t_hit"].numpy().reshape(h, w), np.float32(0.0))
            if hits:
                prim.reshape(K.height, K.width)[rows, cols] = p
                uv.reshape(K.height, K.width, 2)[rows, cols] = r["primitive_uvs"].numpy().reshape(h, w, 2)
        if not hits:
            return depth, seg
        hit = prim < len(self._tri_label) - 1
        mesh = np.searchsorted(self._tri_ends, prim, side="right")
        starts = np.concatenate([[0], self._tri_ends])
        info = {"geometry": np.where(hit, mesh, -1).astype(np.int64),
                "triangle": np.where(hit, prim - starts[np.minimum(mesh, len(starts) - 1)], 0).astype(np.int64),
                "uv": uv}
        return depth, seg, info

    def object_pixels(self, K: Intrinsics, world_from_cam: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Mark in ``out`` (H, W) bool the pixels whose ray can reach a mesh other than the first (the
        box): per mesh, the pixels inside the 16-sided polygon that bounds its projected vertices
        (so the projection of every triangle of it), grown by :data:`SILHOUETTE_MARGIN` px
        (``mark_silhouettes``); its whole box window when a vertex is not in front of the camera.
        Returns ``out``."""
        from grasplab_datagen.render._raycast_kernels import mark_silhouettes

        if not len(self._obj_ends):
            return out
        R, t = np.asarray(world_from_cam[:3, :3], np.float64), np.asarray(world_from_cam[:3, 3], np.float64)
        c = (self._obj_verts - t) @ R  # (V, 3) camera frame
        z = c[:, 2]
        behind = np.minimum.reduceat(z, self._obj_starts) <= 1e-6  # (M,) a vertex not in front of the camera
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack([K.fx * c[:, 0] / z + K.cx, K.fy * c[:, 1] / z + K.cy], 1)
        mark_silhouettes(out, uv, self._obj_ends, behind, SILHOUETTE_MARGIN)
        for k in np.flatnonzero(behind):
            rows, cols = self.image_window(K, world_from_cam, self._obj_corners.reshape(-1, 8, 3)[k])
            out[rows, cols] = True
        return out

    def _render_with_box(self, K: Intrinsics, world_from_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`render` with the first mesh, a box (the support), intersected analytically
        wherever nothing else can be seen.

        The pixels that can see another mesh (:meth:`object_pixels`: inside the 16-sided polygon
        around its projected vertices) are cast (Open3D) against every mesh, exactly as before. Elsewhere only the box can be hit: its depth is the slab
        method's in float64, rounded to f4 (within a few um of the triangle cast's f4 value), and
        the rays that pass within :data:`EDGE_MARGIN` of an edge of its triangles (its edges and
        its faces' diagonals, where Open3D's float32 test and its BVH decide hit or miss) are cast
        as well. So every pixel's segmentation and hit or miss are those of one cast of everything.
        """
        from grasplab_datagen.render._raycast_kernels import box_depth

        centre, rot, half, diag = self._box
        R, t = world_from_cam[:3, :3].astype(np.float64), world_from_cam[:3, 3].astype(np.float64)
        depth = np.zeros((K.height, K.width), np.float32)
        seg = np.full((K.height, K.width), NO_HIT, np.int16)
        cast = np.zeros((K.height, K.width), bool)  # the pixels that go to Open3D: the windows, then close calls
        self.object_pixels(K, world_from_cam, cast)
        box_depth(float(K.fx), float(K.fy), float(K.cx), float(K.cy), rot.T @ R, rot.T @ (t - centre), half, diag,
                  EDGE_MARGIN, depth, seg, self.labels[0], cast)
        pix = np.flatnonzero(cast)
        if len(pix):
            to_rays = np.zeros((4, 6), np.float32)  # (x, y, 1, 1) -> (origin, R (x, y, 1))
            to_rays[3, :3] = world_from_cam[:3, 3]
            to_rays[:3, 3:] = world_from_cam[:3, :3].T
            rays = _ray_buffer(K.height * K.width)[: len(pix)]
            np.matmul(self._cam_pixels(K).reshape(-1, 4)[pix], to_rays, out=rays)
            r = self.scene.cast_rays(self._o3d.core.Tensor.from_numpy(rays), nthreads=self.threads)
            s = self._tri_label[np.minimum(r["primitive_ids"].numpy(), np.uint32(len(self._tri_label) - 1))]
            seg.reshape(-1)[pix] = s
            depth.reshape(-1)[pix] = np.where(s != NO_HIT, r["t_hit"].numpy(), np.float32(0.0))
        return depth, seg


SILHOUETTE_MARGIN = 1.5  # px: a pixel whose centre is this close to a mesh's silhouette polygon is cast


def _as_box(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(centre (3,), rotation (3, 3) world from box, half extents (3,), face diagonals (3, 2): see
    ``box_depth``) of a mesh that is exactly a trimesh box (8 corners in ``trimesh.creation.box``'s
    order, each face two triangles), else None."""
    v = np.asarray(vertices, np.float64)
    if v.shape != (8, 3) or len(faces) != 12:
        return None
    centre = v.mean(0)
    axes = np.stack([v[4] - v[0], v[2] - v[0], v[1] - v[0]], 1)  # columns: x, y, z edges
    ext = np.linalg.norm(axes, axis=0)
    if np.any(ext <= 0):
        return None
    rot = axes / ext
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        return None
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], np.float64)
    if not np.allclose(centre + (signs * ext / 2) @ rot.T, v, atol=1e-6 * max(1.0, float(ext.max()))):
        return None
    # each face's diagonal (the edge its two triangles share): the sign relating its in-face coordinates
    diag = np.zeros((3, 2))
    f = np.asarray(faces, np.int64)
    for a in range(3):
        for side, sg in enumerate((-1.0, 1.0)):
            on = [t for t in f if np.all(signs[t, a] == sg)]  # the face's two triangles
            if len(on) != 2:
                return None
            shared = sorted(set(on[0].tolist()) & set(on[1].tolist()))
            if len(shared) != 2:
                return None
            u, w = [b for b in range(3) if b != a]
            c0 = signs[shared[0]]
            diag[a, side] = c0[u] * c0[w]
    return centre, rot, ext / 2, diag
