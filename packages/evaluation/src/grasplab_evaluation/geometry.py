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


def grasp_nms(rows: np.ndarray, translation: float, rotation: float, block: int = 1024) -> np.ndarray:
    """Greedy NMS as ``grasp_nms.nms_grasp``: indices of the kept rows, best score first.

    A kept grasp removes every later (lower-scored) grasp with translation distance < ``translation``
    AND geodesic rotation angle < ``rotation``. The 180-degree twin about the approach (angle pi)
    survives, as in the reference.
    """
    n = len(rows)
    if n == 0:
        return np.zeros(0, np.int64)
    order = np.argsort(-rows[:, 0], kind="stable")
    t = rows[order, 13:16]
    r = rotations(rows[order])
    alive = np.ones(n, bool)
    cos_thr = np.cos(rotation)
    for i in range(n):
        if not alive[i]:
            continue
        j = np.arange(i + 1, n)
        j = j[alive[i + 1:]]
        if not len(j):
            break
        near = np.linalg.norm(t[j] - t[i], axis=1) < translation
        if near.any():
            jj = j[near]
            tr = np.einsum("ab,nab->n", r[i], r[jj])  # trace(R_i R_j^T)
            cos = np.clip((tr - 1) / 2, -1.0, 1.0)
            alive[jj[cos > cos_thr]] = False  # angle < threshold  <=>  cos(angle) > cos(threshold)
    return order[alive]


def table_points(lx: float, ly: float, thickness: float, grid: float) -> np.ndarray:
    """The reference's table grid: x in [-lx/2, lx/2], y in [-ly/2, ly/2], z in [-thickness, 0] (table frame)."""
    x = np.linspace(0, lx, int(lx / grid)) - lx / 2
    y = np.linspace(0, ly, int(ly / grid)) - ly / 2
    z = np.linspace(0, thickness, int(thickness / grid)) - thickness
    return np.stack(np.meshgrid(x, y, z, indexing="ij"), -1).reshape(-1, 3)


