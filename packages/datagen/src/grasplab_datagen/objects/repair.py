"""Make a mesh one watertight connected piece, the way ACRONYM prepared ShapeNetSem (§3.3).

Most ``pybullet_data/random_urdfs`` objects are 4-6 convex bodies that *touch* (distance 0)
rather than overlap: a plain boolean union leaves them in pieces. We therefore dilate every
body by ``dilation`` (0.5 mm by default) before a manifold3d union, which welds touching
bodies and leaves bodies with a real gap apart; those objects are dropped with the gap as reason.

Bodies that are not closed are closed first (hole filling, then their convex hull if filling
fails); the count of such bodies is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

# 14 directions (faces and corners of a cube) used to dilate convex bodies.
_DIRS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    + [[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)],
    dtype=np.float64,
)
_DIRS /= np.linalg.norm(_DIRS, axis=1, keepdims=True)


class RepairError(Exception):
    """The mesh cannot be made one watertight piece; ``str(e)`` is the reason recorded."""


@dataclass(frozen=True)
class RepairReport:
    """What the repair did.

    Attributes:
        n_bodies: connected bodies in the input.
        n_closed_by_hull: open bodies replaced by their convex hull.
        welded: whether touching bodies were welded by dilation.
    """

    n_bodies: int
    n_closed_by_hull: int
    welded: bool


def _to_manifold(mesh: trimesh.Trimesh):  # noqa: ANN202 - manifold3d type
    import manifold3d as m3

    m = m3.Manifold(m3.Mesh(vert_properties=np.asarray(mesh.vertices, np.float32),
                            tri_verts=np.asarray(mesh.faces, np.uint32)))
    if m.status() != m3.Error.NoError:
        raise RepairError(f"manifold3d rejected a body ({m.status().name})")
    return m


def _from_manifold(m) -> trimesh.Trimesh:  # noqa: ANN001
    mm = m.to_mesh()
    return trimesh.Trimesh(np.asarray(mm.vert_properties[:, :3], np.float64), np.asarray(mm.tri_verts), process=False)


def repair_mesh(mesh: trimesh.Trimesh, dilation: float = 5e-4) -> tuple[trimesh.Trimesh, RepairReport]:
    """Return a single watertight piece made from ``mesh``.

    Args:
        mesh: input mesh in metres (any number of bodies, possibly open).
        dilation: outward offset applied to convex bodies before the union, m.

    Returns:
        (repaired mesh, report).

    Raises:
        RepairError: with the reason (empty, degenerate, bodies apart, union failed).
    """
    import manifold3d as m3

    if mesh.is_empty or len(mesh.faces) == 0:
        raise RepairError("mesh has no faces")
    mesh = mesh.copy()
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0 or not np.all(np.isfinite(mesh.vertices)):
        raise RepairError("mesh is degenerate (no non-degenerate faces or non-finite vertices)")
    if float(np.max(mesh.extents)) <= 0:
        raise RepairError("mesh has zero extent")
    bodies = mesh.split(only_watertight=False)
    bodies = [b for b in bodies if len(b.faces) >= 4] or [mesh]
    manifolds = []
    n_hulled = 0
    all_convex = True
    for b in bodies:
        if not b.is_watertight:
            trimesh.repair.fix_normals(b)
            trimesh.repair.fill_holes(b)
        if not b.is_watertight:
            try:
                b = b.convex_hull
            except Exception:  # qhull on flat pieces
                continue
            n_hulled += 1
        if not b.is_winding_consistent or b.volume < 0:
            b.invert()
        convex = bool(b.is_convex)
        all_convex &= convex
        if convex and dilation > 0 and len(bodies) > 1:
            pts = (b.vertices[:, None, :] + dilation * _DIRS[None]).reshape(-1, 3)
            manifolds.append(m3.Manifold.hull_points(pts))
        else:
            manifolds.append(_to_manifold(b))
    if not manifolds:
        raise RepairError("no closed body could be made from the mesh")
    union = manifolds[0] if len(manifolds) == 1 else m3.Manifold.batch_boolean(manifolds, m3.OpType.Add)
    pieces = union.decompose()
    if not pieces:
        raise RepairError("the union of its bodies is empty (degenerate or inside-out triangles); check the file")
    if len(pieces) != 1:
        vols = sorted((p.volume() for p in pieces), reverse=True)
        raise RepairError(
            f"{len(pieces)} separate pieces after welding touching bodies (gap > {dilation * 1e3:.1f} mm); "
            f"largest volumes {', '.join(f'{abs(v) * 1e6:.2f}' for v in vols[:3])} cm^3")
    out = _from_manifold(union)
    if not out.is_watertight or out.volume <= 0:
        raise RepairError("union is not watertight")
    return out, RepairReport(len(bodies), n_hulled, len(bodies) > 1 and all_convex)
