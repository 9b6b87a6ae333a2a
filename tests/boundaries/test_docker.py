"""The Docker images: dependencies installed from the pyproject files before any source, a test stage."""

import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))


def test_the_dependencies_layer_lists_every_third_party_requirement_of_every_package():
    from dependencies import PACKAGES, requirements

    reqs = set(requirements(ROOT))
    for p in PACKAGES:
        for req in tomllib.loads((ROOT / "packages" / p / "pyproject.toml").read_text())["project"]["dependencies"]:
            assert req.startswith("grasplab-") or req in reqs, (p, req)
    assert not any(r.startswith("grasplab") for r in reqs)
    assert "dask[distributed]>=2024.1" in reqs  # the extra core is installed with (grasplab-core[parallel])


@pytest.mark.parametrize("image", ["Dockerfile.cpu", "Dockerfile.cuda"])
def test_sources_come_after_the_dependencies_and_a_test_stage_runs_the_suite(image):
    text = (ROOT / "docker" / image).read_text()
    stages = re.findall(r"^FROM \S+ AS (\w+)$", text, re.M)
    assert stages == ["base", "deps", "app", "test"]
    deps = text[text.index("AS deps"):text.index("AS app")]
    assert "COPY . ." not in deps and all(f"packages/{p}/pyproject.toml" in deps
                                          for p in ("core", "datagen", "models", "evaluation"))
    assert "COPY . ." in text[text.index("AS app"):text.index("AS test")]
    assert text.rstrip().endswith("RUN make test")


@pytest.mark.parametrize("image", ["Dockerfile.cpu", "Dockerfile.cuda"])
def test_the_images_install_at_the_versions_of_the_lock(image):
    from lock import TORCH

    text = (ROOT / "docker" / image).read_text()
    deps = text[text.index("AS deps"):text.index("AS app")]
    assert re.search(r"^COPY .*requirements\.lock.* /tmp/deps/$", deps, re.M)
    installs = re.findall(r"pip install [^\n]*", text)
    assert len(installs) == 3 and all("-c " in i and "requirements.lock" in i for i in installs[1:]), installs
    assert f'"{TORCH}"' in installs[0] and ("-c /tmp/deps/requirements.lock" in installs[0] or "--no-deps" in installs[0])
