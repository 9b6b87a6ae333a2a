"""Print the third-party requirements of the four packages (their pyproject.toml dependencies and the
extras core is installed with), one per line: what a Docker dependencies layer installs before any source.

    python scripts/dependencies.py [REPO_ROOT] > requirements.txt
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("core", "datagen", "models", "evaluation")


def requirements(root: Path = ROOT) -> list[str]:
    """Sorted, de-duplicated requirement strings; grasplab's own packages become the extras they ask of core."""
    projects = {p: tomllib.loads((root / "packages" / p / "pyproject.toml").read_text())["project"] for p in PACKAGES}
    out, core_extras = set(), set()
    for proj in projects.values():
        for req in proj.get("dependencies", []):
            m = re.match(r"grasplab-core(\[([^\]]*)\])?", req)
            if m:
                core_extras.update(x.strip() for x in (m.group(2) or "").split(",") if x.strip())
            elif not req.startswith("grasplab-"):
                out.add(req)
    extras = projects["core"].get("optional-dependencies", {})
    for name in sorted(core_extras):
        out.update(extras[name])
    return sorted(out, key=str.lower)


if __name__ == "__main__":
    sys.stdout.write("".join(f"{r}\n" for r in requirements(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT)))
