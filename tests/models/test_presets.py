"""The ten Collision-GraspNet presets against Tables 5.4-5.6 and §4.3.3, transcribed here by hand."""

from __future__ import annotations

import pytest
from grasplab_models.collision.net import PRESETS

# §4.3.3: the default (CGN-baseline): SA1 512 points, radii [0.1, 0.2, 0.4], samples 16, 32, 128;
# SA2 128 points, radii [0.2, 0.4, 0.8], samples 32, 64, 128; lr 0.001, decay 0.7 per 20000 samples,
# batch 12, dropout 0.4, FC 512-256-1, 20000 scene + 2000 gripper points.
MLP1 = ((32, 32, 64), (64, 64, 128), (64, 96, 128))
MLP2 = ((64, 64, 128), (128, 128, 256), (128, 128, 256))
BASE = {"npoints": (512, 128), "radii": ((0.1, 0.2, 0.4), (0.2, 0.4, 0.8)), "nsamples": ((16, 32, 128), (32, 64, 128)),
        "mlps": (MLP1, MLP2), "lr": 0.001, "decay": 0.7, "cosine": False}
PTS_UP = {"npoints": (1024, 256)}
RAD_DOWN = {"radii": ((0.05, 0.1, 0.2), (0.1, 0.2, 0.4))}
RAD_DOWNDOWN = {"radii": ((0.025, 0.05, 0.1), (0.05, 0.1, 0.2))}
TABLES = {
    "cgn-baseline": {},
    # Table 5.4
    "cgn-pts-up": PTS_UP,
    "cgn-rad-down": RAD_DOWN,
    "cgn-pts-up-rad-down": {**PTS_UP, **RAD_DOWN},
    # Table 5.5
    "cgn-lr-up": {**PTS_UP, **RAD_DOWN, "lr": 0.002},
    "cgn-decay-up": {**PTS_UP, **RAD_DOWN, "decay": 0.9},
    "cgn-pts-up-rad-downdown": {**PTS_UP, **RAD_DOWNDOWN},
    # Table 5.6
    "cgn-lr-up-decay-up": {**PTS_UP, **RAD_DOWNDOWN, "lr": 0.002, "decay": 0.9},
    "cgn-lr-cosine": {**PTS_UP, **RAD_DOWNDOWN, "lr": 0.002, "cosine": True},
    # SA1 radii printed [0.01, 0.02, 0.4]: 0.4 read as 0.04 (grasplab_models.collision.net.CGN_LARGER_SA1_RADII)
    "cgn-larger": {"npoints": (1024, 512, 128), "radii": ((0.01, 0.02, 0.04), (0.02, 0.04, 0.08), (0.04, 0.08, 0.16)),
                   "nsamples": ((8, 16, 128), (16, 32, 128), (32, 64, 128)),
                   "mlps": (((16, 16, 32), (32, 32, 64), (32, 48, 64)), MLP1, MLP2), "lr": 0.002},
}


@pytest.mark.parametrize("name", list(TABLES))
def test_each_thesis_preset_has_exactly_the_values_of_tables_5_4_to_5_6(name):
    want = {**BASE, **TABLES[name]}
    cfg = PRESETS[name]
    got = {"npoints": tuple(la.npoint for la in cfg.layers), "radii": tuple(la.radii for la in cfg.layers),
           "nsamples": tuple(la.nsamples for la in cfg.layers), "mlps": tuple(la.mlps for la in cfg.layers),
           "lr": cfg.lr, "decay": cfg.decay, "cosine": cfg.cosine}
    assert got == want
    # what every thesis preset shares (§4.3.3, §5.3.1.1)
    assert (cfg.model, cfg.scene_points, cfg.gripper_points, cfg.batch) == ("faithful", 20000, 2000, 12)
    assert (cfg.decay_samples, cfg.dropout, cfg.fc) == (20000, 0.4, (512, 256))
    if cfg.cosine:
        assert cfg.cosine_min == 0.05  # "min learning rate: 5%"


def test_the_preset_list_is_the_ten_of_the_thesis_plus_the_two_cpu_presets():
    assert set(PRESETS) == set(TABLES) | {"cpu-small", "cpu-small-fast"}
