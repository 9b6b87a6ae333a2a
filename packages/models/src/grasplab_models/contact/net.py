"""Contact-GraspNet (thesis §4.1.2) in pure PyTorch: per-point grasps from a partial point cloud.

A PointNet++ U-Net (3 MSG set-abstraction layers, a global layer, feature propagation back to
the first layer's ``M`` centres; layer sizes of the reference config, anchors note cgn_acronym
§1.3) feeds four heads of two 1D convolutions each (conv-BN-ReLU, dropout, conv; thesis §4.1.2.2):
the baseline ``b`` (3, dropout keep 0.7), the approach ``a`` (3, keep 0.7; made orthogonal to
``b`` by Gram-Schmidt, eq. 4.8-4.9), 10 width bins (no dropout) and the contact success logit
(1, keep 0.5). The grasp at a centre ``c`` is ``t = c + w/2 b - d a`` (eq. 4.7, the gripper
module's ``pose_from_contact``), ``w`` the value of the most confident width bin.

Losses (eq. 4.10-4.15, weights 1 / 10 / 1):

* BCE of the success logits on the ``topk`` hardest centres;
* ADD-S (eq. 4.14): for every positive centre ``i``, the smallest norm of the (5, 3) difference
  between its predicted control points and those of *any* ground-truth grasp of the view (the
  labels of every positive centre placed at that centre, and their finger-swapped twins), weighted
  by the predicted confidence ``s_i``, summed and divided by the number of positive centres
  ``n+``; both grasps use their bin values as widths, so a perfect prediction costs 0;
* the weighted multi-label BCE of the width bins on positive centres: per-bin BCE against the
  one-hot bin of the label width, times the reference's bin weights, averaged over the bins, summed
  over positive centres and divided by ``n+``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from grasplab_core.config import Config, Presets, option
from torch import nn

from grasplab_models.ops.pointnet2 import FeaturePropagation, SetAbstractionMSG, farthest_point_sample


@dataclass(frozen=True)
class ContactNetConfig(Config):
    """Architecture and training constants (original config / thesis §4.1.2; 'cpu-small' for this CPU).

    Attributes:
        mlps: per SA layer, per scale, the MLP widths (the reference config: SA2 and SA3 both
            (64, 64, 128), (128, 128, 256), (128, 128, 256)).
        head_channels: hidden width of each head's first 1D convolution.
        head_dropout: dropout *probabilities* of the (baseline, approach, width, confidence)
            heads, i.e. 1 - the reference's keep probabilities 0.7 / 0.7 / none / 0.5.
        width_bins: 10 bins with the reference's edges and loss weights (:data:`WIDTH_BIN_EDGES`,
            :data:`WIDTH_BIN_WEIGHTS`); another count gets equal bins up to the Panda opening and
            weight 1.
        frame, support_share, drop_below: the input (:func:`grasplab_models.data.view_input`):
            ``camera`` (the reference: camera frame, centred at the mean) or ``plane`` (the
            support plane's frame); at most ``support_share`` of the points on the support;
            ``drop_below`` leaves out what lies below its top (the support's sides).
    """

    name: str = "thesis"
    points: int = 20000
    npoints: tuple[int, int, int] = (2048, 512, 128)
    radii: tuple[tuple[float, ...], ...] = ((0.02, 0.04, 0.08), (0.04, 0.08, 0.16), (0.08, 0.16, 0.32))
    nsamples: tuple[tuple[int, ...], ...] = ((32, 64, 128), (64, 64, 128), (64, 64, 128))
    mlps: tuple = (((32, 32, 64), (64, 64, 128), (64, 96, 128)),
                   ((64, 64, 128), (128, 128, 256), (128, 128, 256)),
                   ((64, 64, 128), (128, 128, 256), (128, 128, 256)))
    global_mlp: tuple[int, ...] = (256, 512, 1024)
    fp: tuple[tuple[int, ...], ...] = ((256, 256), (256, 128), (128, 128, 128))
    head_channels: int = 128
    head_dropout: tuple[float, float, float, float] = (0.3, 0.3, 0.0, 0.5)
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
    frame: Literal["camera", "plane"] = "camera"
    support_share: float | None = option(None, gt=0, le=1)
    drop_below: bool = False


PRESETS: Presets[ContactNetConfig] = Presets("Contact-GraspNet", {
    "thesis": ContactNetConfig(),
    "cpu-small": ContactNetConfig(
        name="cpu-small", points=4096, npoints=(512, 128, 32),
        nsamples=((8, 16, 32), (16, 16, 32), (16, 16, 32)),
        mlps=(((16, 16, 32), (16, 32, 32), (32, 32, 64)),
              ((32, 32, 64), (32, 64, 64), (64, 64, 96)),
              ((64, 64, 96), (64, 96, 128), (64, 96, 128))),
        global_mlp=(128, 256), fp=((128, 128), (128, 64), (64, 64)), head_channels=64, topk=128, batch=4, lr=2e-3,
        decay=0.9, decay_samples=20000),
})
# the `cpu` training profile's model (docs/learning.md): cpu-small's layers on the support plane's
# frame, at most 20 % of the points on the support, its sides left out
PRESETS.add("cpu", PRESETS["cpu-small"].replace(name="cpu", frame="plane", support_share=0.2, drop_below=True))


def gram_schmidt_torch(approach: torch.Tensor, baseline: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unit baseline b and the approach a made orthogonal to it (eq. 4.8-4.9): (..., 3) each."""
    b = nn.functional.normalize(baseline, dim=-1)
    a = approach - (approach * b).sum(-1, keepdim=True) * b
    return nn.functional.normalize(a, dim=-1), b


WIDTH_BIN_EDGES = (0.0, 0.00794435329, 0.0158887021, 0.0238330509, 0.0317773996, 0.0397217484, 0.0476660972,
                   0.055610446, 0.0635547948, 0.0714991435, 0.08)
"""The reference's 10 width bins (``DATA.labels.offset_bins``), m: nine equal bins up to 0.0715, then to 0.08."""
WIDTH_BIN_WEIGHTS = (0.16652107, 0.21488856, 0.37031708, 0.55618503, 0.75124664, 0.93943357, 1.07824539,
                     1.19423112, 1.55731375, 3.17161779)
"""The reference's per-bin weights of the width BCE (``DATA.labels.bin_weights``)."""
EXTRA_OPENING = 0.005
"""The reference opens the gripper this much wider than the predicted contact width (``TEST.extra_opening``), m."""


def width_bin_edges(bins: int) -> np.ndarray:
    """(bins + 1,) bin edges, m: the reference's for 10 bins, else equal bins up to the Panda opening."""
    from grasplab_core.gripper import MAX_OPENING

    return np.asarray(WIDTH_BIN_EDGES) if bins == len(WIDTH_BIN_EDGES) - 1 else np.linspace(0.0, MAX_OPENING, bins + 1)


def width_bin_weights(bins: int) -> np.ndarray:
    """(bins,) loss weights of the width bins (the reference's for 10 bins, else 1)."""
    return np.asarray(WIDTH_BIN_WEIGHTS) if bins == len(WIDTH_BIN_WEIGHTS) else np.ones(bins)


def width_bin_values(bins: int) -> np.ndarray:
    """(bins,) the width each bin stands for, m (the reference's ``bin_vals: max``): bin centres, the
    last bin the full Panda opening, all capped at the opening less :data:`EXTRA_OPENING`."""
    from grasplab_core.gripper import MAX_OPENING

    e = width_bin_edges(bins)
    v = 0.5 * (e[1:] + e[:-1])
    v[-1] = MAX_OPENING
    return np.minimum(v, MAX_OPENING - EXTRA_OPENING)


def gripper_opening(width: np.ndarray) -> np.ndarray:
    """The reference's output opening for predicted contact widths: ``min(w + 0.005, 0.08)``, m."""
    from grasplab_core.gripper import MAX_OPENING

    return np.minimum(np.asarray(width, np.float64) + EXTRA_OPENING, MAX_OPENING)


def apply_opening(grasps: dict[str, np.ndarray], opening: float | str | None) -> dict[str, np.ndarray]:
    """Choose the ``opening`` a prediction writes (what the evaluation and the collision checks see).

    The predicted contact width stays ``contact_width``. ``opening``: a number (m; the Panda
    approaches fully open, 0.08, and closes on the object), ``'predicted'`` (the reference's
    opening for the prediction, ``min(w + 0.005, 0.08)``) or ``'contact'`` / None (the predicted
    contact width itself).

    Raises:
        ValueError: another string.
    """
    out = dict(grasps)
    out["contact_width"] = np.asarray(grasps["contact_width"], np.float64)
    if opening is None or opening == "contact":
        out["opening"] = out["contact_width"].copy()
    elif opening == "predicted":
        out["opening"] = gripper_opening(out["contact_width"])
    elif isinstance(opening, str):
        raise ValueError(f"opening {opening!r}: an opening in m, 'predicted' or 'contact'")
    else:
        out["opening"] = np.full(len(out["contact_width"]), float(opening))
    return out


def width_bin_index(width: torch.Tensor, bins: int) -> torch.Tensor:
    """Bin of each width (the reference's ``multi_bin_labels``: ``lo <= w < hi``; at or above the
    last edge, the last bin; below 0, the first)."""
    edges = torch.from_numpy(width_bin_edges(bins)).to(width)
    return torch.bucketize(width.contiguous(), edges[1:-1], right=True)


class Head(nn.Sequential):
    """One output head: Conv1d(c, h) - BN - ReLU - Dropout(p) - Conv1d(h, out) over (B, C, M) features."""

    def __init__(self, c: int, hidden: int, out: int, dropout: float) -> None:
        layers: list[nn.Module] = [nn.Conv1d(c, hidden, 1), nn.BatchNorm1d(hidden), nn.ReLU(inplace=True)]
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        layers.append(nn.Conv1d(hidden, out, 1))
        super().__init__(*layers)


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
        h, (p_b, p_a, p_w, p_s) = cfg.head_channels, cfg.head_dropout
        self.baseline_head = Head(f, h, 3, p_b)
        self.approach_head = Head(f, h, 3, p_a)
        self.width_head = Head(f, h, cfg.width_bins, p_w)
        self.confidence_head = Head(f, h, 1, p_s)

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
        x = f.transpose(1, 2)  # (B, C, M)
        a, b = gram_schmidt_torch(self.approach_head(x).transpose(1, 2), self.baseline_head(x).transpose(1, 2))
        return {"centres": levels[1][0], "centre_idx": self.sas[0].last_index,
                "logit": self.confidence_head(x)[:, 0], "approach": a, "baseline": b,
                "width_logits": self.width_head(x).transpose(1, 2)}


def control_points(centres: torch.Tensor, a: torch.Tensor, b: torch.Tensor, w: torch.Tensor,
                   symmetric: bool = False) -> torch.Tensor:
    """(..., 5, 3) the ADD-S control points of grasps at contact ``centres`` (eq. 4.7 frames)."""
    from grasplab_core import gripper as G

    cp = torch.from_numpy(np.asarray(G.CONTROL_POINTS_SYMMETRIC if symmetric else G.CONTROL_POINTS,
                                     np.float32)).to(centres)
    t = centres + w[..., None] / 2 * b - G.PAD_DEPTH * a
    r = torch.stack([b, torch.cross(a, b, dim=-1), a], dim=-1)  # columns x = b, y = a x b, z = a
    return cp @ r.transpose(-1, -2) + t[..., None, :]


def adds_distances(pred_cp: torch.Tensor, gt_cp: torch.Tensor, gt_cp_sym: torch.Tensor) -> torch.Tensor:
    """(P,) ADD-S of each predicted grasp against a set of ground-truth grasps (eq. 4.14's ``min_u``).

    Args:
        pred_cp: (P, 5, 3) control points of the predicted grasps.
        gt_cp, gt_cp_sym: (G, 5, 3) control points of the ground-truth grasps and of their
            finger-swapped twins.

    Returns:
        ``min_u ||pred_i - gt_u||`` with the Frobenius norm of the (5, 3) difference (the square
        root of the summed squared point distances), over the ``2 G`` grasps.
    """
    g = torch.cat([gt_cp, gt_cp_sym]).reshape(-1, 15)
    return torch.cdist(pred_cp.reshape(-1, 15), g).min(dim=1).values


def losses(pred: dict[str, torch.Tensor], label: dict[str, torch.Tensor], cfg: ContactNetConfig) -> dict[str, torch.Tensor]:
    """The three losses of eq. 4.15 and their weighted sum (see the module docstring)."""
    y = label["positive"].float()  # (B, M)
    bce = nn.functional.binary_cross_entropy_with_logits(pred["logit"], y, reduction="none")
    k = min(cfg.topk, bce.shape[1])
    l_bce = torch.topk(bce, k, dim=1).values.mean()
    pos = label["positive"]
    n_pos = int(pos.sum())
    if n_pos:
        values = torch.from_numpy(width_bin_values(cfg.width_bins)).to(pred["logit"])
        gt_bin = width_bin_index(label["width"].to(pred["logit"]), cfg.width_bins)  # (B, M)
        w_pred = values[pred["width_logits"].argmax(-1)]  # the most confident bin's value, as at inference
        conf = torch.sigmoid(pred["logit"])
        p_cp = control_points(pred["centres"], pred["approach"], pred["baseline"], w_pred)  # (B, M, 5, 3)
        g_cp = control_points(pred["centres"], label["approach"], label["baseline"], values[gt_bin])
        g_sym = control_points(pred["centres"], label["approach"], label["baseline"], values[gt_bin], symmetric=True)
        total = pred["logit"].new_zeros(())
        for b in range(pos.shape[0]):  # the ground truth of a centre's own view
            m = pos[b]
            if m.any():
                total = total + (conf[b][m] * adds_distances(p_cp[b][m], g_cp[b][m], g_sym[b][m])).sum()
        l_adds = total / n_pos
        target = nn.functional.one_hot(gt_bin, cfg.width_bins).to(pred["logit"])
        wbce = nn.functional.binary_cross_entropy_with_logits(pred["width_logits"], target, reduction="none")
        weights = torch.from_numpy(width_bin_weights(cfg.width_bins)).to(pred["logit"])
        l_w = (wbce * weights).mean(-1)[pos].sum() / n_pos
    else:
        l_adds = l_w = pred["logit"].sum() * 0.0
    total = cfg.w_bce * l_bce + cfg.w_adds * l_adds + cfg.w_width * l_w
    return {"total": total, "bce": l_bce, "adds": l_adds, "width": l_w}


def centre_labels(centre_idx: torch.Tensor, point_grasp: torch.Tensor, grasps: dict[str, torch.Tensor],
                  mask: torch.Tensor, centres: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """Labels of the centres from the views' contact mapping: positive, GT approach, baseline, width.

    The baseline points from the centre's own contact (the grasp's contact nearer the centre)
    towards the other one: the grasp's x axis, or -x (the same grasp turned 180 degrees about its
    approach) where x points the other way, so that ``c + w/2 b`` is always the grasp centre. The
    sign comes from the two contacts' positions, not from their order (core's order is left, +x,
    then right, -x: :func:`grasplab_core.gripper.finger_pad_centres`). Without ``centres`` or
    ``contacts`` the baseline is the grasp's x axis.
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
        second = ((centres - c[..., 1, :]).norm(dim=-1) < (centres - c[..., 0, :]).norm(dim=-1))[..., None]
        own, other = torch.where(second, c[..., 1, :], c[..., 0, :]), torch.where(second, c[..., 0, :], c[..., 1, :])
        away = ((other - own) * baseline).sum(-1, keepdim=True) < 0
        baseline = torch.where(away, -baseline, baseline)
    return {"positive": valid, "approach": g[..., :3, 2], "baseline": baseline,
            "width": grasps["contact_width"][bidx, j].float()}


@torch.no_grad()
def predict_view(model: ContactGraspNet, points: np.ndarray, n_grasps: int = 2048, s_high: float = 0.23,
                 s_low: float = 0.19, seed: int = 0, features: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Grasps of one view's points (N, 3), camera frame: the inference rule of §4.1.2.3.

    The cloud is resampled to the model's ``points`` and centred at its mean; centres with
    s > ``s_high`` are farthest-point sampled for coverage, and when fewer than ``n_grasps``
    (the thesis: 2048) pass, the set is topped up by score from s > ``s_low``.

    Args:
        features: (N, C) per-point feature channels for a model trained with them (CRV).

    Returns:
        ``cam_from_grasp`` (G, 4, 4), ``contact_width`` (G,) the predicted contact width (its bin
        value, m), ``opening`` (G,) the reference's gripper opening for it (``min(w + 0.005, 0.08)``),
        ``score`` (G,), ``contact`` (G, 3).
    """
    from grasplab_core.grasps import pose_from_contact

    from grasplab_models.data import view_input

    cfg = model.cfg
    model.eval()
    rng = np.random.default_rng(seed)
    pick_pts, in_from_cam = view_input(points, cfg.points, rng, cfg.frame, cfg.support_share, cfg.drop_below,
                                       seed=seed)
    pts = (np.asarray(points, np.float64)[pick_pts] @ in_from_cam[:3, :3].T + in_from_cam[:3, 3]).astype(np.float32)
    mean = pts.mean(0) if cfg.frame == "camera" else np.zeros(3, np.float32)
    feats = None
    if cfg.features:
        if features is None:
            raise ValueError(f"this model takes {cfg.features} point feature channels; pass features (N, C)")
        feats = torch.from_numpy(np.asarray(features, np.float32)[pick_pts])[None]
    out = model(torch.from_numpy(pts - mean)[None], feats)
    s = torch.sigmoid(out["logit"][0]).numpy()
    c = out["centres"][0].numpy() + mean
    a, b = out["approach"][0].numpy(), out["baseline"][0].numpy()
    w = width_bin_values(cfg.width_bins)[out["width_logits"][0].argmax(1).numpy()]
    hi = np.flatnonzero(s > s_high)
    pick = hi
    if len(hi) > n_grasps:
        sub = farthest_point_sample(torch.from_numpy(c[hi])[None], n_grasps)[0].numpy()
        pick = hi[sub]
    elif len(pick) < n_grasps:
        lo = np.setdiff1d(np.flatnonzero(s > s_low), pick)
        lo = lo[np.argsort(-s[lo], kind="stable")][: n_grasps - len(pick)]
        pick = np.concatenate([pick, lo])
    pose = pose_from_contact(c[pick], a[pick], b[pick], w[pick]) if len(pick) else np.zeros((0, 4, 4))
    if cfg.frame != "camera":  # back to the camera frame
        cam_from_in = np.linalg.inv(in_from_cam)
        pose = cam_from_in @ pose
        c = c @ cam_from_in[:3, :3].T + cam_from_in[:3, 3]
    return {"cam_from_grasp": pose, "contact_width": w[pick], "opening": gripper_opening(w[pick]), "score": s[pick],
            "contact": c[pick]}
