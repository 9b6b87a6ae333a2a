"""Contact-GraspNet as the thesis and the reference specify it: heads, layer sizes, ADD-S over all ground
truth (eq. 4.14), the weighted width BCE, width bins and the inference fill rule (§4.1.2.3)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from grasplab_core import gripper as G
from grasplab_models.contact.net import (
    PRESETS,
    WIDTH_BIN_EDGES,
    WIDTH_BIN_WEIGHTS,
    ContactGraspNet,
    adds_distances,
    apply_opening,
    control_points,
    gram_schmidt_torch,
    losses,
    predict_view,
    width_bin_index,
    width_bin_values,
)


def test_the_thesis_preset_has_four_heads_of_two_convolutions_and_the_reference_layer_sizes():
    cfg = PRESETS["thesis"]
    assert cfg.mlps[1] == cfg.mlps[2] == ((64, 64, 128), (128, 128, 256), (128, 128, 256))
    assert cfg.mlps[0] == ((32, 32, 64), (64, 64, 128), (64, 96, 128))
    assert cfg.fp == ((256, 256), (256, 128), (128, 128, 128)) and (cfg.points, cfg.npoints[0]) == (20000, 2048)
    model = ContactGraspNet(replace(cfg, points=4096))
    heads = {"baseline_head": (3, 0.3), "approach_head": (3, 0.3), "width_head": (10, None), "confidence_head": (1, 0.5)}
    for name, (out, p) in heads.items():
        h = getattr(model, name)
        convs = [m for m in h if isinstance(m, torch.nn.Conv1d)]
        drops = [m for m in h if isinstance(m, torch.nn.Dropout)]
        assert [(c.in_channels, c.out_channels) for c in convs] == [(128, 128), (128, out)], name
        assert [d.p for d in drops] == ([] if p is None else [p]), name  # keep 0.7 / 0.7 / none / 0.5
        assert any(isinstance(m, torch.nn.BatchNorm1d) for m in h)
    assert not hasattr(model, "head") and not hasattr(model, "pre")  # the one shared head is gone
    # SA3's three scales end in 128 + 256 + 256 channels, as the reference's
    assert model.sas[2].out_channels == 640


def test_width_bins_are_the_reference_s_with_their_loss_weights_and_values():
    assert len(WIDTH_BIN_EDGES) == 11 and len(WIDTH_BIN_WEIGHTS) == 10
    w = torch.tensor([0.0, 0.00794, 0.00795, 0.0714, 0.0715, 0.08, 0.09, -0.01], dtype=torch.float64)
    assert width_bin_index(w, 10).tolist() == [0, 0, 1, 8, 9, 9, 9, 0]  # lo <= w < hi, clamped at the ends
    v = width_bin_values(10)
    np.testing.assert_allclose(v[:9], 0.5 * (np.array(WIDTH_BIN_EDGES[1:10]) + WIDTH_BIN_EDGES[:9]))
    assert v[9] == pytest.approx(0.075)  # the last bin is the full opening, capped at 0.08 - 0.005


def _grasps(n, rng):
    a, b = gram_schmidt_torch(torch.from_numpy(rng.normal(size=(n, 3))), torch.from_numpy(rng.normal(size=(n, 3))))
    c = torch.from_numpy(rng.normal(size=(n, 3)) * 0.1)
    w = torch.full((n,), 0.04, dtype=torch.float64)
    return c, a, b, w


def test_add_s_takes_the_nearest_of_all_ground_truth_grasps_and_their_twins_by_the_norm_of_the_5x3_difference(rng):
    c, a, b, w = _grasps(4, rng)
    gt = control_points(c, a, b, w)
    gt_sym = control_points(c, a, b, w, symmetric=True)
    # prediction 0 is ground truth 2 exactly, prediction 1 the twin of ground truth 3, prediction 2 ground
    # truth 1 moved by 1 cm (every control point moves 1 cm: the norm of the 5x3 difference is sqrt(5) cm)
    pred = torch.stack([gt[2], gt_sym[3], gt[1] + torch.tensor([0.01, 0.0, 0.0], dtype=torch.float64)])
    d = adds_distances(pred, gt, gt_sym)
    assert d[0].item() == pytest.approx(0.0, abs=1e-9) and d[1].item() == pytest.approx(0.0, abs=1e-9)
    assert d[2].item() == pytest.approx(math.sqrt(5) * 0.01, rel=1e-6)
    # brute force: the min over both sets of the Frobenius norm
    brute = torch.cdist(pred.reshape(3, 15), torch.cat([gt, gt_sym]).reshape(8, 15)).min(1).values
    torch.testing.assert_close(d, brute)


def _pred(b, m, rng, logit, width_bin):
    a, bb = gram_schmidt_torch(torch.from_numpy(rng.normal(size=(b, m, 3))), torch.from_numpy(rng.normal(size=(b, m, 3))))
    wl = torch.full((b, m, 10), -5.0, dtype=torch.float64)
    wl[..., width_bin] = 5.0
    return {"centres": torch.from_numpy(rng.normal(size=(b, m, 3)) * 0.1), "approach": a, "baseline": bb,
            "logit": torch.as_tensor(logit, dtype=torch.float64), "width_logits": wl}


def test_add_s_loss_is_confidence_weighted_over_positives_and_divided_by_their_number(rng):
    b, m = 2, 5
    logit = rng.normal(size=(b, m))
    pred = _pred(b, m, rng, logit, width_bin=4)
    pos = torch.tensor([[True, False, True, True, False], [False, True, False, False, False]])
    a_gt, b_gt = gram_schmidt_torch(torch.from_numpy(rng.normal(size=(b, m, 3))), torch.from_numpy(rng.normal(size=(b, m, 3))))
    label = {"positive": pos, "approach": a_gt, "baseline": b_gt,
             "width": torch.from_numpy(rng.uniform(0.0, 0.08, (b, m)))}
    cfg = PRESETS["cpu-small"]
    got = losses(pred, label, cfg)["adds"].item()
    # by hand: per positive centre, its prediction against every positive ground truth of its own view
    vals = width_bin_values(10)
    total = 0.0
    for i in range(b):
        idx = pos[i].nonzero()[:, 0]
        gw = torch.from_numpy(vals[width_bin_index(label["width"][i, idx], 10).numpy()])
        g = control_points(pred["centres"][i, idx], a_gt[i, idx], b_gt[i, idx], gw)
        gs = control_points(pred["centres"][i, idx], a_gt[i, idx], b_gt[i, idx], gw, symmetric=True)
        for j in idx.tolist():
            p = control_points(pred["centres"][i, j], pred["approach"][i, j], pred["baseline"][i, j],
                               torch.tensor(vals[4], dtype=torch.float64))
            dist = min(float((p - x).norm()) for x in torch.cat([g, gs]))
            total += 1 / (1 + math.exp(-logit[i, j])) * dist
    assert got == pytest.approx(total / int(pos.sum()), rel=1e-9)


def test_a_perfect_prediction_costs_no_add_s_and_the_width_bce_weighs_each_bin(rng):
    b, m = 1, 3
    pred = _pred(b, m, rng, np.zeros((b, m)), width_bin=2)
    label = {"positive": torch.ones(b, m, dtype=torch.bool), "approach": pred["approach"].clone(),
             "baseline": pred["baseline"].clone(), "width": torch.full((b, m), 0.02, dtype=torch.float64)}  # bin 2
    ls = losses(pred, label, PRESETS["cpu-small"])
    assert ls["adds"].item() == pytest.approx(0.0, abs=1e-9)
    # width logits 0 everywhere: every bin's BCE is log 2, whatever the target; the loss is their weighted mean
    pred["width_logits"] = torch.zeros(b, m, 10, dtype=torch.float64)
    w = np.asarray(WIDTH_BIN_WEIGHTS)
    assert losses(pred, label, PRESETS["cpu-small"])["width"].item() == pytest.approx(w.mean() * math.log(2))
    # one bin wrong by +/-3 logits: its weight alone scales the loss
    wl = torch.full((b, m, 10), -30.0, dtype=torch.float64)
    wl[..., 2] = 30.0
    wl[..., 7] = 3.0  # a false positive in bin 7
    pred["width_logits"] = wl
    bce7 = math.log1p(math.exp(3.0))
    assert losses(pred, label, PRESETS["cpu-small"])["width"].item() == pytest.approx(w[7] * bce7 / 10, rel=1e-6)


class _Fixed(torch.nn.Module):
    """A stand-in model: known confidences at known centres (the cloud's points themselves)."""

    def __init__(self, cfg, conf):
        super().__init__()
        self.cfg, self.conf = cfg, torch.as_tensor(conf, dtype=torch.float32)

    def forward(self, xyz, feats=None):
        m = len(self.conf)
        wl = torch.full((1, m, 10), -5.0)
        wl[..., 3] = 5.0
        return {"centres": xyz[:, :m], "logit": torch.logit(self.conf)[None], "width_logits": wl,
                "approach": torch.tensor([0.0, 0.0, 1.0]).expand(1, m, 3),
                "baseline": torch.tensor([1.0, 0.0, 0.0]).expand(1, m, 3)}


def test_inference_takes_fps_coverage_above_the_high_threshold_and_fills_up_from_the_low_one(rng):
    cfg = replace(PRESETS["cpu-small"], points=64)
    pts = rng.uniform(-0.1, 0.1, (64, 3)) + [0, 0, 0.8]
    conf = np.r_[np.full(5, 0.9), np.linspace(0.2, 0.22, 10), np.full(49, 0.05)]
    model = _Fixed(cfg, conf)
    g = predict_view(model, pts, n_grasps=12, s_high=0.5, s_low=0.19, seed=0)
    # the 5 above 0.5, then the best 7 of the 10 in (0.19, 0.5] by score; nothing below 0.19
    assert len(g["score"]) == 12 and (g["score"][:5] > 0.5).all()
    np.testing.assert_allclose(np.sort(g["score"][5:])[::-1], np.sort(conf[5:15])[::-1][:7], rtol=1e-6)
    g = predict_view(model, pts, n_grasps=2048, s_high=0.5, s_low=0.19, seed=0)
    assert len(g["score"]) == 15  # "fill up to 2048": all that pass the low threshold
    g = predict_view(model, pts, n_grasps=3, s_high=0.5, s_low=0.19, seed=0)
    assert len(g["score"]) == 3 and (g["score"] > 0.5).all()  # more than enough high ones: FPS picks 3 of them
    assert g["contact_width"] == pytest.approx(np.full(3, width_bin_values(10)[3]))
    assert g["opening"] == pytest.approx(np.minimum(g["contact_width"] + 0.005, G.MAX_OPENING))
    # the grasp sits at its contact: t = c + w/2 b - d a
    np.testing.assert_allclose(g["cam_from_grasp"][:, :3, 3],
                               g["contact"] + [g["contact_width"][0] / 2, 0, -G.PAD_DEPTH])


def test_the_written_opening_is_a_fixed_opening_the_reference_s_opening_or_the_contact_width():
    g = {"contact_width": np.array([0.02, 0.078]), "score": np.array([0.5, 0.6])}
    assert apply_opening(g, 0.08)["opening"].tolist() == [0.08, 0.08]
    assert apply_opening(g, "predicted")["opening"] == pytest.approx([0.025, 0.08])
    assert apply_opening(g, "contact")["opening"].tolist() == [0.02, 0.078]
    assert apply_opening(g, 0.08)["contact_width"].tolist() == [0.02, 0.078]
    with pytest.raises(ValueError, match="predicted"):
        apply_opening(g, "wide")
