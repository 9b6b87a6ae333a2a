"""The torch Dataset over views stores (built from core's tiny store: no datagen)."""

from __future__ import annotations

import torch
from grasplab_core.reader import ViewReader
from grasplab_core.testing import make_tiny_store
from grasplab_models.data import ViewDataset, collate_views
from torch.utils.data import DataLoader


def test_dataset_items_match_the_store_and_resample_reproducibly(tmp_path):
    path = make_tiny_store(tmp_path / "v.zarr", "views", n=5, dims={"N": 32})
    ds = ViewDataset(path)
    r = ViewReader(path)
    for i in range(5):
        it = ds[i]
        assert torch.equal(it["points"], torch.from_numpy(r[i]["points"]))
        assert len(it["grasps"]["contact_width"]) == r.grasp_slice(i).stop - r.grasp_slice(i).start
        assert int(it["point_grasp"].max()) < len(it["grasps"]["contact_width"])
    sub = ViewDataset(path, points=50, seed=3)  # more points than stored: with replacement
    a, b = sub[2]["points"], sub[2]["points"]
    assert a.shape == (50, 3) and torch.equal(a, b)
    sub.set_epoch(1)
    assert not torch.equal(a, sub[2]["points"])


def test_dataloader_with_worker_processes_pads_grasps(tmp_path):
    path = make_tiny_store(tmp_path / "v.zarr", "views", n=6, seed=1)
    dl = DataLoader(ViewDataset(path), batch_size=3, num_workers=2, collate_fn=collate_views)
    batches = list(dl)
    assert len(batches) == 2
    b = batches[0]
    assert b["points"].shape == (3, 16, 3) and b["grasp_mask"].shape[0] == 3
    counts = b["grasp_mask"].sum(1)
    r = ViewReader(path)
    assert counts.tolist() == [r.grasp_slice(i).stop - r.grasp_slice(i).start for i in range(3)]
    assert sorted(torch.cat([x["view_index"] for x in batches]).tolist()) == list(range(6))


def _tabletop(seed=0):
    """A tilted table plane (camera frame) with a box of points standing 2-6 cm above it and a
    vertical side face below its top: (points, normal, offset, kind) with kind 0 top, 1 object, 2 side."""
    import numpy as np

    rng = np.random.default_rng(seed)
    n = np.array([0.0, -0.6, -0.8])  # towards the camera at the origin from a table 0.8 m away
    d = 0.8
    u = np.array([1.0, 0.0, 0.0])
    w = np.cross(n, u)
    o = -d * n  # the foot of the origin on the plane
    top = o + rng.uniform(-0.3, 0.3, (3000, 1)) * u + rng.uniform(-0.3, 0.3, (3000, 1)) * w
    obj = o + rng.uniform(-0.05, 0.05, (500, 1)) * u + rng.uniform(-0.05, 0.05, (500, 1)) * w \
        + rng.uniform(0.02, 0.06, (500, 1)) * n
    side = o + 0.3 * w + rng.uniform(-0.3, 0.3, (700, 1)) * u - rng.uniform(0.01, 0.3, (700, 1)) * n
    pts = np.concatenate([top, obj, side])
    return pts, n, d, np.repeat([0, 1, 2], [3000, 500, 700])


def test_support_plane_and_plane_frame_recover_a_tilted_table():
    import numpy as np
    from grasplab_models.data import plane_frame, support_plane

    pts, n, d, kind = _tabletop()
    nn, dd = support_plane(pts, seed=1)
    assert np.allclose(nn, n, atol=1e-6) and abs(dd - d) < 1e-6  # exact points: the refit is exact
    t, h = plane_frame(pts, seed=1)
    assert np.allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-9) and np.linalg.det(t[:3, :3]) > 0
    assert np.allclose(t[:3, :3][2], n, atol=1e-6)  # z = the table normal
    local = pts @ t[:3, :3].T + t[:3, 3]
    assert np.allclose(local[kind == 0, 2], 0, atol=1e-6) and np.allclose(local[:, 2], h, atol=1e-9)
    assert (local[kind == 1, 2] >= 0.02 - 1e-9).all() and (local[kind == 2, 2] < 0).all()
    assert np.allclose(local[kind == 1, :2].mean(0), 0, atol=1e-9)  # origin under the objects' mean


def test_select_points_caps_the_support_share_and_drops_the_sides():
    import numpy as np
    from grasplab_models.data import plane_frame, select_points

    pts, _, _, kind = _tabletop()
    _, h = plane_frame(pts)
    idx = select_points(h, 1000, np.random.default_rng(0), support_share=0.2, drop_below=True)
    assert len(idx) == 1000 and not (kind[idx] == 2).any()
    assert (kind[idx] == 0).sum() == 500 and len(np.unique(idx[kind[idx] == 1])) == 500  # all 500 object points
    idx = select_points(h, 400, np.random.default_rng(0), support_share=0.25)
    assert (kind[idx] == 0).sum() == 100 and len(np.unique(idx)) == 400  # the sides kept count as off-support
    assert (kind[idx] == 2).any()


def test_plane_frame_dataset_moves_points_poses_and_contacts_rigidly(tmp_path):
    import numpy as np
    from grasplab_models.data import plane_frame

    path = make_tiny_store(tmp_path / "v.zarr", "views", n=3, dims={"N": 64}, seed=2)
    r = ViewReader(path)
    ds = ViewDataset(path, points=32, frame="plane")
    for i in range(3):
        it, v = ds[i], r[i]
        t = it["in_from_cam"].double().numpy()
        assert np.allclose(t, plane_frame(v["points"], seed=i)[0], atol=1e-6)
        cam = (np.linalg.inv(t) @ np.c_[it["points"].double().numpy(), np.ones(32)].T).T[:, :3]
        d = np.linalg.norm(cam[:, None] - v["points"][None], axis=-1).min(1)
        assert d.max() < 1e-5  # every input point is a stored point, moved rigidly
        pose = np.linalg.inv(t) @ it["grasps"]["cam_from_grasp"].double().numpy()
        assert np.allclose(pose, v["grasps"]["cam_from_grasp"], atol=1e-5)
        c = it["grasps"]["contacts"].double().numpy() @ np.linalg.inv(t)[:3, :3].T + np.linalg.inv(t)[:3, 3]
        assert np.allclose(c, v["grasps"]["contacts"], atol=1e-5)
