"""``datagen show-scene``: a picture of one scene with its grasps by label (matplotlib, off-screen)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path
from grasplab_core.grasps import transform_points

COLOURS = {0: "tab:green", 1: "tab:red", 2: "tab:orange", -1: "tab:green"}
LEGEND = {0: "valid", 1: "colliding in clutter", 2: "perturbed into collision", -1: "collision-free"}


def _decimated(v: np.ndarray, f: np.ndarray, faces: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadric decimation to about ``faces`` triangles (Open3D) for drawing."""
    if len(f) <= faces:
        return v, f
    import open3d as o3d

    m = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f))
    m = m.simplify_quadric_decimation(target_number_of_triangles=faces)
    return np.asarray(m.vertices), np.asarray(m.triangles)


def plot_scene(store_path: str | Path, scene: int, out: str | Path, max_grasps: int = 150, seed: int = 0,
               crv: bool = False) -> Path:
    """Write a PNG of scene ``scene``: support top, objects, up to ``max_grasps`` grasp markers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from grasplab_core.scenes import SceneReader
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    from grasplab_datagen.grasps.plot import gripper_lines

    reader = SceneReader(store_path)  # the library found and checked as every package finds it
    st = reader.store
    n = st.n("scenes")
    if not 0 <= scene < n:
        raise InputError(f"{store_path}: scene {scene} out of range; it holds scenes 0..{n - 1}")
    objects = reader.scene(scene).objects
    names = [o.name for o in objects]
    gs = st.child_slice("scenes", "grasp_ends", scene)
    g = st["grasps"]
    kind = np.asarray(g["col_kind"][gs])
    pose = np.asarray(g["world_from_grasp"][gs], np.float64)
    ext = np.asarray(st["scenes"]["support_extents"][scene])
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    hx, hy = ext[0] / 2, ext[1] / 2
    ax.add_collection3d(Poly3DCollection([[(-hx, -hy, 0), (hx, -hy, 0), (hx, hy, 0), (-hx, hy, 0)]],
                                         facecolor="0.85", edgecolor="0.5", alpha=0.6))
    cmap = plt.get_cmap("tab20")
    for j, o in enumerate(objects):
        p = o.world_from_object
        if crv:  # per-face colour = mean of its vertices' curvature colours (grey where flat)
            from grasplab_datagen.curvature.scene import mesh_curvature

            v, f, _, c = mesh_curvature(str(o.mesh))
            fc = c[f].mean(axis=1)
            a = np.clip(fc.max(axis=1, keepdims=True) * 2, 0, 1)  # strength of the curvature colour
            col = fc / np.maximum(fc.max(axis=1, keepdims=True), 1e-9)
            fc = np.clip((1 - a) * 0.6 + a * col, 0, 1)  # grey where flat, pure red / green where curved
            ax.add_collection3d(Poly3DCollection(transform_points(p, v)[f], facecolors=fc, edgecolor="none"))
            continue
        v, f = _decimated(*reader.mesh(o.name), 1500)
        tri = transform_points(p, v)[f]
        ax.add_collection3d(Poly3DCollection(tri, facecolor=cmap(j % 20), edgecolor="none", alpha=0.9))
    rng = np.random.default_rng(seed)
    if crv:
        max_grasps = 0  # the curvature picture shows the surfaces only
    idx = np.sort(rng.permutation(len(pose))[:max_grasps])
    lines = gripper_lines(pose[idx])
    for k in np.unique(kind[idx]):
        sel = kind[idx] == k
        ax.add_collection3d(Line3DCollection(lines[sel].reshape(-1, 2, 3), colors=COLOURS[int(k)], linewidths=0.7,
                                             label=f"{LEGEND[int(k)]} ({int((kind == k).sum())})"))
    span = max(hx, hy)
    top = max(0.15, float(lines[..., 2].max()) if len(lines) else 0.15)
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_zlim(-0.02, top)
    ax.set_box_aspect((1, 1, (top + 0.02) / (2 * span)))
    ax.view_init(elev=35, azim=-60)
    ax.set_title(f"scene {scene}: {len(names)} objects, {len(pose)} grasps ({st.header.get('variant')}); "
                 f"{len(idx)} drawn", fontsize=9)
    if len(idx):
        ax.legend(loc="upper left", fontsize=8)
    out = Path(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return out
