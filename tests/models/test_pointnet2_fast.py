"""The compiled PointNet++ ops and the folded inference path give the previous implementation's outputs.

The previous pure-PyTorch ops are kept here as reference functions (verbatim semantics of the
implementation they replaced): FPS must choose the same indices; the ball query must equal the
exact ``d2 < r^2`` test and may differ from the old ``cdist``-based one only at points whose
distance lies within float rounding of the sphere; the folded inference path (BN folded, first
layer per point, bias and ReLU after the max-pool) must match the training path in eval mode to
float tolerance, with the same centres chosen.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from grasplab_models.contact.net import PRESETS, ContactGraspNet
from grasplab_models.ops.pointnet2 import (
    _ball_query_tensor_ops,
    _fps_tensor_ops,
    ball_query_multi,
    farthest_point_sample,
)


def _old_fps(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """The replaced FPS (tensor ops on (3, B, N) rows), kept as the reference."""
    b, n, _ = xyz.shape
    idx = torch.zeros(b, npoint, dtype=torch.long)
    dist = torch.full((b, n), float("inf"), dtype=xyz.dtype)
    far = torch.zeros(b, dtype=torch.long)
    ar = torch.arange(b)
    rows = xyz.permute(2, 0, 1).contiguous()
    for i in range(npoint):
        idx[:, i] = far
        c = xyz[ar, far]
        d = (rows[0] - c[:, 0:1]) ** 2
        d += (rows[1] - c[:, 1:2]) ** 2
        d += (rows[2] - c[:, 2:3]) ** 2
        torch.minimum(dist, d, out=dist)
        far = dist.argmax(-1)
    return idx


def _old_ball_query(radius: float, nsample: int, xyz: torch.Tensor, new_xyz: torch.Tensor) -> torch.Tensor:
    """The replaced ball query (cdist + topk of candidate indices), kept as the reference."""
    n = xyz.shape[1]
    d2 = torch.cdist(new_xyz, xyz) ** 2
    cand = torch.where(d2 < radius ** 2, torch.arange(n), n)
    first = torch.topk(cand, min(nsample, n), dim=-1, largest=False, sorted=True).values
    pad = torch.where(first[..., :1] < n, first[..., :1], torch.zeros_like(first[..., :1]))
    return torch.where(first < n, first, pad)


def _exact_ball_query(radius: float, nsample: int, xyz: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(S, nsample) by definition: ``(dx^2 + dy^2) + dz^2 < r^2`` in the input dtype, first in index order."""
    d = xyz[None] - centres[:, None]
    d2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
    r2 = xyz.dtype.type(radius * radius)
    out = np.zeros((len(centres), nsample), np.int64)
    for i, row in enumerate(d2 < r2):
        hit = np.flatnonzero(row)[:nsample]
        out[i] = np.concatenate([hit, np.full(nsample - len(hit), hit[0] if len(hit) else 0)])
    return out


