"""Collision-GraspNet (thesis §4.3): is this grasp pose colliding with the (partially observed) scene?

**Faithful** (:class:`CollisionGraspNet`): one sample = the scene cloud (20000 points) plus the
fork gripper's cloud (2000 points, farthest point sampled) moved into the proposed pose, with one
extra channel (1 gripper, 0 scene); MSG set-abstraction layers, a global layer, FC 512-256-1 with
dropout 0.4, a logit (BCE, eq. 4.30). Every proposal re-encodes the whole scene.

**Fast** (:class:`CollisionQueryNet`, beyond the thesis): the scene is shared by all proposals of
a view; each proposal gathers only the scene points nearest four anchors of the gripper (grasp
centre, both fingers, palm; ``k / 4`` each), moved into the gripper frame (where collision is a
fixed geometric question), and runs a small PointNet on them. Thousands of proposals are one
batched tensor.

Points are centred on the grasp centre (the point between the finger pads) in both.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import torch
from grasplab_core.config import Config, Presets
from torch import nn

from grasplab_models.ops.pointnet2 import (
    SetAbstractionMSG,
    _fast_inference,
    _folded,
    grouped_mlp_max,
    knn,
    points_in_frames,
)


@dataclass(frozen=True)
class SALayer(Config):
    """One MSG set-abstraction layer."""

    npoint: int
    radii: tuple[float, ...]
    nsamples: tuple[int, ...]
    mlps: tuple[tuple[int, ...], ...]


_MLP1 = ((32, 32, 64), (64, 64, 128), (64, 96, 128))
_MLP2 = ((64, 64, 128), (128, 128, 256), (128, 128, 256))


@dataclass(frozen=True)
class CollisionNetConfig(Config):
    """Architecture and training constants of one preset (thesis §4.3.2, §5.3.1, Tables 5.4-5.6)."""

    name: str = "cgn-baseline"
    model: Literal["faithful", "fast"] = "faithful"
    scene_points: int = 20000
    gripper_points: int = 2000
    layers: tuple[SALayer, ...] = (
        SALayer(512, (0.1, 0.2, 0.4), (16, 32, 128), _MLP1),
        SALayer(128, (0.2, 0.4, 0.8), (32, 64, 128), _MLP2),
    )
    global_mlp: tuple[int, ...] = (256, 512, 1024)
    fc: tuple[int, ...] = (512, 256)
    dropout: float = 0.4
    batch: int = 12
    lr: float = 1e-3
    decay: float = 0.7
    decay_samples: int = 20000
    cosine: bool = False
    cosine_min: float = 0.05
    # fast model
    k_neighbours: int = 64
    fast_mlp: tuple[int, ...] = (32, 64, 128)
    fast_fc: tuple[int, ...] = (64,)
    anchors: Literal["4", "hand"] = "4"  # fast model: the anchor set (:data:`ANCHOR_SETS`)
    camera_feature: bool = False  # fast model: the camera's position in the hand frame enters the head
    extra: dict = field(default_factory=dict, compare=False)


def _set(cfg: CollisionNetConfig, name: str, npoints: tuple[int, int] | None = None,
         radii: tuple[tuple[float, ...], tuple[float, ...]] | None = None, **kw: object) -> CollisionNetConfig:
    layers = list(cfg.layers)
    if npoints:
        layers = [replace(layer, npoint=p) for layer, p in zip(layers, npoints, strict=True)]
    if radii:
        layers = [replace(layer, radii=r) for layer, r in zip(layers, radii, strict=True)]
    return replace(cfg, name=name, layers=tuple(layers), **kw)


CGN_LARGER_SA1_RADII = (0.01, 0.02, 0.04)
"""cgn-larger's first-layer radii. Table 5.6 prints [0.01, 0.02, 0.4]; the thesis' own discussion
(§5.3.1.3: "the lowest radius set to 0.01 m ... and the biggest one to 0.16") and the table's other
triples ([0.02, 0.04, 0.08], [0.04, 0.08, 0.16]: each radius doubles, each layer doubles) make 0.4 a
typo for 0.04 (a 0.4 m ball would hold the whole scene). This project uses 0.04."""

_B = CollisionNetConfig()
_PR = _set(_B, "cgn-pts-up-rad-down", (1024, 256), ((0.05, 0.1, 0.2), (0.1, 0.2, 0.4)))
_PRR = _set(_B, "cgn-pts-up-rad-downdown", (1024, 256), ((0.025, 0.05, 0.1), (0.05, 0.1, 0.2)))
PRESETS: Presets[CollisionNetConfig] = Presets("Collision-GraspNet", {c.name: c for c in [
    _B,
    _set(_B, "cgn-pts-up", (1024, 256)),
    _set(_B, "cgn-rad-down", None, ((0.05, 0.1, 0.2), (0.1, 0.2, 0.4))),
    _PR,
    replace(_PR, name="cgn-lr-up", lr=0.002),
    replace(_PR, name="cgn-decay-up", decay=0.9),
    _PRR,
    replace(_PRR, name="cgn-lr-up-decay-up", lr=0.002, decay=0.9),
    replace(_PRR, name="cgn-lr-cosine", lr=0.002, cosine=True, cosine_min=0.05),
    replace(_B, name="cgn-larger", lr=0.002, layers=(
        SALayer(1024, CGN_LARGER_SA1_RADII, (8, 16, 128), ((16, 16, 32), (32, 32, 64), (32, 48, 64))),
        SALayer(512, (0.02, 0.04, 0.08), (16, 32, 128), _MLP1),
        SALayer(128, (0.04, 0.08, 0.16), (32, 64, 128), _MLP2),
    )),
    # small presets that train to a useful accuracy on this 2-core CPU in minutes
    CollisionNetConfig(name="cpu-small", scene_points=2048, gripper_points=256, layers=(
        SALayer(256, (0.02, 0.04, 0.08), (8, 16, 32), ((16, 16, 32), (16, 32, 32), (32, 32, 64))),
        SALayer(64, (0.04, 0.08, 0.16), (16, 16, 32), ((32, 32, 64), (32, 64, 64), (64, 64, 96))),
    ), global_mlp=(128, 256), fc=(128, 64), dropout=0.4, batch=12, lr=2e-3, decay=0.9),
    CollisionNetConfig(name="cpu-small-fast", model="fast", scene_points=20000, batch=64, lr=2e-3, decay=0.9,
                       k_neighbours=64, fast_mlp=(32, 64, 128), fast_fc=(64,)),
]})
"""The ten thesis variants (Tables 5.4-5.6; 'cgn-baseline' is §4.3's default) and CPU presets."""


def _fc(channels: list[int], dropout: float) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(channels[:-1], channels[1:], strict=True):
        layers += [nn.Linear(a, b), nn.BatchNorm1d(b), nn.ReLU(inplace=True), nn.Dropout(dropout)]
    return nn.Sequential(*layers)


class CollisionGraspNet(nn.Module):
    """The faithful model: (B, N + G, 3) points and (B, N + G, 1) gripper flags -> (B,) logits."""

    def __init__(self, cfg: CollisionNetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        sas, c = [], 1
        for layer in cfg.layers:
            sa = SetAbstractionMSG(layer.npoint, list(layer.radii), list(layer.nsamples), c, [list(m) for m in layer.mlps])
            sas.append(sa)
            c = sa.out_channels
        self.sas = nn.ModuleList(sas)
        self.global_sa = SetAbstractionMSG(None, [], [], c, [list(cfg.global_mlp)])
        self.head = nn.Sequential(_fc([cfg.global_mlp[-1], *cfg.fc], cfg.dropout), nn.Linear(cfg.fc[-1], 1))

    def forward(self, xyz: torch.Tensor, flags: torch.Tensor) -> torch.Tensor:
        f = flags
        for sa in self.sas:
            xyz, f = sa(xyz, f)
        _, g = self.global_sa(xyz, f)
        return self.head(g[:, 0])[:, 0]


class CollisionQueryNet(nn.Module):
    """The fast model: gripper-frame neighbourhoods (P, k, 3) -> (P,) logits."""

    def __init__(self, cfg: CollisionNetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        ch = [3, *cfg.fast_mlp]
        layers: list[nn.Module] = []
        for a, b in zip(ch[:-1], ch[1:], strict=True):
            layers += [nn.Conv1d(a, b, 1, bias=False), nn.BatchNorm1d(b), nn.ReLU(inplace=True)]
        self.point_mlp = nn.Sequential(*layers)
        c = cfg.fast_mlp[-1] + (3 if cfg.camera_feature else 0)
        self.head = nn.Sequential(_fc([c, *cfg.fast_fc], cfg.dropout), nn.Linear(cfg.fast_fc[-1], 1))

    def forward(self, local: torch.Tensor, camera: torch.Tensor | None = None) -> torch.Tensor:
        """(P, k, 3) hand-frame neighbourhoods (+ (P, 3) the camera in the hand frame, m, for
        ``camera_feature`` models) -> (P,) logits."""
        layers = _folded(self.point_mlp) if _fast_inference(self) else None
        if layers is not None:  # inference: BN folded, channels-last, cache-sized chunks (same outputs to rounding)
            w1, b1 = layers[0]
            f = grouped_mlp_max([(w1 / 0.1, b1), *layers[1:]], local)
        else:
            f = self.point_mlp(local.transpose(1, 2) / 0.1).amax(-1)
        if self.cfg.camera_feature:
            if camera is None:
                raise ValueError("this model takes the camera's position in the hand frame (camera_feature)")
            f = torch.cat([f, camera.to(f)], 1)
        return self.head(f)[:, 0]


def build_model(cfg: CollisionNetConfig) -> nn.Module:
    return CollisionQueryNet(cfg) if cfg.model == "fast" else CollisionGraspNet(cfg)


# --- inputs -----------------------------------------------------------------------------------------

_GRIPPER_CACHE: dict[int, np.ndarray] = {}


def gripper_cloud(n: int) -> np.ndarray:
    """(n, 3) fork gripper points (farthest point sampled), hand frame."""
    if n not in _GRIPPER_CACHE:
        from grasplab_core.gripper import gripper_points

        _GRIPPER_CACHE[n] = np.asarray(gripper_points(n), np.float32)
    return _GRIPPER_CACHE[n]


ANCHORS = np.array([[0.0, 0.0, 0.1034], [0.045, 0.0, 0.085], [-0.045, 0.0, 0.085], [0.0, 0.0, 0.045]],
                   np.float32)
"""Hand-frame points the fast model gathers scene points around: grasp centre, both fingers, palm."""

HAND_ANCHORS = np.array([[0.0, 0.0, 0.1034],  # between the finger pads
                         [0.05, 0.0, 0.105], [-0.05, 0.0, 0.105],  # finger tips
                         [0.05, 0.0, 0.07], [-0.05, 0.0, 0.07],  # finger bases
                         [0.0, 0.0, 0.075],  # between the fingers, near the palm
                         [0.0, 0.0, 0.045], [0.08, 0.0, 0.04], [-0.08, 0.0, 0.04],  # palm centre and ends
                         [0.0, 0.0, 0.01]], np.float32)  # the hand's back
"""Ten anchors over the whole Panda hand (fingers 0.058-0.112 m deep at x = +-0.04-0.06, the hand body
about x in [-0.1, 0.1], z in [0, 0.066]), for the ``anchors='hand'`` fast presets."""

ANCHOR_SETS = {"4": ANCHORS, "hand": HAND_ANCHORS}
"""The fast model's anchor sets by name (``CollisionNetConfig.anchors``)."""


def anchor_points(cam_from_grasp: torch.Tensor, anchors: np.ndarray = ANCHORS) -> torch.Tensor:
    """(P, A, 3) the anchors (default :data:`ANCHORS`) of each pose, camera frame."""
    a = torch.from_numpy(anchors).to(cam_from_grasp)
    return a[None] @ cam_from_grasp[:, :3, :3].transpose(1, 2) + cam_from_grasp[:, None, :3, 3]


def camera_in_hand(cam_from_grasp: torch.Tensor) -> torch.Tensor:
    """(P, 3) the camera's origin in each pose's hand frame, ``-R^T t``, m."""
    return -(cam_from_grasp[:, None, :3, 3] @ cam_from_grasp[:, :3, :3])[:, 0]


def grasp_centre(cam_from_grasp: torch.Tensor) -> torch.Tensor:
    """(P, 3) the point between the finger pads of (P, 4, 4) poses."""
    from grasplab_core.gripper import PAD_DEPTH

    return cam_from_grasp[:, :3, 3] + PAD_DEPTH * cam_from_grasp[:, :3, 2]


def faithful_inputs(scene: torch.Tensor, cam_from_grasp: torch.Tensor, n_gripper: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Scene (B, N, 3) + gripper clouds in the poses (B, 4, 4) -> points (B, N + G, 3) centred, flags (B, N + G, 1)."""
    g = torch.from_numpy(gripper_cloud(n_gripper)).to(scene)
    rot, t = cam_from_grasp[:, :3, :3].to(scene), cam_from_grasp[:, :3, 3].to(scene)
    grip = g[None] @ rot.transpose(1, 2) + t[:, None]
    c = grasp_centre(cam_from_grasp.to(scene))[:, None]
    xyz = torch.cat([scene - c, grip - c], 1)
    flags = torch.cat([scene.new_zeros(*scene.shape[:2], 1), scene.new_ones(grip.shape[0], grip.shape[1], 1)], 1)
    return xyz, flags


def query_inputs(scene: torch.Tensor, cam_from_grasp: torch.Tensor, k: int, chunk: int = 1024,
                 anchors: np.ndarray = ANCHORS) -> torch.Tensor:
    """``k / A`` scene points (N, 3) nearest each of the A gripper anchors (default the 4 of
    :data:`ANCHORS`), in the gripper frame: (P, k, 3).

    ``scene`` is (N, 3) shared by all poses, or (P, N, 3) one per pose.
    """
    poses = cam_from_grasp.to(scene)
    per = max(1, k // len(anchors))
    out = []
    for s in range(0, len(poses), chunk):
        p = poses[s:s + chunk]
        sc = scene if scene.dim() == 2 else scene[s:s + chunk]
        anc = anchor_points(p, anchors)  # (p, A, 3)
        if sc.dim() == 2:
            d = torch.cdist(anc.reshape(-1, 3), sc).reshape(len(p), len(anchors), -1)
            idx = torch.topk(d, min(per, sc.shape[0]), dim=2, largest=False).indices.reshape(len(p), -1)
            pts = sc[idx]
        else:
            d = torch.cdist(anc, sc)  # (p, A, N)
            idx = torch.topk(d, min(per, sc.shape[1]), dim=2, largest=False).indices.reshape(len(p), -1)
            pts = torch.gather(sc, 1, idx[..., None].expand(-1, -1, 3))
        out.append((pts - p[:, None, :3, 3]) @ p[:, :3, :3])  # R^T (x - t), hand frame
    return torch.cat(out) if out else scene.new_zeros(0, k, 3)


@torch.no_grad()
def classify(model: nn.Module, scene: np.ndarray, cam_from_grasp: np.ndarray, batch: int = 512) -> np.ndarray:
    """(P,) collision probabilities of proposals (P, 4, 4) against one view's scene points (N, 3)."""
    model.eval()
    cfg: CollisionNetConfig = model.cfg
    s = torch.from_numpy(np.asarray(scene, np.float32))
    poses = torch.from_numpy(np.asarray(cam_from_grasp, np.float32))
    if cfg.model == "fast":
        # the k / 4 nearest scene points of every anchor of every pose at once (an exact grid kNN),
        # moved into each pose's frame in the same pass
        anchors = ANCHOR_SETS[cfg.anchors]
        per = min(max(1, cfg.k_neighbours // len(anchors)), len(s))
        anc = anchor_points(poses, anchors).numpy().reshape(-1, 3)
        idx = knn(s.numpy(), anc, per).reshape(len(poses), -1)
        local = torch.from_numpy(points_in_frames(s.numpy(), idx, poses.numpy()))
        cam = camera_in_hand(poses) if cfg.camera_feature else None
        out = [torch.sigmoid(model(local[i:i + batch], None if cam is None else cam[i:i + batch]))
               for i in range(0, len(poses), batch)]
    else:
        n = cfg.scene_points
        rng = np.random.default_rng(0)
        pick = torch.from_numpy(rng.choice(len(s), n, replace=len(s) < n))
        sc = s[pick]
        out = []
        for i in range(0, len(poses), cfg.batch):
            p = poses[i:i + cfg.batch]
            xyz, flags = faithful_inputs(sc[None].expand(len(p), -1, -1), p, cfg.gripper_points)
            out.append(torch.sigmoid(model(xyz, flags)))
    return torch.cat(out).numpy() if out else np.zeros(0)
