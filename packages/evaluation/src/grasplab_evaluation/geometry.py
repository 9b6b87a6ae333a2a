"""Vectorised pieces of the protocol: NMS, voxel downsampling, the eval-time gripper check, force closure.

Grasps are GraspNet-1Billion rows (n, 17): score, width, height, depth, rotation (row-major 3x3,
columns approach / width / height), translation, object id; all in one frame (the camera's).
"""

from __future__ import annotations

import numpy as np

from grasplab_evaluation.protocol import Protocol


def rotations(rows: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotation matrices of GraspNet rows."""
    return rows[:, 4:13].reshape(-1, 3, 3)


def grasp_nms(rows: np.ndarray, translation: float, rotation: float, block: int = 512) -> np.ndarray:
    """Greedy NMS as ``grasp_nms.nms_grasp``: indices of the kept rows, best score first.

    A kept grasp removes every later (lower-scored) grasp with translation distance < ``translation``
    AND geodesic rotation angle < ``rotation``. The 180-degree twin about the approach (angle pi)
    survives, as in the reference.

    The greedy pass runs over blocks of ``block`` grasps in score order: a block's grasps near a
    grasp kept by an earlier block are found with a KD-tree over the kept translations (kept
    grasps are pairwise apart, so each has a bounded number of kept neighbours), those near an
    earlier grasp of the same block with one dense ``(block, block)`` test. Time and memory grow
    with n (not n^2): 1e5 rows take about a second.
    """
    from scipy.spatial import cKDTree

    n = len(rows)
    if n == 0:
        return np.zeros(0, np.int64)
    order = np.argsort(-rows[:, 0], kind="stable")
    t = np.ascontiguousarray(rows[order, 13:16], dtype=np.float64)
    r = np.ascontiguousarray(rotations(rows[order]), dtype=np.float64).reshape(n, 9)
    cos_thr = np.cos(rotation)

    def close(i: np.ndarray, j: np.ndarray) -> np.ndarray:
        near = np.linalg.norm(t[j] - t[i], axis=1) < translation
        tr = np.einsum("nk,nk->n", r[i], r[j])  # trace(R_i R_j^T)
        return near & (np.clip((tr - 1) / 2, -1.0, 1.0) > cos_thr)  # angle < threshold <=> cos > cos(threshold)

    kept: list[tuple[object, np.ndarray]] = []  # KD-trees over the kept grasps, merged binary-counter style
    reach = translation * (1 + 1e-9) + 1e-12  # candidates by the trees; the exact test decides
    for s in range(0, n, block):
        idx = np.arange(s, min(s + block, n))
        alive = np.ones(len(idx), bool)
        bt = cKDTree(t[idx])
        for tree, tree_rows in kept:  # suppressed by a grasp kept in an earlier block
            pairs = tree.sparse_distance_matrix(bt, reach, output_type="ndarray")
            if len(pairs):
                alive[pairs["j"][close(tree_rows[pairs["i"]], idx[pairs["j"]])]] = False
        # within the block, in score order: each surviving grasp removes its later close ones
        pairs = bt.query_pairs(reach, output_type="ndarray")  # (m, 2), first < second
        pairs = pairs[alive[pairs[:, 0]] & alive[pairs[:, 1]]]
        pairs = pairs[close(idx[pairs[:, 0]], idx[pairs[:, 1]])]
        if len(pairs):
            pairs = pairs[np.argsort(pairs[:, 0], kind="stable")]
            src, start = np.unique(pairs[:, 0], return_index=True)
            for a, lo, hi in zip(src, start, np.append(start[1:], len(pairs)), strict=True):
                if alive[a]:
                    alive[pairs[lo:hi, 1]] = False
        new = idx[alive]
        while kept and len(kept[-1][1]) <= len(new):
            new = np.concatenate([kept.pop()[1], new])
        if len(new):
            kept.append((cKDTree(t[new]), new))
    out = np.sort(np.concatenate([k for _, k in kept])) if kept else np.zeros(0, np.int64)
    return order[out]


def table_points(lx: float, ly: float, thickness: float, grid: float) -> np.ndarray:
    """The reference's table grid: x in [-lx/2, lx/2], y in [-ly/2, ly/2], z in [-thickness, 0] (table frame)."""
    x = np.linspace(0, lx, int(lx / grid)) - lx / 2
    y = np.linspace(0, ly, int(ly / grid)) - ly / 2
    z = np.linspace(0, thickness, int(thickness / grid)) - thickness
    return np.stack(np.meshgrid(x, y, z, indexing="ij"), -1).reshape(-1, 3)


PART_PLUS_Y, PART_MINUS_Y, PART_PALM = 1, 2, 4
"""Bits of :func:`collision_and_empty`'s ``parts``: the finger on the grasp frame's +y side (the closing
axis of GraspNet rows), the one on its -y side, the palm."""


def collision_and_empty(rows: np.ndarray, scene: np.ndarray, proto: Protocol = Protocol(),
                        chunk: int = 64, parts: bool = False) -> tuple[np.ndarray, ...]:
    """The eval-time gripper check (graspnetAPI ``collision_detection``) of rows against scene points.

    Args:
        rows: (n, 17) grasps.
        scene: (m, 3) points (already cropped to the object's neighbourhood).
        proto: constants (height, depth_base, finger_width, empty_points).
        chunk: grasps per vectorised block.
        parts: also return which parts hold a point.

    Returns:
        collision (n,) bool (a point in a finger or the palm) and empty (n,) bool (fewer than
        ``empty_points`` points between the fingers); with ``parts``, also (n,) uint8 the bits
        :data:`PART_PLUS_Y`, :data:`PART_MINUS_Y` and :data:`PART_PALM` of the parts that hold a
        point (non-zero exactly where collision is true).
    """
    n = len(rows)
    coll = np.zeros(n, bool)
    empty = np.ones(n, bool)
    part = np.zeros(n, np.uint8)
    if n == 0:
        return (coll, empty, part) if parts else (coll, empty)
    h, db, fw = proto.height, proto.depth_base, proto.finger_width
    rot = rotations(rows)
    for s in range(0, n, chunk):
        r, t = rot[s:s + chunk], rows[s:s + chunk, 13:16]
        w, d = rows[s:s + chunk, 1:2], rows[s:s + chunk, 3:4]
        p = np.matmul(scene[None] - t[:, None], r)  # (g, m, 3) = R^T (p - t), the reference's arithmetic
        x, ay = p[..., 0], np.abs(p[..., 1])
        # the reference's masks, merged where negation is exact: -h/2 < z < h/2 is |z| < h/2, the left and
        # right fingers are w/2 < |y| < w/2 + fw, the space between them |y| <= w/2
        band = np.abs(p[..., 2]) < h / 2
        along = band & (x > -db) & (x < d)
        fingers = along & (ay > w / 2) & (ay < w / 2 + fw)
        palm = band & (x > -(db + fw)) & (x < -db) & (ay < w / 2 + fw)
        coll[s:s + chunk] = (fingers | palm).any(axis=1)
        empty[s:s + chunk] = (along & (ay <= w / 2)).sum(axis=1) < proto.empty_points
        if parts:
            plus = p[..., 1] > 0
            part[s:s + chunk] = ((fingers & plus).any(axis=1) * PART_PLUS_Y | (fingers & ~plus).any(axis=1) * PART_MINUS_Y
                                 | palm.any(axis=1) * PART_PALM)
    return (coll, empty, part) if parts else (coll, empty)


def _norm(v: np.ndarray) -> np.ndarray:
    """(n,) Euclidean norms of (n, 3) rows, bit for bit as ``np.linalg.norm`` of one 3-vector (a BLAS dot)."""
    return np.sqrt(_dot(v, v))


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) dot products of (n, 3) rows, bit for bit as ``a[i].dot(b[i])``."""
    return np.matmul(a[:, None, :], b[:, :, None])[:, 0, 0]


def dexnet_grasps(rows: np.ndarray, cam_from_object: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The object-frame closing line of each grasp, as graspnetAPI builds its dexnet grasps.

    The fingertip centre ``t + R [depth, 0, 0]`` is mapped by the inverse of the object pose
    (computed in the pose's own dtype: graspnetAPI's poses are float32), the closing axis is the
    second column of ``pose[:3, :3]^T R``, normalised.

    Args:
        rows: (n, 17) grasps, camera frame.
        cam_from_object: (4, 4) object pose (float32 as graspnetAPI parses it, or float64).

    Returns:
        centres (n, 3) and unit closing axes (n, 3), object frame, m.
    """
    r = rotations(rows)
    tip = np.zeros((len(rows), 3, 1))
    tip[:, 0, 0] = rows[:, 3]
    centre = np.matmul(r, tip)[:, :, 0] + rows[:, 13:16]
    homog = np.concatenate([centre, np.ones((len(rows), 1))], 1)
    centre = np.matmul(np.linalg.inv(cam_from_object), homog[:, :, None])[:, :3, 0]
    axis = np.matmul(cam_from_object[:3, :3].T, r)[:, :, 1]
    return centre, axis / _norm(axis)[:, None]


