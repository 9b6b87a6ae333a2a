"""Pictures of object grasps (matplotlib, off-screen)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.gripper import MAX_OPENING


def gripper_lines(obj_from_grasp: np.ndarray, width: float = MAX_OPENING) -> np.ndarray:
    """ACRONYM's gripper marker as 4 segments per grasp: (n, 4, 2, 3) in the object frame."""
    from grasplab_core.grasps import transform_points

    o = width / 2
    seg = np.array([
        [[o, 0, 0.066], [o, 0, 0.112]], [[-o, 0, 0.066], [-o, 0, 0.112]],
        [[0, 0, 0], [0, 0, 0.066]], [[-o, 0, 0.066], [o, 0, 0.066]],
    ])
    pts = transform_points(obj_from_grasp, seg.reshape(-1, 3)[None].repeat(len(obj_from_grasp), 0))
    return pts.reshape(len(obj_from_grasp), 4, 2, 3)


def plot_object_grasps(grasps_dir: str | Path, name: str, out: str | Path, max_grasps: int = 60,
                       seed: int = 0) -> Path:
    """Write a PNG of object ``name`` (surface samples) with up to ``max_grasps`` grasps by label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import trimesh

    from grasplab_datagen.grasps.acronym_h5 import read_grasps

    grasps_dir = Path(grasps_dir)
    f = grasps_dir / f"{name}.h5"
    if not f.exists():
        have = sorted(p.stem for p in grasps_dir.glob("*.h5"))[:10]
        raise InputError(f"{f} not found; objects here include {have}")
    g = read_grasps(f)
    cfg = (grasps_dir / "config.json")
    import json

    lib = Path(json.loads(cfg.read_text())["library"]) if cfg.exists() else grasps_dir
    mesh = trimesh.load(lib / g.object_file, force="mesh")
    rng = np.random.default_rng(seed)
    pts = mesh.sample(3000, seed=seed) if hasattr(mesh, "sample") else mesh.vertices
    idx = rng.permutation(len(g.success))[:max_grasps]
    lines = gripper_lines(g.transforms[idx])
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(*pts.T, s=1, c="0.4")
    for i, segs in zip(idx, lines, strict=True):
        for a, b in segs:
            ax.plot(*np.stack([a, b]).T, c="tab:green" if g.success[i] else "tab:red", lw=0.8)
    rate = g.success.mean() if len(g.success) else 0.0
    ax.set_title(f"{name}: {len(g.success)} grasps, success {rate:.0%} (green) ")
    span = np.ptp(np.concatenate([pts, lines.reshape(-1, 3)]), axis=0).max() / 2
    c = pts.mean(axis=0)
    ax.set_xlim(c[0] - span, c[0] + span)
    ax.set_ylim(c[1] - span, c[1] + span)
    ax.set_zlim(c[2] - span, c[2] + span)
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
