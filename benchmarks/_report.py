"""Provenance for every committed report: one helper, used by each benchmark and recipe script.

A report under ``reports/`` is only worth committing if a reader can tell what made it. Every JSON
written through :func:`write_report` carries a ``provenance`` block:

* ``commit``: ``git rev-parse HEAD``, whether the work tree had uncommitted changes and which files;
* ``cpu_model``, ``cpu_simd`` (the CPU's vector extensions among :data:`SIMD`: physics labels differ
  between CPUs with and without AVX-512, checkpoints/README.md), ``cores`` (logical CPUs this process
  may use) and ``load_average_at_start`` (the 1/5/15-minute load when this module was first imported,
  i.e. before the benchmark ran);
* ``command``: the command line that made the report, and the UTC time it finished;
* ``python`` and the versions of the main libraries that are importable.

The file is written atomically (temporary name, then rename), so a killed benchmark never leaves a
half-written report.
"""

from __future__ import annotations

import json
import os
import platform
import shlex
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

_LOAD_AT_START = os.getloadavg()
_T0 = time.time()


def _git(*args: str) -> str | None:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` (or ``platform.processor()``)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


SIMD = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl", "avx512dq", "avx512cd", "avx512_vnni",
        "avx512_bf16", "amx_tile", "asimd", "sve")


def cpu_simd(cpuinfo: str | Path = "/proc/cpuinfo") -> list[str]:
    """The vector extensions of :data:`SIMD` (in its order) that ``cpuinfo`` lists for the first CPU: its
    ``flags`` line (x86) or ``Features`` line (Arm); empty where the file is unreadable or has neither."""
    try:
        for line in Path(cpuinfo).read_text().splitlines():
            if line.startswith(("flags", "Features")):
                have = set(line.split(":", 1)[1].split())
                return [f for f in SIMD if f in have]
    except OSError:
        pass
    return []


def provenance(command: list[str] | None = None) -> dict[str, Any]:
    """The provenance block of a report (see the module docstring)."""
    versions = {}
    for mod in ("numpy", "torch", "pybullet", "open3d", "trimesh", "zarr", "fcl"):
        m = sys.modules.get(mod)
        if m is not None:
            versions[mod] = getattr(m, "__version__", "?")
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "commit": _git("rev-parse", "HEAD"),
        "dirty": bool(status) if status is not None else None,
        # a shared work tree: name the uncommitted files, so a reader sees whether they touch the benchmark
        "uncommitted_files": sorted(line.split(None, 1)[1] for line in status.splitlines())[:50] if status else [],
        "cpu_model": cpu_model(),
        "cpu_simd": cpu_simd(),
        "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "load_average_at_start": [round(x, 2) for x in _LOAD_AT_START],
        "command": shlex.join(command if command is not None else [Path(sys.executable).name, *sys.argv]),
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(_T0)),
        "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": platform.python_version(),
        "versions": versions,
    }


def write_report(path: str | Path, data: dict[str, Any], command: list[str] | None = None) -> Path:
    """Write ``data`` plus its ``provenance`` block to ``path`` as JSON, atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = {**data, "provenance": provenance(command)}
    from grasplab_core.files import atomic_write_text

    return atomic_write_text(path, json.dumps(out, indent=2, default=_jsonable) + "\n")


def _jsonable(x: Any) -> Any:
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
