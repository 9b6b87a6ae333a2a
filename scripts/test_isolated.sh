#!/usr/bin/env bash
# `make test-isolated`: each package named (default: models evaluation) installed alone beside core, from
# wheels built off the working tree, in a fresh venv with nothing else of grasplab, and its tests run there.
#
# The data only datagen writes is built first with the full venv (tests/datagen_fixtures.py) and read
# through GRASPLAB_TEST_FIXTURES, so no test imports datagen; tests marked needs("<other package>") are
# skipped with that reason and listed. Every third-party version comes from requirements.lock (pip -c), as in
# `make setup`: torch is its 2.13.0, the CPU wheel on disk.
set -euo pipefail
cd "$(dirname "$0")/.."
ISO=$(realpath -m "${ISO:-.venv-isolated}")
PYTHON=${PYTHON:-python3}
PACKAGES=("$@")
[ ${#PACKAGES[@]} -gt 0 ] || PACKAGES=(models evaluation)
# core's own tests run beside evaluation, which installs core with its meshes extra (models does not)
CORE_TESTS=(tests/core/test_gripper.py tests/core/test_store.py tests/core/test_docs.py tests/core/test_artefacts.py
            tests/core/test_graspnet_layout.py tests/core/test_scene_reader.py tests/core/test_config.py
            tests/core/test_cameras.py tests/core/test_parallel.py tests/core/test_migration.py
            tests/core/test_extras.py)

rm -rf "$ISO"
mkdir -p "$ISO"
echo "test-isolated: datagen-built test data -> $ISO/fixtures"
.venv/bin/python tests/datagen_fixtures.py "$ISO/fixtures" >/dev/null

# copy a package's tracked and untracked-but-not-ignored files (a wheel build writes build/ beside them)
copy() {
  mkdir -p "$ISO/src"
  git ls-files -z --cached --others --exclude-standard -- "packages/$1" \
    | while IFS= read -r -d '' f; do [ -e "$f" ] && printf '%s\0' "$f"; done \
    | tar -c --null -T - | tar -x -C "$ISO/src"
}

for pkg in "${PACKAGES[@]}"; do
  t0=$SECONDS
  venv="$ISO/$pkg"
  copy core
  copy "$pkg"
  "$PYTHON" -m venv "$venv"
  "$venv/bin/python" -m pip --disable-pip-version-check -q install -c requirements.lock \
    "$ISO/src/packages/core" "$ISO/src/packages/$pkg" pytest 2>&1 | grep -v "^WARNING: Location" || true
  # the venv holds core and this package only, installed from their wheels
  "$venv/bin/python" - "$pkg" <<'EOF'
import importlib.metadata as md
import importlib.util
import sys
from pathlib import Path

pkg = sys.argv[1]
ours = sorted(d.metadata["Name"] for d in md.distributions() if d.metadata["Name"].startswith("grasplab"))
assert ours == ["grasplab-core", f"grasplab-{pkg}"], f"test-isolated: {pkg}'s venv holds {ours}"
for other in {"datagen", "models", "evaluation"} - {pkg}:
    assert importlib.util.find_spec(f"grasplab_{other}") is None, f"test-isolated: grasplab_{other} imports"
for name in ("grasplab_core", f"grasplab_{pkg}"):
    where = Path(importlib.util.find_spec(name).origin)
    assert "site-packages" in where.parts, f"test-isolated: {name} comes from {where}, not from its wheel"
torch = importlib.util.find_spec("torch")
assert (torch is not None) == (pkg == "models"), f"test-isolated: torch in {pkg}'s venv: {torch}"
if torch is not None:
    assert md.version("torch") == "2.13.0+cpu", md.version("torch")
EOF
  echo "test-isolated: $pkg installed alone beside core in $((SECONDS - t0)) s; its tests:"
  tests=("tests/$pkg"); [ "$pkg" = evaluation ] && tests+=("${CORE_TESTS[@]}")
  GRASPLAB_TEST_FIXTURES="$ISO/fixtures" "$venv/bin/python" -m pytest -q -rs -p no:cacheprovider "${tests[@]}"
  echo "test-isolated: $pkg done in $((SECONDS - t0)) s"
done
