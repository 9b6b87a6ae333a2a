"""``datagen show-view``: depth, segmentation and the sampled points with their positive contacts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path


def plot_view(store_path: str | Path, view: int, out: str | Path) -> Path:
    """Write a PNG of view ``view``: depth, segmentation, and points projected with positives marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from grasplab_core.reader import ViewReader

    r = ViewReader(store_path, images=True)
    if not 0 <= view < len(r):
        raise InputError(f"{store_path}: view {view} out of range; it holds views 0..{len(r) - 1}")
    v = r[view]
    K = v["intrinsics"]
    pts, pg = v["points"], v["point_grasp"]
    u = K[0, 0] * pts[:, 0] / pts[:, 2] + K[0, 2]
    w = K[1, 1] * pts[:, 1] / pts[:, 2] + K[1, 2]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    d = np.where(v["depth"] > 0, v["depth"], np.nan)
    im = ax[0].imshow(d, cmap="viridis")
    fig.colorbar(im, ax=ax[0], fraction=0.035, label="depth (m)")
    ax[0].set_title(f"view {view} (scene {v['scene_index']}): depth")
    seg = v["segmentation"].astype(float)
    seg[seg < 0] = np.nan
    ax[1].imshow(seg, cmap="tab20", interpolation="nearest")
    ax[1].set_title(f"instances: {len(np.unique(v['segmentation'][v['segmentation'] > 0]))} objects + support")
    neg = pg < 0
    ax[2].scatter(u[neg], w[neg], s=0.2, c="0.6")
    ax[2].scatter(u[~neg], w[~neg], s=0.8, c="tab:green")
    g = v["grasps"]
    if len(g["contact_width"]):
        c = g["contacts"].reshape(-1, 3)
        cu = K[0, 0] * c[:, 0] / c[:, 2] + K[0, 2]
        cv = K[1, 1] * c[:, 1] / c[:, 2] + K[1, 2]
        lab = np.repeat(g["col_label"], 2)
        ax[2].scatter(cu[lab == 1], cv[lab == 1], s=2, c="tab:red", label="colliding grasp contacts")
    ax[2].set_xlim(0, v["depth"].shape[1])
    ax[2].set_ylim(v["depth"].shape[0], 0)
    ax[2].set_aspect("equal")
    ax[2].set_title(f"{len(pts)} points, {int((~neg).sum())} positive (green), {len(g['contact_width'])} grasps")
    if (g["col_label"] == 1).any():
        ax[2].legend(loc="lower right", fontsize=8)
    for a in ax:
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    out = Path(out)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    return out
