"""grasplab_core.config: validated frozen configs, preset registries with "did you mean"; recipe profiles in one file."""

import json
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pytest
from grasplab_core.config import Config, ConfigError, Presets, UnknownPreset, option
from grasplab_core.errors import OptionError

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Layer(Config):
    npoint: int
    radii: tuple[float, ...]


@dataclass(frozen=True, kw_only=True)
class Run(Config):
    variant: Literal["fork01", "col"] = "fork01"
    library: str = option(doc="a folder")
    scenes: int = option(10, ge=1)
    extents: tuple[float, float, float] = (0.6, 0.6, 0.6)
    limit: int | None = option(None, ge=1)
    share: float = option(0.5, gt=0, le=1)
    layers: tuple[Layer, ...] = (Layer(4, (0.1, 0.2)),)
    physics: dict[str, float] = option(default_factory=dict)

    def check(self) -> None:
        if self.variant == "col" and self.scenes < 2:
            raise ConfigError("col needs two scenes")


def test_json_values_come_back_as_the_declared_types_and_round_trip():
    r = Run.from_dict({"library": "lib", "extents": [1, 2, 3], "share": 1, "layers": [{"npoint": 8, "radii": [1, 2]}],
                       "physics": {"mu": 1}})
    assert r.extents == (1.0, 2.0, 3.0) and isinstance(r.extents[0], float)
    assert r.layers == (Layer(8, (1.0, 2.0)),) and r.physics == {"mu": 1.0}
    back = Run.from_dict(json.loads(json.dumps(r.to_dict())))
    assert back == r and back.digest() == r.digest()
    assert r.replace(scenes=3).digest() != r.digest()


@pytest.mark.parametrize(("changes", "message"), [
    ({"scenes": 0}, r"Run\.scenes: 0 must be >= 1"),
    ({"share": 1.5}, r"Run\.share: 1\.5 must be <= 1"),
    ({"variant": "cl"}, r"'cl' is not one of 'fork01', 'col'; did you mean 'col'\?"),
    ({"library": 3}, r"Run\.library: expected a string, got 3"),
    ({"extents": [1, 2]}, r"Run\.extents: expected 3 values, got 2"),
    ({"limit": 0}, r"Run\.limit: 0 must be >= 1"),
    ({"scenes": 2.5}, r"Run\.scenes: expected an integer, got 2\.5"),
    ({"variant": "col", "scenes": 1}, "col needs two scenes"),
    ({"sceens": 3}, r"unknown key 'sceens'; did you mean 'scenes'\?"),
])
def test_a_bad_value_is_refused_in_one_line_naming_the_field(changes, message):
    with pytest.raises(ConfigError, match=message) as e:
        Run.from_dict({"library": "lib", **changes})
    assert "\n" not in str(e.value)
    assert isinstance(e.value, OptionError) and isinstance(e.value, ValueError)  # exit 2; caught as a bad value


def test_replace_validates_again_and_a_missing_key_is_named():
    with pytest.raises(ConfigError, match="must be >= 1"):
        Run(library="x").replace(scenes=0)
    with pytest.raises(ConfigError, match="Run: missing library"):
        Run.from_dict({})


def test_save_writes_the_json_form_atomically(tmp_path):
    r = Run(library="x")
    p = r.save(tmp_path / "config.json")
    assert Run.from_dict(json.loads(p.read_text())) == r
    assert [q.name for q in tmp_path.iterdir()] == ["config.json"]  # no temporary file left


def test_an_unknown_preset_names_the_closest_and_the_list():
    p = Presets("Test", {"cpu-small": 1, "thesis": 2})
    with pytest.raises(UnknownPreset, match=r"unknown Test preset 'cpu-smal'; did you mean 'cpu-small'\? "
                                            r"\(presets: cpu-small, thesis\)"):
        p["cpu-smal"]
    with pytest.raises(KeyError):  # still a mapping's missing key
        p["nothing-like-it"]
    with pytest.raises(ValueError, match="defined twice"):
        p.add("thesis", 3)


@pytest.mark.needs("models")
def test_every_model_preset_is_a_validated_config_that_round_trips_and_typos_are_answered():
    from grasplab_models.collision.net import ANCHOR_SETS, CollisionNetConfig
    from grasplab_models.collision.net import PRESETS as COLLISION
    from grasplab_models.contact.net import PRESETS as CONTACT
    from grasplab_models.contact.net import ContactNetConfig
    from grasplab_models.graspnet.net import PRESETS as GRASPNET
    from grasplab_models.graspnet.net import GraspNetConfig
    from grasplab_models.runs import resolve_preset

    for presets, cls in ((CONTACT, ContactNetConfig), (COLLISION, CollisionNetConfig), (GRASPNET, GraspNetConfig)):
        for name, cfg in presets.items():
            assert cfg.name == name
            assert cls.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(OptionError, match=r"--preset cgn-lr-cosin: unknown Collision-GraspNet preset 'cgn-lr-cosin'; "
                                          r"did you mean 'cgn-lr-cosine'\?"):
        resolve_preset("cgn-lr-cosin", COLLISION, CollisionNetConfig, "Collision-GraspNet")
    with pytest.raises(ConfigError, match="anchors"):
        COLLISION["cpu-small-fast"].replace(anchors="hnd")
    assert {a for a in ANCHOR_SETS} == {"4", "hand"}
    with pytest.raises(ConfigError, match=r"ContactNetConfig\.frame: 'plain' is not one of 'camera', 'plane'"):
        CONTACT["cpu"].replace(frame="plain")


def test_recipe_profiles_are_defined_once_in_pipelines_profiles_sh():
    for recipe in ("reproduce_baseline.sh", "reproduce_curvature.sh", "reproduce_collision.sh"):
        text = (ROOT / "pipelines" / recipe).read_text()
        assert 'source "$(dirname "$0")/profiles.sh"' in text and 'case "$PROFILE"' not in text, recipe
    script = ('source pipelines/profiles.sh; for r in grasp collision; do for p in smoke cpu full; do '
              'profile $r $p; echo "$r $p $LIMIT $GRASPS $VIEWS"; done; done')
    out = subprocess.run(["bash", "-c", script], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    rows = [line.split() for line in out.splitlines()]
    assert len(rows) == 6 and all(len(r) == 5 for r in rows)
    assert rows[2] == ["grasp", "full", "0", "2000", "4"] and rows[3] == ["collision", "smoke", "6", "32", "1"]
    bad = subprocess.run(["bash", "-c", "source pipelines/profiles.sh; profile grasp smok"], cwd=ROOT,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and re.search(r"unknown PROFILE 'smok' .*smoke, cpu or full", bad.stderr)
