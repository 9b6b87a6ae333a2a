"""PointNet++ in pure PyTorch: FPS, ball query, grouping, MSG set abstraction, feature propagation.

Nothing to compile; runs on CPU and CUDA. Semantics follow the CUDA ops of the reference
implementations (Qi et al.; Contact-GraspNet's ``tf_ops``): FPS starts at point 0; ball query
takes the *first* ``nsample`` points in index order inside the radius and pads with the first
one found (index 0 when none is).

Shapes: ``xyz`` (B, N, 3); features (B, N, C) channels-last.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

_KERNELS = None


def _kernels():  # noqa: ANN202
    """The compiled CPU kernels (numba), imported on first use: numba stays out of start-up."""
    global _KERNELS
    if _KERNELS is None:
        from grasplab_models.ops import _pointnet2_kernels

        _KERNELS = _pointnet2_kernels
    return _KERNELS


def _coordinate_rows(xyz: torch.Tensor) -> torch.Tensor:
    """(B, 3, N) contiguous: each coordinate one block (the layout both FPS and ball query scan)."""
    return xyz.detach().transpose(1, 2).contiguous()


def farthest_point_sample(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """(B, npoint) indices of iterative farthest point sampling, starting from point 0.

    Per iteration the squared distance to the last centre is ``(x - cx)^2 + (y - cy)^2 + (z - cz)^2``
    (accumulated in that order, in the input's dtype), the running distance is its minimum, and the
    next centre is the first index of the largest running distance. On CPU a compiled kernel
    (numba) runs the loop; elsewhere the same operations run as tensor ops. Both give the same indices.
    """
    b, n, _ = xyz.shape
    npoint = min(npoint, n)
    if xyz.device.type == "cpu" and xyz.dtype in (torch.float32, torch.float64):
        idx = np.empty((b, npoint), np.int64)
        _kernels().fps(_coordinate_rows(xyz).numpy(), npoint, idx)
        return torch.from_numpy(idx)
    return _fps_tensor_ops(xyz, npoint)


def _fps_tensor_ops(xyz: torch.Tensor, npoint: int) -> torch.Tensor:
    """FPS as a loop of tensor ops (any device): the coordinates as three contiguous rows, the
    running distance updated in place."""
    b, n, _ = xyz.shape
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


def knn(points: np.ndarray, queries: np.ndarray, k: int) -> np.ndarray:
    """(Q, k) indices of the ``k`` nearest ``points`` (N, 3) of each query (Q, 3), nearest first.

    Exact (a uniform grid searched shell by shell, squared distances in float64 as scipy's
    ``cKDTree.query``, the same neighbour sets up to exact distance ties); compiled, CPU.
    """
    pts = np.ascontiguousarray(points, np.float32)
    q = np.ascontiguousarray(queries, np.float32)
    k = min(k, len(pts))
    out = np.empty((len(q), k), np.int64)
    if len(q) == 0 or k == 0:
        return out
    ext = np.maximum(pts.max(0).astype(np.float64) - pts.min(0), 1e-6)
    h = max(0.6 * float(np.prod(ext) * k / len(pts)) ** (1 / 3), float(ext.max()) / 256)  # ~k/8 points a cell
    kern = _kernels()
    kern.knn(*kern.grid_build(pts, h), h, q, k, out)
    return out


def points_in_frames(points: np.ndarray, idx: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """(P, K, 3) float32 ``R_p^T (points[idx[p]] - t_p)``: the points ``idx`` (P, K) in each frame (P, 4, 4)."""
    pts = np.ascontiguousarray(points, np.float32)
    out = np.empty((*idx.shape, 3), np.float32)
    _kernels().to_frames(pts, np.ascontiguousarray(idx, np.int64), np.ascontiguousarray(frames, np.float32), out)
    return out


def gather(points: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """``points`` (B, N, C) at ``idx`` (B, ...) -> (B, ..., C)."""
    b = points.shape[0]
    flat = idx.reshape(b, -1)
    out = torch.gather(points, 1, flat[..., None].expand(-1, -1, points.shape[-1]))
    return out.reshape(*idx.shape, points.shape[-1])


def ball_query(radius: float, nsample: int, xyz: torch.Tensor, new_xyz: torch.Tensor) -> torch.Tensor:
    """(B, S, nsample) indices of the first ``nsample`` points of ``xyz`` within ``radius`` of each centre.

    "Within": ``(x - cx)^2 + (y - cy)^2 + (z - cz)^2 < radius^2`` in the input's dtype (the CUDA
    op's test); short balls are padded with their first index, empty ones with 0.
    """
    return ball_query_multi([radius], [nsample], xyz, new_xyz)[0]


def ball_query_multi(radii: list[float], nsamples: list[int], xyz: torch.Tensor,
                     new_xyz: torch.Tensor) -> list[torch.Tensor]:
    """:func:`ball_query` for several radii at once (one scan of the points on CPU): (B, S, nsample_i) each."""
    b, n, _ = xyz.shape
    s = new_xyz.shape[1]
    if xyz.device.type == "cpu" and xyz.dtype in (torch.float32, torch.float64):
        dt = np.float32 if xyz.dtype == torch.float32 else np.float64
        r2 = np.array([r * r for r in radii], dt)
        ns = np.asarray(nsamples, np.int64)
        off = np.concatenate([[0], np.cumsum(ns)[:-1]]).astype(np.int64)
        out = np.empty((b, s, int(ns.sum())), np.int64)
        _kernels().ball_query(_coordinate_rows(xyz).numpy(),
                              new_xyz.detach().to(xyz.dtype).contiguous().numpy(), r2, ns, off, out)
        t = torch.from_numpy(out)
        return [t[..., o:o + k] for o, k in zip(off.tolist(), nsamples, strict=True)]
    return [_ball_query_tensor_ops(r, k, xyz, new_xyz) for r, k in zip(radii, nsamples, strict=True)]


def _ball_query_tensor_ops(radius: float, nsample: int, xyz: torch.Tensor, new_xyz: torch.Tensor,
                           chunk: int = 256) -> torch.Tensor:
    """Ball query as tensor ops (any device), the same distance test as the kernel."""
    b, n, _ = xyz.shape
    s = new_xyz.shape[1]
    out = torch.empty(b, s, nsample, dtype=torch.long, device=xyz.device)
    ar = torch.arange(n, device=xyz.device)
    k = min(nsample, n)
    r2 = torch.tensor(radius * radius, dtype=xyz.dtype, device=xyz.device)
    for c0 in range(0, s, chunk):
        c = new_xyz[:, c0:c0 + chunk, None, :]  # (B, s', 1, 3)
        d = xyz[:, None] - c  # (B, s', N, 3)
        d2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
        cand = torch.where(d2 < r2, ar, n)  # index where inside, n where outside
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


def _fast_inference(module: nn.Module) -> bool:
    """Whether ``module`` may take the folded inference path: eval mode, no autograd, BN with running stats."""
    return not module.training and not torch.is_grad_enabled()


def _folded(seq: nn.Sequential) -> list[tuple[torch.Tensor, torch.Tensor]] | None:
    """(W (out, in), b (out,)) of each conv-BN-ReLU triple of :func:`_mlp` with BN's running
    statistics folded in (``BN(Wx) = (s W) x + (beta - s mean)``, ``s = gamma / sqrt(var + eps)``);
    None when a BN keeps no running statistics."""
    mods = list(seq)
    out = []
    for conv, bn in zip(mods[0::3], mods[1::3], strict=True):
        if bn.running_mean is None or bn.running_var is None:
            return None
        s = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        b = bn.bias - bn.running_mean * s
        if conv.bias is not None:
            b = b + conv.bias * s
        out.append(((conv.weight.reshape(conv.out_channels, -1) * s[:, None]).contiguous(), b))
    return out


def _grouped_mlp_max(layers: list[tuple[torch.Tensor, torch.Tensor]], xyz: torch.Tensor,
                     feats: torch.Tensor | None, centres: torch.Tensor, idx: torch.Tensor,
                     rows: int = 4096) -> torch.Tensor:
    """The shared MLP of a set-abstraction scale and its max-pool over the group: (B, S, C_out).

    Equal, up to float rounding, to ``max_k MLP([xyz[idx] - centre, feats[idx]])`` with BN in eval mode:

    * the first layer is linear before its BN, so it is applied once per *point* and once per
      centre, ``W [p - c; f] = (W_xyz p + W_f f) - W_xyz c``, then gathered (no (S, K, 3 + C)
      grouped tensor, no first-layer matmul on S K rows);
    * BN is folded into each layer's weights and bias (:func:`_folded`);
    * the last layer's bias and ReLU are applied after the max-pool (both are monotonic, so
      ``max_k relu(x_k + b) = relu(max_k x_k + b)`` exactly);
    * the groups are processed ``rows`` rows at a time so that every intermediate stays in cache.

    Args:
        xyz: (B, N, 3); feats: (B, N, C) or None; centres: (B, S, 3); idx: (B, S, K) rows of ``xyz``.
    """
    b, n, _ = xyz.shape
    _, s, k = idx.shape
    w1, b1 = layers[0]
    per_point = torch.addmm(b1, xyz.reshape(-1, 3), w1[:, :3].t())  # (B N, c1)
    if feats is not None:
        per_point.addmm_(feats.reshape(b * n, -1), w1[:, 3:].t())
    per_centre = (centres.reshape(-1, 3) @ w1[:, :3].t()).reshape(b * s, 1, -1)  # (B S, 1, c1)
    flat = (idx + (torch.arange(b, device=idx.device) * n)[:, None, None]).reshape(b * s, k)
    c_out = layers[-1][0].shape[0]
    out = xyz.new_empty(b * s, c_out)
    step = max(1, rows // k)
    bufs = [xyz.new_empty(step * k, w.shape[0]) for w, _ in layers]  # reused: no allocation per chunk
    for c0 in range(0, b * s, step):
        c1 = min(b * s, c0 + step)
        m = (c1 - c0) * k
        h = torch.index_select(per_point, 0, flat[c0:c1].reshape(-1), out=bufs[0][:m]).view(c1 - c0, k, -1)
        h.sub_(per_centre[c0:c1])
        if len(layers) == 1:
            torch.amax(h.relu_(), 1, out=out[c0:c1])
            continue
        h = h.relu_().view(m, -1)
        for (w, bias), buf in zip(layers[1:-1], bufs[1:], strict=False):
            h = torch.addmm(bias, h, w.t(), out=buf[:m]).relu_()
        w, bias = layers[-1]
        torch.amax(torch.mm(h, w.t(), out=bufs[-1][:m]).view(c1 - c0, k, -1), 1, out=out[c0:c1])
        out[c0:c1].add_(bias).relu_()
    return out.view(b, s, c_out)


def grouped_mlp_max(layers: list[tuple[torch.Tensor, torch.Tensor]], grouped: torch.Tensor,
                    rows: int = 4096) -> torch.Tensor:
    """A folded (eval-mode) conv-BN-ReLU MLP on (G, K, C) grouped inputs, max-pooled over K: (G, C_out).

    Equal to ``mlp(grouped).amax(K)`` up to float rounding (BN folded; the last layer's bias and ReLU
    after the max, which is exact); ``rows`` rows at a time so the intermediates stay in cache.
    """
    g, k, c = grouped.shape
    flat = grouped.reshape(g * k, c)
    out = grouped.new_empty(g, layers[-1][0].shape[0])
    step = max(1, rows // k)
    bufs = [grouped.new_empty(step * k, w.shape[0]) for w, _ in layers]  # reused: no allocation per chunk
    for c0 in range(0, g, step):
        c1 = min(g, c0 + step)
        m = (c1 - c0) * k
        h = flat[c0 * k:c1 * k]
        for (w, bias), buf in zip(layers[:-1], bufs, strict=False):
            h = torch.addmm(bias, h, w.t(), out=buf[:m]).relu_()
        w, bias = layers[-1]
        torch.amax(torch.mm(h, w.t(), out=bufs[-1][:m]).view(c1 - c0, k, -1), 1, out=out[c0:c1])
        out[c0:c1].add_(bias).relu_()
    return out


def _pointwise_mlp(layers: list[tuple[torch.Tensor, torch.Tensor]], f: torch.Tensor) -> torch.Tensor:
    """A folded per-point MLP (conv-BN-ReLU, eval mode) on channels-last (B, n, C) features: (B, n, C_out)."""
    h = f.reshape(-1, f.shape[-1])
    for w, bias in layers:
        h = torch.addmm(bias, h, w.t()).relu_()
    return h.view(*f.shape[:-1], -1)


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
        folded = [_folded(m) for m in self.mlps] if _fast_inference(self) else None
        if folded is not None and all(f is not None for f in folded):
            return self._forward_folded(xyz, feats, folded)
        if self.npoint is None:
            grouped = xyz[:, None]  # (B, 1, N, 3)
            g = grouped if feats is None else torch.cat([grouped, feats[:, None]], -1)
            f = self.mlps[0](g.permute(0, 3, 1, 2)).amax(-1)  # (B, C, 1)
            return xyz.new_zeros(xyz.shape[0], 1, 3), f.transpose(1, 2)
        self.last_index = farthest_point_sample(xyz, self.npoint)  # (B, S) centres' rows in the input
        centres = gather(xyz, self.last_index)
        out = []
        idxs = ball_query_multi(self.radii, self.nsamples, xyz, centres)
        for idx, mlp in zip(idxs, self.mlps, strict=True):
            grouped = gather(xyz, idx) - centres[:, :, None]
            g = grouped if feats is None else torch.cat([grouped, gather(feats, idx)], -1)
            out.append(mlp(g.permute(0, 3, 1, 2)).amax(-1))  # (B, C, S)
        return centres, torch.cat(out, 1).transpose(1, 2)

    def _forward_folded(self, xyz: torch.Tensor, feats: torch.Tensor | None,
                        folded: list) -> tuple[torch.Tensor, torch.Tensor]:
        """Inference (eval, no grad): the same outputs to float rounding, see :func:`_grouped_mlp_max`."""
        b, n, _ = xyz.shape
        if self.npoint is None:  # one group of every point, relative to the origin
            origin = xyz.new_zeros(b, 1, 3)
            idx = torch.arange(n, device=xyz.device).expand(b, 1, n)
            return origin, _grouped_mlp_max(folded[0], xyz, feats, origin, idx, rows=max(4096, n))
        self.last_index = farthest_point_sample(xyz, self.npoint)
        centres = gather(xyz, self.last_index)
        idxs = ball_query_multi(self.radii, self.nsamples, xyz, centres)
        out = [_grouped_mlp_max(f, xyz, feats, centres, i.contiguous()) for f, i in zip(folded, idxs, strict=True)]
        return centres, torch.cat(out, -1)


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
        folded = _folded(self.mlp) if _fast_inference(self) else None
        if folded is not None:
            return _pointwise_mlp(folded, f)
        return self.mlp(f.transpose(1, 2)).transpose(1, 2)
