"""Contact-GraspNet (thesis §4.1.2) in pure PyTorch: per-point grasps from a partial point cloud.

A PointNet++ U-Net (3 MSG set-abstraction layers, a global layer, feature propagation back to
the first layer's centres) predicts for each of its ``M`` centres: a contact-success logit, the
approach ``a`` and baseline ``b`` directions (made orthonormal by Gram-Schmidt, eq. 4.8-4.9) and
10 width bins up to the Panda opening. The grasp at a centre ``c`` is ``t = c + w/2 b - d a``
(eq. 4.7, the gripper module's ``pose_from_contact``).

Losses (eq. 4.10-4.15, weights 1 / 10 / 1): BCE of the success logits on the ``topk`` hardest
centres; ADD-S between the 5 control points of the predicted grasp and of the ground-truth grasp
the centre inherits (the better of the grasp and its 180-degree twin), weighted by the predicted
confidence, on positive centres; multi-label BCE of the width bins on positive centres.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from grasplab_models.pointnet2 import FeaturePropagation, SetAbstractionMSG, farthest_point_sample


@dataclass(frozen=True)
class ContactNetConfig:
    """Architecture and training constants (original config / thesis §4.1.2; 'cpu-small' for this CPU)."""

    name: str = "thesis"
    points: int = 20000
    npoints: tuple[int, int, int] = (2048, 512, 128)
    radii: tuple[tuple[float, ...], ...] = ((0.02, 0.04, 0.08), (0.04, 0.08, 0.16), (0.08, 0.16, 0.32))
    nsamples: tuple[tuple[int, ...], ...] = ((32, 64, 128), (64, 64, 128), (64, 64, 128))
    mlps: tuple = (((32, 32, 64), (64, 64, 128), (64, 96, 128)),
                   ((64, 64, 128), (128, 128, 256), (128, 128, 256)),
                   ((128, 128, 256), (256, 256, 512), (256, 256, 512)))
    global_mlp: tuple[int, ...] = (256, 512, 1024)
    fp: tuple[tuple[int, ...], ...] = ((256, 256), (256, 128), (128, 128, 128))
    width_bins: int = 10
    topk: int = 512
    features: int = 0
    batch: int = 3
    lr: float = 1e-3
    decay: float = 0.7
    decay_samples: int = 200000
    w_bce: float = 1.0
    w_adds: float = 10.0
    w_width: float = 1.0

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> ContactNetConfig:
        from grasplab_models.runs import config_from_dict

        return config_from_dict(cls, d)


PRESETS: dict[str, ContactNetConfig] = {
    "thesis": ContactNetConfig(),
    "cpu-small": ContactNetConfig(
        name="cpu-small", points=4096, npoints=(512, 128, 32),
        nsamples=((8, 16, 32), (16, 16, 32), (16, 16, 32)),
        mlps=(((16, 16, 32), (16, 32, 32), (32, 32, 64)),
              ((32, 32, 64), (32, 64, 64), (64, 64, 96)),
              ((64, 64, 96), (64, 96, 128), (64, 96, 128))),
        global_mlp=(128, 256), fp=((128, 128), (128, 64), (64, 64)), topk=128, batch=4, lr=2e-3, decay=0.9,
        decay_samples=20000),
}


def gram_schmidt_torch(approach: torch.Tensor, baseline: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unit baseline b and the approach a made orthogonal to it (eq. 4.8-4.9): (..., 3) each."""
    b = nn.functional.normalize(baseline, dim=-1)
    a = approach - (approach * b).sum(-1, keepdim=True) * b
    return nn.functional.normalize(a, dim=-1), b


def width_bin_edges(bins: int) -> np.ndarray:
    from grasplab_core.gripper import MAX_OPENING

    return np.linspace(0.0, MAX_OPENING, bins + 1)


