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
        assert len(it["grasps"]["width"]) == r.grasp_slice(i).stop - r.grasp_slice(i).start
        assert int(it["point_grasp"].max()) < len(it["grasps"]["width"])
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