def min_friction(alpha1: np.ndarray, alpha2: np.ndarray, found: np.ndarray, frictions: tuple[float, ...]) -> np.ndarray:
    """(n,) the smallest mu in ``frictions`` at which both contact angles pass, -1 where none does.

    A contact passes at ``mu`` unless its angle (rad) exceeds ``atan(mu)`` (so a NaN angle, from
    an arccos argument rounded above 1, passes, as in dexnet's ``force_closure``). Rows without
    two contacts (``found`` false) fail. Force closure is monotone in mu, so this equals
    graspnetAPI's scan from 1.2 downwards.
    """
    mus = np.asarray(sorted(frictions))
    lim = np.arctan(mus)[None, :]
    ok = found[:, None] & ~(alpha1[:, None] > lim) & ~(alpha2[:, None] > lim)
    first = ok.argmax(axis=1)
    return np.where(ok.any(axis=1), mus[first], -1.0)


class ForceClosure:
    """Contact angles of grasps on one object mesh (two-contact antipodal test), by ray casting.

    For meshes without a signed-distance grid (our library objects). The closing line runs
    through the fingertip point ``t + depth * approach`` along the width axis; each jaw starts
    ``width / 2`` out and travels to the centre (as dexnet's ``create_line_of_action`` with no
    minimum width); its contact is the first surface hit, with that triangle's normal (sign
    ignored).

    Args:
        vertices: (V, 3) mesh in the object frame.  faces: (F, 3).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        import open3d as o3d

        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                                 o3d.core.Tensor(np.asarray(faces, np.uint32)))

    def contact_alphas(self, rows: np.ndarray, cam_from_object: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles (rad) between each contact normal and the line joining the contacts, (n,) each, and
        whether both contacts exist (n,), for camera-frame rows of an object posed ``cam_from_object``."""
        n = len(rows)
        centre, b = dexnet_grasps(rows, cam_from_object)
        w = rows[:, 1]
        g1, g2 = centre - (w / 2)[:, None] * b, centre + (w / 2)[:, None] * b
        rays = np.concatenate([np.concatenate([g1, b], 1), np.concatenate([g2, -b], 1)]).astype(np.float32)
        r = self.scene.cast_rays(self._o3d.core.Tensor(rays))
        t = r["t_hit"].numpy().astype(np.float64)
        nrm = r["primitive_normals"].numpy().astype(np.float64)
        ok = np.isfinite(t) & (t <= np.concatenate([w, w]) / 2)
        c = rays[:, :3].astype(np.float64) + np.where(ok, t, 0)[:, None] * rays[:, 3:].astype(np.float64)
        return _alphas(c[:n], c[n:], nrm[:n], nrm[n:], ok[:n] & ok[n:])