def collision_and_empty(rows: np.ndarray, scene: np.ndarray, proto: Protocol = Protocol(),
                        chunk: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """The eval-time gripper check (graspnetAPI ``collision_detection``) of rows against scene points.

    Args:
        rows: (n, 17) grasps.
        scene: (m, 3) points (already cropped to the object's neighbourhood).
        proto: constants (height, depth_base, finger_width, empty_points).
        chunk: grasps per vectorised block.

    Returns:
        collision (n,) bool (a point in a finger or the palm) and empty (n,) bool (fewer than
        ``empty_points`` points between the fingers).
    """
    n = len(rows)
    coll = np.zeros(n, bool)
    empty = np.ones(n, bool)
    if n == 0:
        return coll, empty
    h, db, fw = proto.height, proto.depth_base, proto.finger_width
    rot = rotations(rows)
    for s in range(0, n, chunk):
        r, t = rot[s:s + chunk], rows[s:s + chunk, 13:16]
        w, d = rows[s:s + chunk, 1:2], rows[s:s + chunk, 3:4]
        p = np.einsum("mj,gjk->gmk", scene, r) - np.einsum("gj,gjk->gk", t, r)[:, None]  # (g, m, 3) = R^T (p - t)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        m1 = np.abs(z) < h / 2
        m2 = (x > -db) & (x < d)
        m3, m4 = y > -(w / 2 + fw), y < -w / 2
        m5, m6 = y < w / 2 + fw, y > w / 2
        m7 = (x > -(db + fw)) & (x < -db)
        left = m1 & m2 & m3 & m4
        right = m1 & m2 & m5 & m6
        bottom = m1 & m3 & m5 & m7
        inner = m1 & m2 & (y >= -w / 2) & (y <= w / 2)
        coll[s:s + chunk] = (left | right | bottom).any(axis=1)
        empty[s:s + chunk] = inner.sum(axis=1) < proto.empty_points
    return coll, empty


class ForceClosure:
    """Minimum friction coefficient of grasps on one object mesh (two-contact antipodal test).

    The closing line runs through the fingertip point ``t + depth * approach`` along the width
    axis; each jaw starts ``width / 2`` out and travels to the centre (half the width, as dexnet's
    ``create_line_of_action`` with no minimum width); its contact is the first surface hit, with
    that triangle's normal (sign ignored). Force closure at
    ``mu`` holds iff both contact normals make an angle <= atan(mu) with the line joining the
    contacts.

    Args:
        vertices: (V, 3) mesh in the object frame.  faces: (F, 3).
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        import open3d as o3d

        self._o3d = o3d
        self.scene = o3d.t.geometry.RaycastingScene()
        self.scene.add_triangles(o3d.core.Tensor(np.asarray(vertices, np.float32)),
                                 o3d.core.Tensor(np.asarray(faces, np.uint32)))

    def contact_angles(self, rows_obj: np.ndarray) -> np.ndarray:
        """(n,) the larger contact angle (rad) of grasps given in the object frame; inf without two contacts."""
        n = len(rows_obj)
        if n == 0:
            return np.zeros(0)
        rot = rotations(rows_obj)
        a, b = rot[:, :, 0], rot[:, :, 1]
        w = rows_obj[:, 1]
        centre = rows_obj[:, 13:16] + rows_obj[:, 3:4] * a
        g1, g2 = centre + (w / 2)[:, None] * b, centre - (w / 2)[:, None] * b
        rays = np.concatenate([np.concatenate([g1, -b], 1), np.concatenate([g2, b], 1)]).astype(np.float32)
        r = self.scene.cast_rays(self._o3d.core.Tensor(rays))
        t = r["t_hit"].numpy().astype(np.float64)
        nrm = r["primitive_normals"].numpy().astype(np.float64)
        ok = np.isfinite(t) & (t <= np.concatenate([w, w]) / 2)
        c = rays[:, :3].astype(np.float64) + np.where(ok, t, 0)[:, None] * rays[:, 3:].astype(np.float64)
        c1, c2, n1, n2 = c[:n], c[n:], nrm[:n], nrm[n:]
        line = c2 - c1
        length = np.linalg.norm(line, axis=1)
        valid = ok[:n] & ok[n:] & (length > 1e-9)
        u = line / np.maximum(length, 1e-12)[:, None]
        cos1 = np.abs(np.einsum("ij,ij->i", n1, u)) / np.maximum(np.linalg.norm(n1, axis=1), 1e-12)
        cos2 = np.abs(np.einsum("ij,ij->i", n2, u)) / np.maximum(np.linalg.norm(n2, axis=1), 1e-12)
        ang = np.arccos(np.clip(np.minimum(cos1, cos2), 0.0, 1.0))
        return np.where(valid, ang, np.inf)


def min_friction(angles: np.ndarray, frictions: tuple[float, ...]) -> np.ndarray:
    """(n,) the smallest mu in ``frictions`` with atan(mu) >= angle, or -1 where none is."""
    mus = np.asarray(sorted(frictions))
    ok = np.arctan(mus)[None, :] >= angles[:, None] - 1e-12
    first = ok.argmax(axis=1)
    return np.where(ok.any(axis=1), mus[first], -1.0)


class SdfForceClosure:
    """dexnet's contact search and surface normals on a signed-distance grid, vectorised.

    What graspnetAPI does per grasp in Python (``ParallelJawPtGrasp3D.close_fingers``,
    ``find_contact``, ``Sdf3D.surface_normal``), here for all grasps at once: each jaw samples its
    line of action (``max(int(width / resolution), 3)`` points from ``width / 2`` out to the
    centre), takes the first sample within ``resolution * sqrt(2) / 2`` of the surface whose
    successor is not closer, refines it by the quadratic zero crossing of three samples, and
    fits a plane (SVD) to the surface samples on a sphere of 1.5 cells around the contact for
    the normal. Used when a GraspNet-1Billion model ships its ``textured.sdf``.

    Args:
        data: (nx, ny, nz) signed distances, m.  origin: (3,) position of cell (0, 0, 0), m.
        resolution: cell size, m.
    """

    def __init__(self, data: np.ndarray, origin: np.ndarray, resolution: float) -> None:
        self.data = np.asarray(data, np.float64)
        self.origin = np.asarray(origin, np.float64)
        self.res = float(resolution)
        self.thr = self.res * np.sqrt(2) / 2
        self.dims = np.array(self.data.shape)
        d = np.array([[x, y, z] for x in (-1.5, 0, 1.5) for y in (-1.5, 0, 1.5) for z in (-1.5, 0, 1.5)])
        nrm = np.linalg.norm(d, axis=1, keepdims=True)
        self.sphere = np.where(nrm > 0, 1.5 * d / np.maximum(nrm, 1e-12), 0.0)  # (27, 3) grid units

    @classmethod
    def from_file(cls, path: str) -> SdfForceClosure:
        """Read dexnet's text ``.sdf``: 'nx ny nz', origin, resolution, values with x fastest."""
        with open(path) as f:
            nx, ny, nz = (int(v) for v in f.readline().split())
            origin = np.array([float(v) for v in f.readline().split()])
            res = float(f.readline())
            vals = np.loadtxt(f, dtype=np.float64, max_rows=nx * ny * nz)
        return cls(vals.reshape(nz, ny, nx).transpose(2, 1, 0), origin, res)

    def sdf(self, g: np.ndarray) -> np.ndarray:
        """Trilinear signed distance at grid coordinates (..., 3); outside the grid: far from the surface."""
        shape = g.shape[:-1]
        g = g.reshape(-1, 3)
        out_of_bounds = np.any(g < 0, axis=1) | np.any(g >= self.dims, axis=1)
        c = np.clip(g, 0, self.dims - 1)
        lo = np.floor(c).astype(np.int64)
        val = np.zeros(len(g))
        for corner in np.ndindex(2, 2, 2):
            p = lo + np.array(corner)
            inside = np.all(p < self.dims, axis=1)
            pc = np.minimum(p, self.dims - 1)
            v = np.where(inside, self.data[pc[:, 0], pc[:, 1], pc[:, 2]], 0.0)
            w = np.prod(1 - np.abs(p - c), axis=1)
            val += w * v
        val = np.where(out_of_bounds, 10 * self.thr + self.res * np.linalg.norm(g - c, axis=1), val)
        return val.reshape(shape)

    def _zero_crossing(self, x1, y1, x2, y2, x3, y3) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
        """dexnet's ``find_zero_crossing_quadratic`` for (m, 3) points and (m,) values."""
        v = x2 - x1
        v = v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300)
        # as dexnet: parameters from the first non-zero component (not a projection), so that the
        # float32 noise of the sample coordinates bends the fit exactly as it does there
        j = np.argmax(v != 0, axis=1)
        r = np.arange(len(v))
        vj = np.where(v[r, j] != 0, v[r, j], 1.0)
        t2 = (x2 - x1)[r, j] / vj
        t3 = (x3 - x1)[r, j] / vj
        X = np.stack([np.stack([np.zeros_like(t2), np.zeros_like(t2), np.ones_like(t2)], 1),
                      np.stack([t2 ** 2, t2, np.ones_like(t2)], 1), np.stack([t3 ** 2, t3, np.ones_like(t3)], 1)], 1)
        ok = np.abs(np.linalg.det(X)) > 1e-300
        w = np.zeros((len(x1), 3))
        w[ok] = np.linalg.solve(X[ok], np.stack([y1, y2, y3], 1)[ok][..., None])[..., 0]
        t_zc = np.full(len(x1), np.nan)
        quad = np.abs(w[:, 0]) >= 1e-10
        # np.roots = eigenvalues of the companion matrix; keep the last real root in [0, 10]
        comp = np.zeros((len(x1), 2, 2))
        comp[:, 0, 0] = -w[:, 1] / np.where(quad, w[:, 0], 1.0)
        comp[:, 0, 1] = -w[:, 2] / np.where(quad, w[:, 0], 1.0)
        comp[:, 1, 0] = 1.0
        roots = np.linalg.eigvals(comp)
        for j in range(2):
            r = roots[:, j]
            good = (np.imag(r) == 0) & (np.real(r) >= 0) & (np.real(r) <= 10)
            t_zc = np.where(good, np.real(r), t_zc)
        vertex = -w[:, 1] / (2 * np.where(quad, w[:, 0], 1.0))
        t_zc = np.where(np.isnan(t_zc), vertex, t_zc)
        valid = ok & quad & (t_zc >= -1) & (t_zc <= 1)
        return x1 + np.where(valid, t_zc, 0.0)[:, None] * v, valid

    def _contacts(self, start: np.ndarray, axis: np.ndarray, width: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First contacts (m, 3 grid coords) of jaws marching from ``start`` along ``axis`` for ``width / 2``."""
        m = len(start)
        n = np.maximum((width / self.res).astype(np.int64), 3)
        nmax = int(n.max()) if m else 3
        s = np.arange(nmax)[None, :] / np.maximum(n - 1, 1)[:, None]  # (m, nmax) fraction of the travel
        pts = start[:, None] + (s * (width / 2)[:, None])[..., None] * axis[:, None]
        g = self._to_grid(pts)
        sd = self.sdf(g)
        valid_i = np.arange(nmax)[None, :] < n[:, None]
        last = n - 1
        contact = np.zeros((m, 3))
        found = np.zeros(m, bool)
        on = valid_i & (np.abs(sd) < self.thr)
        rows = np.arange(m)
        for i in range(nmax):  # vectorised over grasps; marches at most nmax steps
            cand = on[:, i] & ~found
            if not cand.any():
                continue
            idx = rows[cand]
            li = last[idx]
            first = i == 0
            at_end = i == li
            a = np.where(first, 0, np.where(at_end, np.maximum(li - 2, 0), i - 1))
            b, c = a + 1, np.minimum(a + 2, nmax - 1)
            zc, ok = self._zero_crossing(g[idx, a], sd[idx, a], g[idx, b], sd[idx, b], g[idx, c], sd[idx, c])
            nxt = np.minimum(i + 1, nmax - 1)
            closer_next = (~at_end) & (np.abs(sd[idx, nxt]) < np.abs(sd[idx, i]))
            take = ok & ~closer_next
            contact[idx[take]] = zc[take]
            found[idx[take]] = True
        return contact, found

    def _to_grid(self, p: np.ndarray) -> np.ndarray:
        """Object -> grid coordinates, through float32 as autolab_core's PointCloud stores them.

        The rounding matters: on an exactly planar field three samples are collinear and dexnet's
        quadratic fit rejects them, unless float32 noise bends them (as it does in the reference).
        """
        g = (p.astype(np.float32).astype(np.float64) - self.origin) / self.res
        return g.astype(np.float32).astype(np.float64)

    def _normals(self, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Plane-fit normals (m, 3) at grid points, and whether the point is on the surface."""
        on = np.abs(self.sdf(g)) < self.thr
        nb = g[:, None] + self.sphere[None]  # (m, 27, 3)
        keep = np.abs(self.sdf(nb)) < self.thr
        cnt = np.maximum(keep.sum(1), 1)
        mean = (nb * keep[..., None]).sum(1) / cnt[:, None]
        a = (nb - mean[:, None]) * keep[..., None]
        cov = np.einsum("mki,mkj->mij", a, a)
        _, vec = np.linalg.eigh(cov)
        return vec[:, :, 0], on

    def contact_angles(self, rows_obj: np.ndarray) -> np.ndarray:
        """(n,) the larger contact angle of grasps (object frame rows); inf without two contacts."""
        n = len(rows_obj)
        if n == 0:
            return np.zeros(0)
        rot = rows_obj[:, 4:13].reshape(-1, 3, 3)
        a, b = rot[:, :, 0], rot[:, :, 1]
        w = rows_obj[:, 1]
        centre = rows_obj[:, 13:16] + rows_obj[:, 3:4] * a
        g1, g2 = centre - (w / 2)[:, None] * b, centre + (w / 2)[:, None] * b
        c, found = self._contacts(np.concatenate([g1, g2]), np.concatenate([b, -b]), np.concatenate([w, w]))
        p = (self.origin + self.res * c).astype(np.float32).astype(np.float64)  # Contact3D.point
        nrm, on = self._normals(self._to_grid(p))
        ok = found & on
        p1, p2, n1, n2 = p[:n], p[n:], nrm[:n], nrm[n:]
        diff = p2 - p1
        length = np.linalg.norm(diff, axis=1)
        valid = ok[:n] & ok[n:] & (length > 0)
        u = diff / np.maximum(length, 1e-300)[:, None]
        cos1 = np.abs(np.einsum("ij,ij->i", n1, u)) / np.maximum(np.linalg.norm(n1, axis=1), 1e-300)
        cos2 = np.abs(np.einsum("ij,ij->i", n2, u)) / np.maximum(np.linalg.norm(n2, axis=1), 1e-300)
        ang = np.arccos(np.clip(np.minimum(cos1, cos2), -1.0, 1.0))
        return np.where(valid, ang, np.inf)