class ContactGraspNet(nn.Module):
    """(B, N, 3) points (+ (B, N, C) features) -> per-centre predictions at (B, M, 3) centres."""

    def __init__(self, cfg: ContactNetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        c = cfg.features
        self.sas = nn.ModuleList()
        chans = [c]
        for npoint, r, ns, m in zip(cfg.npoints, cfg.radii, cfg.nsamples, cfg.mlps, strict=True):
            sa = SetAbstractionMSG(npoint, list(r), list(ns), c, [list(x) for x in m])
            self.sas.append(sa)
            c = sa.out_channels
            chans.append(c)
        self.glob = SetAbstractionMSG(None, [], [], c, [list(cfg.global_mlp)])
        f = cfg.global_mlp[-1]
        self.fps = nn.ModuleList()
        for i, mlp in enumerate(cfg.fp):  # from coarse to fine: global -> sa3 -> sa2 -> sa1
            skip = chans[len(cfg.npoints) - i]
            fpm = FeaturePropagation(f + skip, list(mlp))
            self.fps.append(fpm)
            f = fpm.out_channels
        self.head = nn.Conv1d(f, 1 + 3 + 3 + cfg.width_bins, 1)
        self.pre = nn.Sequential(nn.Conv1d(f, f, 1), nn.BatchNorm1d(f), nn.ReLU(inplace=True), nn.Dropout(0.3))

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        levels = [(xyz, feats)]
        for sa in self.sas:
            levels.append(sa(*levels[-1]))
        g_xyz, g = self.glob(*levels[-1])
        f, coarse_xyz = g, g_xyz
        for i, fpm in enumerate(self.fps):
            fine_xyz, fine_f = levels[len(self.sas) - i]
            f = fpm(fine_xyz, coarse_xyz, fine_f, f)
            coarse_xyz = fine_xyz
        out = self.head(self.pre(f.transpose(1, 2))).transpose(1, 2)  # (B, M, 17)
        a, b = gram_schmidt_torch(out[..., 1:4], out[..., 4:7])
        return {"centres": levels[1][0], "centre_idx": self.sas[0].last_index, "logit": out[..., 0],
                "approach": a, "baseline": b, "width_logits": out[..., 7:]}


def control_points(centres: torch.Tensor, a: torch.Tensor, b: torch.Tensor, w: torch.Tensor,
                   symmetric: bool = False) -> torch.Tensor:
    """(..., 5, 3) the ADD-S control points of grasps at contact ``centres`` (eq. 4.7 frames)."""
    from grasplab_core import gripper as G

    cp = torch.from_numpy(np.asarray(G.CONTROL_POINTS_SYMMETRIC if symmetric else G.CONTROL_POINTS,
                                     np.float32)).to(centres)
    t = centres + w[..., None] / 2 * b - G.PAD_DEPTH * a
    r = torch.stack([b, torch.cross(a, b, dim=-1), a], dim=-1)  # columns x = b, y = a x b, z = a
    return cp @ r.transpose(-1, -2) + t[..., None, :]


def losses(pred: dict[str, torch.Tensor], label: dict[str, torch.Tensor], cfg: ContactNetConfig) -> dict[str, torch.Tensor]:
    """The three losses of eq. 4.15 and their weighted sum."""
    y = label["positive"].float()  # (B, M)
    bce = nn.functional.binary_cross_entropy_with_logits(pred["logit"], y, reduction="none")
    k = min(cfg.topk, bce.shape[1])
    l_bce = torch.topk(bce, k, dim=1).values.mean()
    pos = label["positive"]
    edges = torch.from_numpy(width_bin_edges(cfg.width_bins)).to(pred["logit"])
    centres_w = 0.5 * (edges[1:] + edges[:-1])
    if pos.any():
        conf = torch.sigmoid(pred["logit"])[pos]
        w_pred = (torch.sigmoid(pred["width_logits"][pos]) * centres_w).sum(-1) / \
            torch.sigmoid(pred["width_logits"][pos]).sum(-1).clamp_min(1e-6)
        c = pred["centres"][pos]
        p_cp = control_points(c, pred["approach"][pos], pred["baseline"][pos], w_pred)
        g1 = control_points(c, label["approach"][pos], label["baseline"][pos], label["width"][pos])
        g2 = control_points(c, label["approach"][pos], label["baseline"][pos], label["width"][pos], symmetric=True)
        d = torch.minimum((p_cp - g1).norm(dim=-1).mean(-1), (p_cp - g2).norm(dim=-1).mean(-1))
        l_adds = (conf * d).sum() / conf.sum().clamp_min(1e-6)
        target = torch.zeros_like(pred["width_logits"][pos])
        idx = torch.bucketize(label["width"][pos].clamp(0, float(edges[-1]) - 1e-6), edges[1:-1])
        target[torch.arange(len(idx)), idx] = 1.0
        l_w = nn.functional.binary_cross_entropy_with_logits(pred["width_logits"][pos], target)
    else:
        l_adds = l_w = pred["logit"].sum() * 0.0
    total = cfg.w_bce * l_bce + cfg.w_adds * l_adds + cfg.w_width * l_w
    return {"total": total, "bce": l_bce, "adds": l_adds, "width": l_w}


def centre_labels(centre_idx: torch.Tensor, point_grasp: torch.Tensor, grasps: dict[str, torch.Tensor],
                  mask: torch.Tensor, centres: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """Labels of the centres from the views' contact mapping: positive, GT approach, baseline, width.

    The baseline points from the centre's own contact towards the other one: a centre nearer the
    grasp's second (+x) contact gets -x (the same grasp turned 180 degrees about its approach),
    so that ``c + w/2 b`` is always the grasp centre.
    """
    pg = torch.gather(point_grasp, 1, centre_idx)  # (B, M) row in the view's grasps, -1 negative
    pos = pg >= 0
    j = pg.clamp_min(0)
    pose = grasps["cam_from_grasp"]  # (B, G, 4, 4)
    bidx = torch.arange(pg.shape[0])[:, None].expand_as(pg)
    g = pose[bidx, j]  # (B, M, 4, 4)
    valid = mask[bidx, j] & pos
    baseline = g[..., :3, 0]
    if centres is not None and "contacts" in grasps:
        c = grasps["contacts"][bidx, j].to(centres)  # (B, M, 2, 3)
        second = (centres - c[..., 1, :]).norm(dim=-1) < (centres - c[..., 0, :]).norm(dim=-1)
        baseline = torch.where(second[..., None], -baseline, baseline)
    return {"positive": valid, "approach": g[..., :3, 2], "baseline": baseline,
            "width": grasps["width"][bidx, j].float()}


@torch.no_grad()
def predict_view(model: ContactGraspNet, points: np.ndarray, n_grasps: int = 200, s_high: float = 0.23,
                 s_low: float = 0.19, seed: int = 0, features: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Grasps of one view's points (N, 3), camera frame: the inference rule of §4.1.2.3.

    The cloud is centred at its mean; centres with s > ``s_high`` are farthest-point sampled for
    coverage, topped up from s > ``s_low`` by score, up to ``n_grasps``.
    """
    from grasplab_core.grasps import pose_from_contact

    cfg = model.cfg
    model.eval()
    rng = np.random.default_rng(seed)
    pick_pts = rng.choice(len(points), cfg.points, replace=len(points) < cfg.points)
    pts = points[pick_pts].astype(np.float32)
    mean = pts.mean(0)
    feats = None
    if cfg.features:
        if features is None:
            raise ValueError(f"this model takes {cfg.features} point feature channels; pass features (N, C)")
        feats = torch.from_numpy(np.asarray(features, np.float32)[pick_pts])[None]
    out = model(torch.from_numpy(pts - mean)[None], feats)
    s = torch.sigmoid(out["logit"][0]).numpy()
    c = out["centres"][0].numpy() + mean
    a, b = out["approach"][0].numpy(), out["baseline"][0].numpy()
    edges = width_bin_edges(cfg.width_bins)
    wb = torch.sigmoid(out["width_logits"][0]).numpy()
    w = edges[:-1][wb.argmax(1)] + np.diff(edges)[0] / 2
    hi = np.flatnonzero(s > s_high)
    pick = hi
    if len(hi) > n_grasps:
        sub = farthest_point_sample(torch.from_numpy(c[hi])[None], n_grasps)[0].numpy()
        pick = hi[sub]
    elif len(pick) < n_grasps:
        lo = np.setdiff1d(np.flatnonzero(s > s_low), pick)
        lo = lo[np.argsort(-s[lo])][: n_grasps - len(pick)]
        pick = np.concatenate([pick, lo])
    pose = pose_from_contact(c[pick], a[pick], b[pick], w[pick]) if len(pick) else np.zeros((0, 4, 4))
    return {"cam_from_grasp": pose, "width": w[pick], "score": s[pick], "contact": c[pick]}

