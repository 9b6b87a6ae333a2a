"""PointNet++ in pure PyTorch: FPS, ball query, grouping, MSG set abstraction, feature propagation.

Nothing to compile; runs on CPU and CUDA. Semantics follow the CUDA ops of the reference
implementations (Qi et al.; Contact-GraspNet's ``tf_ops``): FPS starts at point 0; ball query
takes the *first* ``nsample`` points in index order inside the radius and pads with the first
one found (index 0 when none is).

Shapes: ``xyz`` (B, N, 3); features (B, N, C) channels-last.
"""

from __future__ import annotations

import torch
from torch import nn


def farthest_point_sample(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """(B, npoint) indices of iterative farthest point sampling, starting from point 0.

    The coordinates are laid out as three contiguous rows and the running distance is updated
    in place, which is ~10x faster on CPU than updating from the (B, N, 3) layout (same result:
    the same float32 operations in the same order).
    """
    b, n, _ = xyz.shape
    npoint = min(npoint, n)
    idx = torch.zeros(b, npoint, dtype=torch.long, device=xyz.device)
    dist = torch.full((b, n), float("inf"), device=xyz.device, dtype=xyz.dtype)
    far = torch.zeros(b, dtype=torch.long, device=xyz.device)
    ar = torch.arange(b, device=xyz.device)
    rows = xyz.permute(2, 0, 1).contiguous()  # (3, B, N): each coordinate one contiguous block
    for i in range(npoint):
        idx[:, i] = far
        c = xyz[ar, far]  # (B, 3)
        d = (rows[0] - c[:, 0:1]) ** 2
        d += (rows[1] - c[:, 1:2]) ** 2
        d += (rows[2] - c[:, 2:3]) ** 2
        torch.minimum(dist, d, out=dist)
        far = dist.argmax(-1)
    return idx


def gather(points: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``points`` (B, N, C) at ``idx`` (B, ...) -> (B, ..., C)."""
    b = points.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(points, 1, flat[..., None].expand(-1, -1, points.shape[-1]))
    return out.reshape(*idx.shape, points.shape[-1])


def ball_query(radius: float, nsample: int, xyz: torch.Tensor, new_xyz: torch.Tensor,
               chunk: int = 256) -> torch.Tensor:
    """(B, S, nsample) indices of the first ``nsample`` points of ``xyz`` within ``radius`` of each centre."""
    b, n, _ = xyz.shape
    s = new_xyz.shape[1]
    out = torch.empty(b, s, nsample, dtype=torch.long, device=xyz.device)
    ar = torch.arange(n, device=xyz.device)
    k = min(nsample, n)
    for c0 in range(0, s, chunk):
        d2 = torch.cdist(new_xyz[:, c0:c0 + chunk], xyz) ** 2  # (B, s', N)
        cand = torch.where(d2 < radius ** 2, ar, n)  # index where inside, n where outside
        first = torch.topk(cand, k, dim=-1, largest=False, sorted=True).values  # smallest indices first
        if k < nsample:
            first = torch.cat([first, first.new_full((*first.shape[:-1], nsample - k), n)], -1)
        pad = torch.where(first[..., :1] < n, first[..., :1], torch.zeros_like(first[..., :1]))
        out[:, c0:c0 + chunk] = torch.where(first < n, first, pad)
    return out


def three_nn_interpolate(unknown: torch.Tensor, known: torch.Tensor, known_feats: torch.Tensor) -> torch.Tensor:
    """Inverse-distance interpolation from the 3 nearest ``known`` points: (B, n, C)."""
    d2 = torch.cdist(unknown, known) ** 2
    d, idx = torch.topk(d2, min(3, known.shape[1]), dim=-1, largest=False)
    w = 1.0 / (d + 1e-8)
    w = w / w.sum(-1, keepdim=True)
    return (gather(known_feats, idx) * w[..., None]).sum(-2)


def _mlp(channels: list[int], dim: int = 2) -> nn.Sequential:
    conv = nn.Conv2d if dim == 2 else nn.Conv1d
    bn = nn.BatchNorm2d if dim == 2 else nn.BatchNorm1d
    layers: list[nn.Module] = []
    for a, b in zip(channels[:-1], channels[1:], strict=True):
        layers += [conv(a, b, 1, bias=False), bn(b), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class SetAbstractionMSG(nn.Module):
    """Multi-scale grouping: FPS centres, one ball query + shared MLP + max-pool per radius.

    Args:
        npoint: centres (None groups everything around the origin: the global layer).
        radii, nsamples, mlps: per scale.
        in_channels: feature channels of the input (xyz is always added).
    """

    def __init__(self, npoint: int | None, radii: list[float], nsamples: list[int], in_channels: int,
                 mlps: list[list[int]]) -> None:
        super().__init__()
        self.npoint, self.radii, self.nsamples = npoint, radii, nsamples
        self.mlps = nn.ModuleList(_mlp([in_channels + 3, *m]) for m in mlps)
        self.out_channels = sum(m[-1] for m in mlps)

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        if self.npoint is None:
            grouped = xyz[:, None]  # (B, 1, N, 3)
            g = grouped if feats is None else torch.cat([grouped, feats[:, None]], -1)
            f = self.mlps[0](g.permute(0, 3, 1, 2)).amax(-1)  # (B, C, 1)
            return xyz.new_zeros(xyz.shape[0], 1, 3), f.transpose(1, 2)
        self.last_index = farthest_point_sample(xyz, self.npoint)  # (B, S) centres' rows in the input
        centres = gather(xyz, self.last_index)
        out = []
        for r, k, mlp in zip(self.radii, self.nsamples, self.mlps, strict=True):
            idx = ball_query(r, k, xyz, centres)
            grouped = gather(xyz, idx) - centres[:, :, None]
            g = grouped if feats is None else torch.cat([grouped, gather(feats, idx)], -1)
            out.append(mlp(g.permute(0, 3, 1, 2)).amax(-1))  # (B, C, S)
        return centres, torch.cat(out, 1).transpose(1, 2)


class FeaturePropagation(nn.Module):
    """Interpolate coarse features onto finer points, concatenate the skip features, shared MLP."""

    def __init__(self, in_channels: int, mlp: list[int]) -> None:
        super().__init__()
        self.mlp = _mlp([in_channels, *mlp], dim=1)
        self.out_channels = mlp[-1]

    def forward(self, xyz_fine: torch.Tensor, xyz_coarse: torch.Tensor, feats_fine: torch.Tensor | None,
                feats_coarse: torch.Tensor) -> torch.Tensor:
        if xyz_coarse.shape[1] == 1:
            up = feats_coarse.expand(-1, xyz_fine.shape[1], -1)
        else:
            up = three_nn_interpolate(xyz_fine, xyz_coarse, feats_coarse)
        f = up if feats_fine is None else torch.cat([up, feats_fine], -1)
        return self.mlp(f.transpose(1, 2)).transpose(1, 2)