def _alphas(p1: np.ndarray, p2: np.ndarray, n1: np.ndarray, n2: np.ndarray, ok: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """dexnet's ``force_closure`` angles: arccos(|n . d| / |n| / |d|) at each contact (sign ignored)."""
    diff = p2 - p1
    length = _norm(diff)
    ok = ok & ~(p1 == p2).all(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        a1 = np.arccos(np.abs(_dot(n1, diff)) / _norm(n1) / length)
        a2 = np.arccos(np.abs(_dot(n2, -diff)) / _norm(n2) / length)
    return a1, a2, ok


# dexnet's trilinear corner order (Sdf3D min/max coordinate tables)
_CORNERS = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1]])


def _sphere_offsets(delta: float = 1.5) -> np.ndarray:
    """(27, 3) dexnet's ``surface_normal`` probe offsets (grid units), in its loop order."""
    out = []
    for dx in (-delta, 0.0, delta):
        for dy in (-delta, 0.0, delta):
            for dz in (-delta, 0.0, delta):
                d = np.array([dx, dy, dz])
                out.append(delta * d / np.sqrt(d.dot(d)) if (dx or dy or dz) else d)
    return np.array(out)


class SdfForceClosure:
    """dexnet's contact search and surface normals on a signed-distance grid, vectorised, bit for bit.

    What graspnetAPI does per grasp in Python (``ParallelJawPtGrasp3D.close_fingers``,
    ``find_contact``, ``Sdf3D.surface_normal``, ``PointGraspMetrics3D.force_closure``), here for all
    grasps at once and with the same floating-point operations: object -> grid coordinates through
    float32 (autolab_core's point clouds) then ``x / resolution - origin / resolution``; each jaw
    samples ``max(int(width / resolution), 3)`` points (``np.linspace``) from ``width / 2`` out to
    the centre; the first sample within ``resolution * sqrt(2) / 2`` of the surface whose quadratic
    zero crossing (``np.linalg.solve`` and ``np.roots`` of three samples) is accepted and whose
    successor is not closer is the contact; its normal is the smallest singular vector of the
    surface probes on a 1.5-cell sphere, sorted by signed distance, rounded to float32. Used when a
    GraspNet-1Billion model ships its ``textured.sdf``.

    Outside the grid dexnet takes the distance to a random subset of surface cells (drawn at load
    time); here the distance to the grid plus ten surface thresholds. Both are far from the
    surface, and with the padding of dexnet's SDFs no accepted contact depends on them.

    Args:
        data: (nx, ny, nz) signed distances, m.  origin: (3,) position of cell (0, 0, 0), m.
        resolution: cell size, m.
    """

    def __init__(self, data: np.ndarray, origin: np.ndarray, resolution: float) -> None:
        self.data = np.ascontiguousarray(data, np.float64)
        self.origin = np.asarray(origin, np.float64)
        self.res = float(resolution)
        self.thr = self.res * np.sqrt(2) / 2
        self.dims = np.array(self.data.shape)
        padded = np.zeros(self.dims + 1)
        padded[: self.dims[0], : self.dims[1], : self.dims[2]] = self.data
        self._padded = padded.reshape(-1)
        self._pad_dims = self.dims + 1
        self._corner_offsets = (_CORNERS[:, 0] * self._pad_dims[1] + _CORNERS[:, 1]) * self._pad_dims[2] + _CORNERS[:, 2]
        self.scale = 1.0 / self.res  # autolab_core's inverse similarity: x * (1 / res) + (-(1 / res) * origin)
        self.shift = -self.scale * self.origin
        self._bank: SdfBank | None = None

    @classmethod
    def from_file(cls, path: str) -> SdfForceClosure:
        """Read dexnet's text ``.sdf``: 'nx ny nz', origin, resolution, values with x fastest."""
        with open(path, "rb") as f:
            nx, ny, nz = (int(v) for v in f.readline().split())
            origin = np.array([float(v) for v in f.readline().split()])
            res = float(f.readline())
            body = f.read()
        vals = np.fromstring(body, dtype=np.float64, sep=" ")  # correctly rounded, as float() of each line
        if len(vals) < nx * ny * nz:
            from grasplab_core.errors import InputError

            raise InputError(f"{path}: {len(vals)} values, the header promises {nx} x {ny} x {nz}")
        return cls(vals[: nx * ny * nz].reshape(nz, ny, nx).transpose(2, 1, 0), origin, res)

    @property
    def bank(self) -> SdfBank:
        """This model alone as a :class:`SdfBank` (made once)."""
        if self._bank is None:
            self._bank = SdfBank([self])
        return self._bank

    def sdf(self, g: np.ndarray) -> np.ndarray:
        """Trilinear signed distance at grid coordinates (..., 3), as dexnet (see :meth:`SdfBank.sdf`)."""
        return self.bank.sdf(g.reshape(-1, 3), np.zeros(int(np.prod(g.shape[:-1])), np.int64)).reshape(g.shape[:-1])

    @staticmethod
    def _zero_crossing(x1, y1, x2, y2, x3, y3) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
        """dexnet's ``find_zero_crossing_quadratic`` (eps 1) for (m, 3) points and (m,) values."""
        m = len(x1)
        v = x2 - x1
        v = v / _norm(v)[:, None]
        j = np.argmax(v != 0, axis=1)
        r = np.arange(m)
        vj = np.where(v[r, j] != 0, v[r, j], 1.0)
        t2 = (x2 - x1)[r, j] / vj
        t3 = (x3 - x1)[r, j] / vj
        X = np.zeros((m, 3, 3))
        X[:, 0, 2] = 1.0
        X[:, 1] = np.stack([t2 ** 2, t2, np.ones(m)], 1)
        X[:, 2] = np.stack([t3 ** 2, t3, np.ones(m)], 1)
        y = np.stack([y1, y2, y3], 1)[..., None]
        # where LAPACK finds an exactly zero pivot the reference returns None; an equal t2 and t3 (float32
        # noise in the samples) need not be one: LAPACK then returns a huge, accepted fit, as there
        ok = np.ones(m, bool)
        try:
            w = np.linalg.solve(X, y)[..., 0]
        except np.linalg.LinAlgError:
            w = np.zeros((m, 3))
            for i in range(m):  # rare: find the singular ones one by one
                try:
                    w[i] = np.linalg.solve(X[i], y[i, :, 0])
                except np.linalg.LinAlgError:
                    ok[i] = False
        a = np.where(w[:, 0] != 0, w[:, 0], 1.0)
        # np.roots: eigenvalues of the companion matrix; a zero constant term gives [-b / a, 0]
        comp = np.zeros((m, 2, 2))
        comp[:, 0, 0], comp[:, 0, 1], comp[:, 1, 0] = -w[:, 1] / a, -w[:, 2] / a, 1.0
        roots = np.linalg.eigvals(comp).astype(complex)
        lin = w[:, 2] == 0
        roots[lin, 0], roots[lin, 1] = -w[lin, 1] / a[lin], 0.0
        t = np.full(m, np.nan)
        for k in range(2):  # the last real root in [0, 10]
            rk = roots[:, k]
            good = (rk.imag == 0) & (rk.real >= 0) & (rk.real <= 10)
            t = np.where(good, rk.real, t)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.isnan(t), -w[:, 1] / (2 * w[:, 0]), t)
        valid = ok & ~(np.abs(w[:, 0]) < 1e-10) & (t >= -1) & (t <= 1)
        return x1 + np.where(valid, t, 0.0)[:, None] * v, valid

    def contact_alphas(self, rows: np.ndarray, cam_from_object: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles (rad) between each contact normal and the line joining the contacts, (n,) each, and
        whether both contacts exist (n,), for camera-frame rows of an object posed ``cam_from_object``."""
        return self.bank.contact_alphas([rows], [cam_from_object], [0])


class SdfBank:
    """Several :class:`SdfForceClosure` models queried together: one set of numpy calls for all the
    grasps of a frame, whatever object each is on (every grid constant is gathered per point, so
    the arithmetic of each value is the one-model arithmetic, bit for bit).

    Args:
        models: the models; their padded grids are concatenated once.
    """

    def __init__(self, models: list[SdfForceClosure]) -> None:
        self.models = models
        sizes = np.array([len(m._padded) for m in models])
        self.base = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self.padded = np.concatenate([m._padded for m in models])
        self.scale = np.array([m.scale for m in models])
        self.shift = np.stack([m.shift for m in models])
        self.res = np.array([m.res for m in models])
        self.origin = np.stack([m.origin for m in models])
        self.thr = np.array([m.thr for m in models])
        self.dims = np.stack([m.dims for m in models])
        self.pad_dims = self.dims + 1
        self.corner_offsets = np.stack([m._corner_offsets for m in models])
        self.sphere = _sphere_offsets()

    def to_grid(self, p: np.ndarray, o: np.ndarray) -> np.ndarray:
        """Object -> grid coordinates (m, 3) of points of models ``o``, as dexnet's ``transform_pt_obj_to_grid``
        (through float32, then ``x * (1 / res) + (-(1 / res) * origin)``)."""
        return self.scale[o][:, None] * p.astype(np.float32).astype(np.float64) + self.shift[o]

    def to_object(self, g: np.ndarray, o: np.ndarray) -> np.ndarray:
        """Grid -> object coordinates as dexnet's ``transform_pt_grid_to_obj`` (through float32)."""
        return self.res[o][:, None] * g.astype(np.float32).astype(np.float64) + self.origin[o]

    def sdf(self, g: np.ndarray, o: np.ndarray) -> np.ndarray:
        """Trilinear signed distance at grid coordinates (m, 3) of models ``o``, dexnet's corner order and sums.

        Corners past the last cell read 0 (a zero layer padded on the upper sides), as dexnet
        reads 0 for an out-of-bounds corner; each weight is ``-|corner - c| + 1`` per axis,
        multiplied x, y, z.
        """
        dims = self.dims[o]
        oob = np.any(g < 0, axis=1) | np.any(g >= dims, axis=1)
        c = np.clip(g, 0, dims - 1)
        lo = np.floor(c)
        w_lo = -np.abs(lo - c) + 1  # (m, 3): the weight of the lower corner along each axis
        w_hi = -np.abs(lo + 1 - c) + 1
        li = lo.astype(np.int64)
        pd = self.pad_dims[o]
        base = self.base[o] + (li[:, 0] * pd[:, 1] + li[:, 1]) * pd[:, 2] + li[:, 2]
        off = self.corner_offsets[o]
        val = np.zeros(len(g))
        for k, corner in enumerate(_CORNERS):
            wx = w_hi[:, 0] if corner[0] else w_lo[:, 0]
            wy = w_hi[:, 1] if corner[1] else w_lo[:, 1]
            wz = w_hi[:, 2] if corner[2] else w_lo[:, 2]
            val = val + (wx * wy) * wz * self.padded[base + off[:, k]]
        far = 10 * self.thr[o] + self.res[o] * np.sqrt(((g - c) ** 2).sum(axis=1))
        return np.where(oob, far, val)

    def _contacts(self, start: np.ndarray, axis: np.ndarray, width: np.ndarray, o: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """First contacts (m, 3 grid coords) of jaws marching from ``start`` along ``axis`` for ``width / 2``."""
        m = len(start)
        n = np.maximum((self.scale[o] * width).astype(np.int64), 3)
        nmax = int(n.max())
        rows = np.arange(m)
        step = (width / 2) / (n - 1)  # np.linspace(0, width / 2, n)
        t = np.arange(nmax)[None, :] * step[:, None]
        t[rows, n - 1] = width / 2
        oo = np.repeat(o, nmax)
        g = self.to_grid((start[:, None] + t[..., None] * axis[:, None]).reshape(-1, 3), oo).reshape(m, nmax, 3)
        sd = self.sdf(g.reshape(-1, 3), oo).reshape(m, nmax)
        inside = np.arange(nmax)[None, :] < n[:, None]
        cand_r, cand_i = np.nonzero(inside & (np.abs(sd) < self.thr[o][:, None]))
        last = n[cand_r] - 1
        a = np.where(cand_i == 0, 0, np.where(cand_i == last, cand_i - 2, cand_i - 1))
        zc, ok = SdfForceClosure._zero_crossing(g[cand_r, a], sd[cand_r, a], g[cand_r, a + 1], sd[cand_r, a + 1],
                                                g[cand_r, a + 2], sd[cand_r, a + 2])
        nxt = np.minimum(cand_i + 1, nmax - 1)
        closer_next = (cand_i != last) & (np.abs(sd[cand_r, nxt]) < np.abs(sd[cand_r, cand_i]))
        take = np.flatnonzero(ok & ~closer_next)
        # the first accepted sample of each jaw (candidates come in row, then sample order)
        first = take[np.unique(cand_r[take], return_index=True)[1]]
        contact = np.zeros((m, 3))
        found = np.zeros(m, bool)
        contact[cand_r[first]] = zc[first]
        found[cand_r[first]] = True
        return contact, found

    def _normals(self, g: np.ndarray, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """dexnet's plane-fit normals (m, 3, float32-rounded) at grid points, and whether each is on the surface."""
        m = len(g)
        on = np.abs(self.sdf(g, o)) < self.thr[o]
        nb = g[:, None] + self.sphere[None]  # (m, 27, 3)
        val = self.sdf(nb.reshape(-1, 3), np.repeat(o, 27)).reshape(m, 27)
        keep = np.abs(val) < self.thr[o][:, None]
        nrm = np.zeros((m, 3))
        k_of = keep.sum(1)
        order = np.argsort(np.where(keep, val, np.inf), axis=1, kind="stable")  # kept probes sorted by distance
        for k in np.unique(k_of[on]):
            sel = np.flatnonzero(on & (k_of == k))
            pts = np.take_along_axis(nb[sel], order[sel, :k, None], axis=1)  # (s, k, 3)
            a = pts - pts.mean(axis=1, keepdims=True)
            u = np.linalg.svd(np.swapaxes(a, 1, 2))[0]
            nrm[sel] = u[:, :, 2]
        return nrm.astype(np.float32).astype(np.float64), on

    def contact_alphas(self, rows: list[np.ndarray], cam_from_object: list[np.ndarray], models: list[int]
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`SdfForceClosure.contact_alphas` of several objects' rows at once.

        Args:
            rows: per object, its (n_i, 17) camera-frame rows.
            cam_from_object: per object, its pose.
            models: per object, the index of its model in this bank.

        Returns:
            the two contact angles and whether both contacts exist, (sum n_i,) each, in the order
            of ``rows``.
        """
        parts = [dexnet_grasps(r, p) for r, p in zip(rows, cam_from_object, strict=True)]
        centre = np.concatenate([c for c, _ in parts])
        b = np.concatenate([a for _, a in parts])
        w = np.concatenate([r[:, 1] for r in rows])
        o = np.concatenate([np.full(len(r), k, np.int64) for r, k in zip(rows, models, strict=True)])
        n = len(w)
        g1, g2 = centre - (w / 2.0)[:, None] * b, centre + (w / 2.0)[:, None] * b
        oo = np.concatenate([o, o])
        c, found = self._contacts(np.concatenate([g1, g2]), np.concatenate([b, -b]), np.concatenate([w, w]), oo)
        p = self.to_object(c, oo)  # Contact3D.point
        nrm, on = self._normals(self.to_grid(p, oo), oo)
        ok = found & on
        return _alphas(p[:n], p[n:], nrm[:n], nrm[n:], ok[:n] & ok[n:])