def _surface_cloud(rng: np.random.Generator, n: int, dtype=np.float32) -> np.ndarray:
    """A view-like cloud: points on a few planes and a sphere (dense neighbourhoods, many ties in x/y)."""
    k = n // 3
    plane = np.c_[rng.uniform(-0.3, 0.3, (k, 2)), np.zeros(k)]
    wall = np.c_[rng.uniform(-0.3, 0.3, k), np.full(k, 0.3), rng.uniform(0, 0.3, k)]
    s = rng.normal(size=(n - 2 * k, 3))
    sphere = 0.05 * s / np.linalg.norm(s, axis=1, keepdims=True) + [0.05, 0.0, 0.05]
    return rng.permutation(np.concatenate([plane, wall, sphere])).astype(dtype)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_fps_kernel_chooses_the_previous_implementation_s_indices(rng, dtype):
    x = torch.from_numpy(np.stack([_surface_cloud(rng, 3000, dtype), rng.normal(size=(3000, 3)).astype(dtype)]))
    got = farthest_point_sample(x, 400)
    assert torch.equal(got, _old_fps(x, 400))
    assert torch.equal(_fps_tensor_ops(x, 400), got)
    assert farthest_point_sample(x[:, :5], 9).shape == (2, 5)  # npoint capped at N, as before


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_fused_ball_query_equals_the_exact_test_for_every_radius(rng, dtype):
    x = np.stack([_surface_cloud(rng, 2500, dtype), _surface_cloud(rng, 2500, dtype)])
    c = np.concatenate([x[:, :60], np.full((2, 1, 3), 9.0, dtype)], 1)  # the last centre is far from all
    radii, ns = [0.08, 0.02, 0.04], [128, 16, 64]  # any order of radii
    got = ball_query_multi(radii, ns, torch.from_numpy(x), torch.from_numpy(c))
    for r, k, g in zip(radii, ns, got, strict=True):
        for b in range(2):
            assert g[b].numpy().tolist() == _exact_ball_query(r, k, x[b], c[b]).tolist()
        assert torch.equal(_ball_query_tensor_ops(r, k, torch.from_numpy(x), torch.from_numpy(c)), g)
    assert got[0][:, -1].eq(0).all()  # an empty ball is padded with index 0


def test_fused_ball_query_differs_from_the_old_op_only_on_the_sphere(rng):
    x = torch.from_numpy(_surface_cloud(rng, 4000))[None]
    c = x[:, farthest_point_sample(x, 300)[0]]
    for r, k, g in zip([0.02, 0.04, 0.08], [32, 64, 128],
                       ball_query_multi([0.02, 0.04, 0.08], [32, 64, 128], x, c), strict=True):
        old = _old_ball_query(r, k, x, c)
        rows = torch.nonzero((old != g).any(-1)[0]).flatten().tolist()
        assert len(rows) <= 3  # a handful of centres at most
        for i in rows:  # each differing centre has a point the old op judged within float rounding of r
            d2 = [float(((x[0, j].double() - c[0, i].double()) ** 2).sum())
                  for j in set(old[0, i].tolist()) ^ set(g[0, i].tolist())]
            assert min(abs(d - r * r) for d in d2) < 1e-6 * r * r


def _randomised(model: torch.nn.Module, seed: int) -> torch.nn.Module:
    """BN with non-trivial running statistics and affine terms, so folding them is exercised."""
    g = torch.Generator().manual_seed(seed)
    for m in model.modules():
        if isinstance(m, torch.nn.modules.batchnorm._BatchNorm):
            m.running_mean.copy_(torch.rand(m.num_features, generator=g) - 0.5)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.bias.data.copy_(torch.rand(m.num_features, generator=g) * 0.4 - 0.2)
    return model.eval()


@pytest.mark.parametrize("features", [0, 2])
def test_folded_inference_matches_the_training_path_in_eval_mode(rng, features):
    cfg = replace(PRESETS["cpu-small"], points=1500, npoints=(256, 64, 16), features=features)
    torch.manual_seed(0)
    model = _randomised(ContactGraspNet(cfg), 1)
    x = torch.from_numpy(_surface_cloud(rng, 1500) - [0.0, 0.0, 0.1]).float()[None].expand(2, -1, -1).contiguous()
    f = torch.from_numpy(rng.normal(size=(2, 1500, features)).astype(np.float32)) if features else None
    with torch.no_grad():
        fast = model(x, f)
    ref = model(x, f)  # autograd on: the conv-BN path
    assert torch.equal(fast["centre_idx"], ref["centre_idx"])
    for k in ("centres", "logit", "approach", "baseline", "width_logits"):
        np.testing.assert_allclose(fast[k].numpy(), ref[k].detach().numpy(), rtol=1e-4, atol=1e-5, err_msg=k)
    assert not torch.equal(fast["logit"], torch.zeros_like(fast["logit"]))
