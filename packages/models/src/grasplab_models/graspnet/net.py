"""The GraspNet baseline (Fang et al. 2020; thesis §4.1.1) in pure PyTorch.

PointNet++ backbone (4 set-abstraction + 2 feature-propagation layers, as released): 1024 seed
points with 256 features. **ApproachNet**: objectness (2 logits) and a score for each of V = 300
approach views (a Fibonacci lattice). **CloudCrop**: for each seed, the cloud inside a cylinder
along the chosen approach (radius 0.05, from hmin = -0.02 to hmax in {0.01, 0.02, 0.03, 0.04}),
in the gripper frame, through a shared MLP and max-pooled, once per depth. **OperationNet**: per
depth, 12 in-plane angle bins with a grasp score, an angle-class logit and a width each.
**ToleranceNet**: per depth and angle, the grasp's tolerance to perturbation.

Conventions (GraspNet-1Billion): the grasp frame's x is the approach, y the closing direction,
z the height; a view v is the direction the gripper comes *from*, so the approach is -v; the
rotation of (view, angle) is ``[x y z] @ Rx(angle)`` with ``y = (-x_y, x_x, 0)`` normalised
(``(0, 1, 0)`` when that vanishes). The grasp point is the seed; the fingertips reach ``depth``
beyond it along the approach. Shapes are channels-last: ``(B, M, ...)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from grasplab_core.config import Config, Presets, option
from torch import nn

from grasplab_models.ops.pointnet2 import FeaturePropagation, SetAbstractionMSG, gather


@dataclass(frozen=True)
class GraspNetConfig(Config):
    """Architecture, labels and loss weights ('released' = graspnet-baseline; 'thesis' = §4.1.1.4).

    Loss (eq. 4.2-4.6): ``w_obj * CE(objectness) + w_view * L_view(view scores, object seeds)
    + w_op * (w_angle * CE(angle) + w_score * L(score) + w_width * L(width / 0.1))
    + w_tol * L(tolerance / 0.05)``; ``view_loss`` 'mse' (released) or 'smooth_l1' (thesis).
    ``frame``, ``support_share``, ``drop_below``: the input the model sees, as for Contact-GraspNet
    (:func:`grasplab_models.data.view_input`; the release: the camera frame, uniform points).

    ``objectness`` 'object' (the release: a seed on any object is positive) or 'graspable' (a seed is
    positive where it carries a grasp label, so the view loss covers labelled seeds only and
    :func:`decode` ranks every seed by its graspable probability times its grasp score: what a
    sparse grasp set supports, where GraspNet-1Billion labels every object point). ``view_target``
    'nearest' (the seed's matched grasp) or 'all' (the largest of the targets of every grasp with a
    label point within ``label_radius`` of the seed). ``label_depth`` 'nearest' (the bin of the
    label point nearest the seed) or 'floor' (the deepest bin whose fingertips, ``seed + depth *
    approach``, stay at or above the grasp's own, within 1 mm: a seed up to ``label_radius`` off the
    grasp's axis then never puts the palm deeper than the labelled grasp; a seed less than the first
    bin above the fingertips is left unlabelled).
    """

    name: str = "released"
    points: int = 20000
    num_view: int = 300
    num_angle: int = 12
    hmax: tuple[float, ...] = (0.01, 0.02, 0.03, 0.04)
    hmin: float = -0.02
    cylinder_radius: float = 0.05
    crop_nsample: int = 64
    sa_npoints: tuple[int, ...] = (2048, 1024, 512, 256)
    sa_radii: tuple[float, ...] = (0.04, 0.1, 0.2, 0.3)
    sa_nsamples: tuple[int, ...] = (64, 32, 16, 16)
    sa_mlps: tuple[tuple[int, ...], ...] = ((64, 64, 128), (128, 128, 256), (128, 128, 256), (128, 128, 256))
    fp_mlps: tuple[tuple[int, ...], ...] = ((256, 256), (256, 256))
    crop_mlp: tuple[int, ...] = (64, 128, 256)
    op_mlp: tuple[int, ...] = (128, 128)
    tol_mlp: tuple[int, ...] = (128, 128)
    label_radius: float = 0.01
    view_sigma_deg: float = 8.0
    w_obj: float = 1.0
    w_view: float = 1.0
    view_loss: Literal["mse", "smooth_l1"] = "mse"
    w_op: float = 0.2
    w_angle: float = 1.0
    w_score: float = 1.0
    w_width: float = 1.0
    w_tol: float = 0.2
    batch: int = 2
    lr: float = 1e-3
    lr_milestones: tuple[float, ...] = (8 / 18, 12 / 18, 16 / 18)
    lr_gamma: float = 0.1
    bn_momentum: float = 0.5
    bn_decay_every: float = 2 / 18
    bn_momentum_min: float = 0.001
    frame: Literal["camera", "plane"] = "camera"
    support_share: float | None = option(None, gt=0, le=1)
    drop_below: bool = False
    objectness: Literal["object", "graspable"] = "object"
    view_target: Literal["nearest", "all"] = "nearest"
    label_depth: Literal["nearest", "floor"] = "nearest"


PRESETS: Presets[GraspNetConfig] = Presets("GraspNet", {
    "released": GraspNetConfig(),
    # thesis §4.1.1.4: lambda1 0.5 (view, smooth L1), alpha 0.5 (operation; lambda2 1.0 score,
    # lambda3 0.2 width), beta 0.1 (tolerance), ToleranceNet 128-64-12
    "thesis": GraspNetConfig(name="thesis", w_view=0.5, view_loss="smooth_l1", w_op=0.5, w_width=0.2, w_tol=0.1,
                             tol_mlp=(128, 64)),
    "cpu-small": GraspNetConfig(name="cpu-small", points=4096, sa_npoints=(1024, 512, 256, 128),
                                sa_nsamples=(32, 16, 16, 16), sa_mlps=((32, 32, 64), (64, 64, 128), (64, 64, 128),
                                                                        (64, 64, 128)),
                                fp_mlps=((128, 128), (128, 128)), crop_nsample=32, crop_mlp=(32, 64, 128),
                                op_mlp=(64, 64), tol_mlp=(64, 64), batch=2, lr=2e-3),
})
# the `cpu` training profile's model (docs/learning.md): cpu-small on the support plane's frame,
# at most 20 % of the points on the support, its sides left out
PRESETS.add("cpu", PRESETS["cpu-small"].replace(name="cpu", frame="plane", support_share=0.2, drop_below=True))
# measured beside it, not kept (docs/learning.md §13: no better on the validation views): labels for a
# sparse grasp set (graspable seeds positive, every nearby grasp's view in the view target, fingertips
# never deeper than the labelled grasp's), and the same with the release's objectness
PRESETS.add("cpu-sparse", PRESETS["cpu"].replace(name="cpu-sparse", objectness="graspable", view_target="all",
                                                 label_depth="floor"))
PRESETS.add("cpu-sparse-object", PRESETS["cpu-sparse"].replace(name="cpu-sparse-object", objectness="object"))


def grasp_views(n: int = 300) -> np.ndarray:
    """(n, 3) unit view directions on a Fibonacci lattice (GraspNet-1Billion's ``generate_views``)."""
    phi = (math.sqrt(5) - 1) / 2
    i = np.arange(n, dtype=np.float64)
    z = (2 * i + 1) / n - 1
    r = np.sqrt(1 - z ** 2)
    return np.stack([r * np.cos(2 * i * np.pi * phi), r * np.sin(2 * i * np.pi * phi), z], axis=1)


def view_angle_to_matrix(towards: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) rotations [approach, closing, height] from approach vectors (..., 3) and in-plane angles (...)."""
    x = nn.functional.normalize(towards, dim=-1)
    y = torch.stack([-x[..., 1], x[..., 0], torch.zeros_like(x[..., 0])], -1)
    small = y.norm(dim=-1, keepdim=True) < 1e-9
    y = torch.where(small, torch.tensor([0.0, 1.0, 0.0], dtype=x.dtype, device=x.device), y)
    y = nn.functional.normalize(y, dim=-1)
    z = torch.cross(x, y, dim=-1)
    r2 = torch.stack([x, y, z], -1)  # columns
    angle = torch.as_tensor(angle).to(x)
    c, s = torch.cos(angle), torch.sin(angle)
    one, zero = torch.ones_like(c), torch.zeros_like(c)
    r1 = torch.stack([torch.stack([one, zero, zero], -1), torch.stack([zero, c, -s], -1),
                      torch.stack([zero, s, c], -1)], -2)
    return r2 @ r1


def cylinder_query(xyz: torch.Tensor, centres: torch.Tensor, rot: torch.Tensor, radius: float, hmin: float,
                   hmaxs: tuple[float, ...], nsample: int, chunk: int = 64) -> list[torch.Tensor]:
    """Per ``hmax``, (B, S, nsample) indices of the first points (index order) inside each cylinder.

    A point p is inside the cylinder of centre c and rotation R when ``l = R^T (p - c)`` has
    ``l_y^2 + l_z^2 < radius^2`` and ``hmin < l_x < hmax`` (x = approach). Rows with fewer hits
    repeat the first hit; rows with none are all 0 (the CUDA op's zero initialisation).
    """
    b, n, _ = xyz.shape
    s = centres.shape[1]
    outs = [torch.zeros(b, s, nsample, dtype=torch.long, device=xyz.device) for _ in hmaxs]
    ar = torch.arange(n, device=xyz.device)
    k = min(nsample, n)
    for c0 in range(0, s, chunk):
        c = centres[:, c0:c0 + chunk]
        local = torch.einsum("bsnj,bsjk->bsnk", xyz[:, None] - c[:, :, None], rot[:, c0:c0 + chunk])
        radial = local[..., 1] ** 2 + local[..., 2] ** 2 < radius ** 2
        for h, out in zip(hmaxs, outs, strict=True):
            inside = radial & (local[..., 0] > hmin) & (local[..., 0] < h)
            cand = torch.where(inside, ar, n)
            first = torch.topk(cand, k, dim=-1, largest=False, sorted=True).values
            if k < nsample:
                first = torch.cat([first, first.new_full((*first.shape[:-1], nsample - k), n)], -1)
            pad = torch.where(first[..., :1] < n, first[..., :1], torch.zeros_like(first[..., :1]))
            out[:, c0:c0 + chunk] = torch.where(first < n, first, pad)
    return outs


def _conv(channels: list[int], last_plain: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(channels[:-1], channels[1:], strict=True)):
        layers.append(nn.Conv1d(a, b, 1))
        if not (last_plain and i == len(channels) - 2):
            layers += [nn.BatchNorm1d(b), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class GraspNet(nn.Module):
    """(B, N, 3) camera-frame points -> seeds, objectness, view scores and per-depth operation heads."""

    def __init__(self, cfg: GraspNetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.sas = nn.ModuleList()
        c = 0
        chans = [0]
        for npt, r, k, m in zip(cfg.sa_npoints, cfg.sa_radii, cfg.sa_nsamples, cfg.sa_mlps, strict=True):
            sa = SetAbstractionMSG(npt, [r], [k], c, [list(m)])
            self.sas.append(sa)
            c = sa.out_channels
            chans.append(c)
        self.fp1 = FeaturePropagation(chans[4] + chans[3], list(cfg.fp_mlps[0]))
        self.fp2 = FeaturePropagation(self.fp1.out_channels + chans[2], list(cfg.fp_mlps[1]))
        f = self.fp2.out_channels
        v = cfg.num_view
        self.approach = nn.Sequential(nn.Conv1d(f, f, 1), nn.BatchNorm1d(f), nn.ReLU(inplace=True),
                                      nn.Conv1d(f, 2 + v, 1), nn.BatchNorm1d(2 + v), nn.ReLU(inplace=True),
                                      nn.Conv1d(2 + v, 2 + v, 1))
        crop = [3, *cfg.crop_mlp]
        layers: list[nn.Module] = []
        for a, b in zip(crop[:-1], crop[1:], strict=True):
            layers += [nn.Conv2d(a, b, 1, bias=False), nn.BatchNorm2d(b), nn.ReLU(inplace=True)]
        self.crop_mlp = nn.Sequential(*layers)
        cc = cfg.crop_mlp[-1]
        self.operation = _conv([cc, *cfg.op_mlp, 3 * cfg.num_angle])
        self.tolerance = _conv([cc, *cfg.tol_mlp, cfg.num_angle])
        self.register_buffer("views", torch.from_numpy(grasp_views(v)).float(), persistent=False)
        self.set_bn_momentum(cfg.bn_momentum)

    def set_bn_momentum(self, momentum: float) -> None:
        """The release's BatchNorm momentum schedule (0.5, halved every 2 of 18 epochs, floor 0.001)."""
        for mod in self.modules():
            if isinstance(mod, nn.modules.batchnorm._BatchNorm):
                mod.momentum = momentum

    def stage1(self, xyz: torch.Tensor) -> dict[str, torch.Tensor]:
        levels = [(xyz, None)]
        for sa in self.sas:
            levels.append(sa(*levels[-1]))
        (x2, f2), (x3, f3), (x4, f4) = levels[2], levels[3], levels[4]
        f = self.fp1(x3, x4, f3, f4)
        f = self.fp2(x2, x3, f2, f)  # (B, M, C) at the 1024 sa2 points
        out = self.approach(f.transpose(1, 2)).transpose(1, 2)  # (B, M, 2 + V)
        seed_idx = torch.gather(self.sas[0].last_index, 1, self.sas[1].last_index)  # rows of the input cloud
        return {"seeds": x2, "seed_idx": seed_idx, "objectness": out[..., :2], "view_score": out[..., 2:]}

    def stage2(self, xyz: torch.Tensor, seeds: torch.Tensor, rot: torch.Tensor) -> dict[str, torch.Tensor]:
        """Operation and tolerance heads for seeds (B, M, 3) with approach rotations (B, M, 3, 3)."""
        cfg = self.cfg
        idx = cylinder_query(xyz, seeds, rot, cfg.cylinder_radius, cfg.hmin, cfg.hmax, cfg.crop_nsample)
        feats = []
        for i in idx:
            local = torch.einsum("bsnj,bsjk->bsnk", gather(xyz, i) - seeds[:, :, None], rot)  # (B, M, k, 3)
            feats.append(self.crop_mlp(local.permute(0, 3, 1, 2)).amax(-1))  # (B, C, M)
        f = torch.stack(feats, -1)  # (B, C, M, D)
        b, c, m, d = f.shape
        flat = f.permute(0, 1, 3, 2).reshape(b, c, d * m)
        op = self.operation(flat).reshape(b, -1, d, m).permute(0, 3, 2, 1)  # (B, M, D, 3A)
        tol = self.tolerance(flat).reshape(b, -1, d, m).permute(0, 3, 2, 1)  # (B, M, D, A)
        a = cfg.num_angle
        return {"score": op[..., :a], "angle_logits": op[..., a:2 * a], "width": op[..., 2 * a:], "tolerance": tol}

    def top_view_rot(self, view_score: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, M) best view indices and their (B, M, 3, 3) rotations at angle 0 (approach = -view)."""
        top = view_score.argmax(-1)
        v = self.views[top]
        return top, view_angle_to_matrix(-v, torch.zeros(v.shape[:-1], dtype=v.dtype, device=v.device))

    def forward(self, xyz: torch.Tensor, rot: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        out = self.stage1(xyz)
        top, top_rot = self.top_view_rot(out["view_score"])
        out["top_view"] = top
        out.update(self.stage2(xyz, out["seeds"], top_rot if rot is None else rot))
        return out


def graspnet_labels(cfg: GraspNetConfig, seeds: torch.Tensor, seed_instance: torch.Tensor,
                    grasps: dict[str, torch.Tensor], mask: torch.Tensor) -> dict[str, torch.Tensor]:
    """Seed labels from a batch's scene grasps (Panda poses, camera frame), in GraspNet's terms.

    Each valid grasp (not COL-colliding) yields one label point per depth d: the GraspNet grasp
    point ``tips - d * approach``, with its view (the template nearest to -approach), angle bin
    (the in-plane rotation about the approach, modulo 180 degrees) and width. A seed on an object
    takes the labels of the nearest label point within ``label_radius``. View-score targets are
    ``exp(-angle(view, -approach)^2 / 2 sigma^2)`` of the matched grasp; the tolerance target is
    the grasp affinity field of the release: the largest r <= 0.05 m (1 mm steps) for which at
    least 80 % of the label points within r share the seed label's (view, angle, depth).

    Returns:
        objectness (B, M) long (on an object, or labelled where ``cfg.objectness`` is 'graspable'); labelled (B, M) bool; view_target (B, M, V); view, angle, depth
        (B, M) long; width (B, M) the grasp's contact width (the store's contact_width); tolerance (B, M); rot (B, M, 3, 3) the matched template
        rotation at angle 0 (what stage 2 crops with in training).
    """
    from grasplab_core.gripper import TIP_DEPTH
    from scipy.spatial import cKDTree

    b, m, _ = seeds.shape
    views = torch.from_numpy(grasp_views(cfg.num_view)).to(seeds)
    depths = torch.tensor(cfg.hmax, dtype=seeds.dtype)
    out = {"objectness": (seed_instance > 0).long(), "labelled": torch.zeros(b, m, dtype=torch.bool),
           "view_target": torch.zeros(b, m, cfg.num_view), "view": torch.zeros(b, m, dtype=torch.long),
           "angle": torch.zeros(b, m, dtype=torch.long), "depth": torch.zeros(b, m, dtype=torch.long),
           "width": torch.zeros(b, m), "tolerance": torch.zeros(b, m),
           "rot": torch.eye(3).repeat(b, m, 1, 1)}
    sig = math.radians(cfg.view_sigma_deg)
    for i in range(b):
        keep = mask[i] & (grasps["col_label"][i] != 1)
        pose = grasps["cam_from_grasp"][i][keep].to(seeds)
        if not len(pose):
            continue
        a = pose[:, :3, 2]
        tips = pose[:, :3, 3] + TIP_DEPTH * a
        pts = tips[:, None] - depths[None, :, None] * a[:, None]  # (G, D, 3)
        cosv = (-a) @ views.T  # (G, V)
        vidx = cosv.argmax(-1)
        r_v = view_angle_to_matrix(-views[vidx], torch.zeros(len(vidx)))  # (G, 3, 3)
        closing = pose[:, :3, 0]
        theta = torch.atan2((r_v[:, :, 2] * closing).sum(-1), (r_v[:, :, 1] * closing).sum(-1)) % math.pi
        aidx = torch.round(theta / (math.pi / cfg.num_angle)).long() % cfg.num_angle
        g, d = len(pose), len(cfg.hmax)
        lp = pts.reshape(-1, 3).numpy()
        lv, la = vidx.repeat_interleave(d), aidx.repeat_interleave(d)
        ld = torch.arange(d).repeat(g)
        lg = torch.arange(g).repeat_interleave(d)
        tree = cKDTree(lp)
        dist, j = tree.query(seeds[i].detach().numpy(), distance_upper_bound=cfg.label_radius)
        hit = np.isfinite(dist) & (seed_instance[i].numpy() > 0)
        if cfg.label_depth == "floor" and hit.any():  # the deepest bin that keeps the fingertips at or above the grasp's
            gi = lg[torch.from_numpy(j[hit])]
            u = ((tips[gi] - seeds[i][torch.from_numpy(np.flatnonzero(hit))]) * a[gi]).sum(-1).numpy()
            floor = np.searchsorted(np.asarray(cfg.hmax), u + 1e-3, side="right") - 1  # -1: tips above the first bin
            j = j.copy()
            j[hit] = np.where(floor >= 0, gi.numpy() * d + np.maximum(floor, 0), j[hit])
            hit[np.flatnonzero(hit)[floor < 0]] = False
        if not hit.any():
            continue
        sel = torch.from_numpy(np.flatnonzero(hit))
        jj = torch.from_numpy(j[hit])
        # grasp affinity field of the used label points (the 64 nearest label points within 5 cm)
        key = ((lv * cfg.num_angle + la) * d + ld).numpy()
        q = jj.numpy()
        kk = min(64, len(lp))
        dd, nb = tree.query(lp[q], k=kk, distance_upper_bound=0.05)
        dd, nb = dd.reshape(len(q), kk), nb.reshape(len(q), kk)
        found = np.isfinite(dd)
        same = found & (key[np.minimum(nb, len(lp) - 1)] == key[q][:, None])
        radii = np.arange(0, 0.0501, 0.001)
        within = dd[:, None, :] <= radii[None, :, None] + 1e-12  # (P, R, K)
        count, good = within.sum(-1), (within & same[:, None, :]).sum(-1)
        ok = (count > 0) & (good >= 0.8 * count)
        tol = np.where(ok.any(1), radii[np.where(ok, np.arange(len(radii)), -1).max(1)], 0.0)
        gsel = lg[jj]
        out["labelled"][i, sel] = True
        out["view"][i, sel], out["angle"][i, sel], out["depth"][i, sel] = lv[jj], la[jj], ld[jj]
        out["width"][i, sel] = grasps["contact_width"][i][keep][gsel].float()
        out["tolerance"][i, sel] = torch.from_numpy(tol).float()
        if cfg.view_target == "all":  # every grasp with a label point within the radius of the seed
            near = tree.query_ball_point(seeds[i][sel].detach().numpy(), cfg.label_radius)
            owner = np.repeat(np.arange(len(sel)), [len(x) for x in near])
            cand = lg[torch.from_numpy(np.concatenate(near).astype(np.int64))]
            ang = torch.arccos(cosv[cand].clamp(-1, 1))
            tgt = torch.zeros(len(sel), cfg.num_view, dtype=ang.dtype)
            own = torch.from_numpy(owner)[:, None].expand(-1, cfg.num_view)
            tgt.scatter_reduce_(0, own, torch.exp(-ang ** 2 / (2 * sig ** 2)), "amax")
        else:
            ang = torch.arccos(cosv[gsel].clamp(-1, 1))
            tgt = torch.exp(-ang ** 2 / (2 * sig ** 2))
        out["view_target"][i, sel] = tgt.float()
        out["rot"][i, sel] = r_v[gsel].float()
    if cfg.objectness == "graspable":
        out["objectness"] = out["labelled"].long()
    return out


def graspnet_losses(pred: dict[str, torch.Tensor], lab: dict[str, torch.Tensor],
                    cfg: GraspNetConfig) -> dict[str, torch.Tensor]:
    """Eq. 4.2-4.6 with the config's weights (see :class:`GraspNetConfig`)."""
    f = nn.functional
    l_obj = f.cross_entropy(pred["objectness"].reshape(-1, 2), lab["objectness"].reshape(-1))
    on = lab["objectness"] > 0
    vl = f.mse_loss if cfg.view_loss == "mse" else f.smooth_l1_loss
    l_view = vl(pred["view_score"][on], lab["view_target"][on]) if on.any() else pred["view_score"].sum() * 0
    pos = lab["labelled"]
    if pos.any():
        d = lab["depth"][pos]
        a = lab["angle"][pos]
        rows = torch.arange(len(d))
        angle_logits = pred["angle_logits"][pos]  # (P, D, A)
        l_angle = f.cross_entropy(angle_logits[rows, d], a)
        score = pred["score"][pos][:, :, :]  # (P, D, A)
        target = torch.zeros_like(score[:, :, 0])
        target[rows, d] = 1.0
        l_score = f.smooth_l1_loss(score[rows, :, a], target)
        l_width = f.smooth_l1_loss(pred["width"][pos][rows, d, a] / 0.1, lab["width"][pos] / 0.1)
        tol_t = lab["tolerance"][pos]
        known = torch.isfinite(tol_t)  # GraspNet-1Billion roots without tolerance labels carry NaN
        l_tol = f.smooth_l1_loss(pred["tolerance"][pos][rows, d, a][known] / 0.05, tol_t[known] / 0.05) \
            if known.any() else pred["tolerance"].sum() * 0
    else:
        l_angle = l_score = l_width = l_tol = pred["score"].sum() * 0
    total = (cfg.w_obj * l_obj + cfg.w_view * l_view
             + cfg.w_op * (cfg.w_angle * l_angle + cfg.w_score * l_score + cfg.w_width * l_width)
             + cfg.w_tol * l_tol)
    return {"total": total, "objectness": l_obj, "view": l_view, "angle": l_angle, "score": l_score,
            "width": l_width, "tolerance": l_tol}


def heads_from_labels(cfg: GraspNetConfig, seeds: torch.Tensor, lab: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Stage-1/2 outputs that say exactly what :func:`graspnet_labels` says, for :func:`decode`: objectness
    logits +-10 on ``labelled``, the labelled view, one-hot angle logits at every depth, score 1 at the labelled
    depth (every angle), the label's width and the largest tolerance. Seeds (B, M, 3); what a perfectly
    trained GraspNet would output (``benchmarks/graspnet_label_oracle.py``, the round-trip test)."""
    b, m = seeds.shape[:2]
    d, a = len(cfg.hmax), cfg.num_angle
    score = torch.zeros(b, m, d, a)
    score.scatter_(2, lab["depth"][:, :, None, None].expand(b, m, 1, a), 1.0)
    return {"seeds": seeds, "top_view": lab["view"], "score": score,
            "objectness": torch.stack([(~lab["labelled"]).float(), lab["labelled"].float()], -1) * 10,
            "angle_logits": nn.functional.one_hot(lab["angle"], a).float()[:, :, None].repeat(1, 1, d, 1),
            "width": lab["width"][:, :, None, None].repeat(1, 1, d, a), "tolerance": torch.full((b, m, d, a), 0.05)}


@torch.no_grad()
def decode(model: GraspNet, pred: dict[str, torch.Tensor]) -> list[np.ndarray]:
    """Per batch item, (G, 17) GraspNet rows as released: best angle, best depth, width x 1.2,
    objectness-positive seeds only, score x tolerance / 0.05. With ``cfg.objectness`` 'graspable',
    every seed, its score also times its graspable probability."""
    cfg = model.cfg
    views = model.views[pred["top_view"]]  # (B, M, 3)
    a_cls = pred["angle_logits"].argmax(-1)  # (B, M, D)
    score = torch.gather(pred["score"], -1, a_cls[..., None])[..., 0]
    width = torch.gather(pred["width"], -1, a_cls[..., None])[..., 0]
    tol = torch.gather(pred["tolerance"], -1, a_cls[..., None])[..., 0]
    d_idx = score.argmax(-1)  # (B, M)
    pick = d_idx[..., None]
    s = torch.gather(score, -1, pick)[..., 0]
    w = (1.2 * torch.gather(width, -1, pick)[..., 0]).clamp(0, 0.1)
    t = torch.gather(tol, -1, pick)[..., 0]
    ang = torch.gather(a_cls, -1, pick)[..., 0].float() * (math.pi / cfg.num_angle)
    rot = view_angle_to_matrix(-views, ang)
    depth = torch.tensor(cfg.hmax, dtype=s.dtype)[d_idx]
    conf = s * t / 0.05
    if cfg.objectness == "graspable":
        keep = torch.ones_like(s, dtype=torch.bool)
        conf = conf * pred["objectness"].softmax(-1)[..., 1]
    else:
        keep = pred["objectness"].argmax(-1) == 1
    out = []
    for i in range(len(s)):
        k = keep[i]
        n = int(k.sum())
        rows = np.zeros((n, 17))
        rows[:, 0] = conf[i][k].numpy()
        rows[:, 1] = w[i][k].numpy()
        rows[:, 2] = 0.02
        rows[:, 3] = depth[i][k].numpy()
        rows[:, 4:13] = rot[i][k].reshape(n, 9).numpy()
        rows[:, 13:16] = pred["seeds"][i][k].numpy()
        rows[:, 16] = -1
        out.append(rows)
    return out
