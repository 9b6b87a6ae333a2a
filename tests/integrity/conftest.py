"""Fixtures of the integrity suite: one small, real chain of stores per session, and the CLI runner.

The chain (library -> grasps -> scenes -> views -> oracle predictions and their AP) is built once
with the datagen functions (a few seconds); tests damage one file of it in place with
:func:`damage` and restore it afterwards, so nothing is copied. Tests call the command-line tools
through their ``main()`` entry points in this process (:func:`run`), so they see exactly the
exit status and the stderr lines a user sees, at a fraction of a subprocess's cost.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import json
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest


@dataclass
class Result:
    """What a command did: exit status, stdout, stderr, and the exception that escaped (a traceback)."""

    code: int | None
    out: str
    err: str
    exc: BaseException | None = None

    @property
    def errors(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.startswith("error:")]

    def __repr__(self) -> str:
        tb = "".join(traceback.format_exception(self.exc))[-1500:] if self.exc else ""
        return f"Result(code={self.code}, out={self.out[-600:]!r}, err={self.err[-900:]!r}){tb}"


def _clear_caches() -> None:
    """Forget what earlier commands of this process opened (a real command starts afresh)."""
    for name in ("grasplab_evaluation.sources", "grasplab_datagen.scenes.assets", "grasplab_datagen.render.build",
                 "grasplab_models.checkpoints"):
        mod = sys.modules.get(name)
        if mod is None:
            continue
        for v in vars(mod).values():
            if hasattr(v, "cache_clear"):
                v.cache_clear()
        for attr in ("_MESHES", "_CACHE"):
            if isinstance(getattr(mod, attr, None), dict):
                getattr(mod, attr).clear()


def run(tool: str, *args: object) -> Result:
    """``<tool> args...`` through the tool's ``main()`` as a user runs it."""
    _clear_caches()
    main = importlib.import_module(f"grasplab_{tool}.cli").main
    out, err = io.StringIO(), io.StringIO()
    argv, sys.argv = sys.argv, [tool, *map(str, args)]
    code, exc = 0, None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main()
            except SystemExit as e:
                code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except BaseException as e:  # noqa: BLE001 - an escaped exception is what a user sees as a traceback
        code, exc = None, e
    finally:
        sys.argv = argv
    return Result(code, out.getvalue(), err.getvalue(), exc)


def assert_refused(r: Result, code: int, *words: str) -> None:
    """Nonzero exit ``code``, exactly one ``error:`` line holding every word, no traceback."""
    assert r.exc is None, r
    assert r.code == code, r
    assert len(r.errors) == 1, r
    assert "Traceback" not in r.err, r
    line = r.errors[0].lower()
    for w in words:
        assert w.lower() in line, (w, r)


def leftovers(folder: Path) -> list[Path]:
    """Temporary files, partial stores and locks a failed command must not leave."""
    return [p for p in Path(folder).rglob("*")
            if p.name.startswith(".tmp-") or p.name.endswith((".lock", ".partial"))]


@contextlib.contextmanager
def damage(path: Path, how: str, offset: float = 0.5, n: int = 8, seed: int = 0):
    """Damage one file in place for the block, then restore it.

    ``how``: ``delete``; ``truncate`` (keep the first half); ``zero`` / ``random`` (overwrite ``n``
    bytes at the fraction ``offset`` of the file); ``flip`` (one bit there); ``text`` (replace the
    whole file with garbage text).
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        if how == "delete":
            path.unlink()
        elif how == "truncate":
            path.write_bytes(data[: len(data) // 2])
        elif how == "text":
            path.write_bytes(b"{ not json at all")
        else:
            b = bytearray(data)
            i = min(int(len(b) * offset), max(0, len(b) - n))
            if how == "zero":
                b[i:i + n] = bytes(n)
            elif how == "random":
                rng = np.random.default_rng(seed)
                new = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
                while new == bytes(b[i:i + n]):
                    new = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
                b[i:i + n] = new
            elif how == "flip":
                b[i] ^= 0x10
            else:
                raise ValueError(how)
            path.write_bytes(bytes(b))
        yield path
    finally:
        path.write_bytes(data)


def chunk_files(array_dir: Path) -> list[Path]:
    """The chunk (shard) files of one array folder, in name order."""
    c = Path(array_dir) / "c"
    return sorted(p for p in c.rglob("*") if p.is_file()) if c.exists() else []


@dataclass
class Chain:
    root: Path
    library: Path
    grasps: Path
    dataset: Path
    scenes: Path
    views: Path
    camera: Path
    oracle: Path
    baseline_ap: float
    contact_ckpt: Path
    graspnet_ckpt: Path
    collision_ckpt: Path


def _checkpoints(root: Path) -> tuple[Path, Path, Path]:
    """Untrained checkpoints of the three models (small configurations), as `models train` writes them."""
    from dataclasses import replace

    import torch
    from grasplab_core.version import SCHEMA_VERSION
    from grasplab_models.checkpoints import save_checkpoint
    from grasplab_models.collision.net import PRESETS as COL
    from grasplab_models.collision.net import build_model
    from grasplab_models.contact.net import PRESETS as CON
    from grasplab_models.contact.net import ContactGraspNet
    from grasplab_models.graspnet.net import PRESETS as GN
    from grasplab_models.graspnet.net import GraspNet

    torch.manual_seed(0)
    contact = replace(CON["cpu-small"], name="tiny", points=64, npoints=(32, 16, 8),
                      nsamples=((8, 8, 8), (8, 8, 8), (4, 4, 4)),
                      mlps=(((8, 16),) * 3, ((16, 16),) * 3, ((16, 32),) * 3), global_mlp=(32, 32),
                      fp=((32, 32), (32, 32), (32, 32)), topk=16, batch=2)
    graspnet = replace(GN["cpu-small"], name="tiny", points=400, sa_npoints=(128, 64, 32, 16), sa_nsamples=(8, 8, 8, 8),
                       sa_radii=(0.02, 0.05, 0.1, 0.2), sa_mlps=((16, 32), (32, 32), (32, 32), (32, 32)),
                       fp_mlps=((32,), (32,)), crop_nsample=16, crop_mlp=(16, 32), op_mlp=(32,), tol_mlp=(32,),
                       num_view=60)
    collision = COL["cpu-small-fast"]
    out = []
    for name, cfg, model, mtype in (("contact", contact, ContactGraspNet(contact), "contact-graspnet"),
                                    ("graspnet", graspnet, GraspNet(graspnet), "graspnet"),
                                    ("collision", collision, build_model(collision), None)):
        d = root / "runs" / name
        d.mkdir(parents=True)
        state = {"model": model.state_dict(), "step": 0, "config": cfg.to_dict(), "schema_version": SCHEMA_VERSION,
                 "preset": "tiny"}
        if mtype:
            state["model_type"] = mtype
        save_checkpoint(state, d / "checkpoint.pt")
        out.append(d)
    return tuple(out)


@pytest.fixture(scope="session")
def chain(lib_and_grasps, tmp_path_factory) -> Chain:
    """library -> scenes (2) -> views (4, 160x120, 1500 points) -> oracle predictions and their AP."""
    from grasplab_datagen.render.build import RenderConfig, render_dataset
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes

    lib, grasps = lib_and_grasps
    root = tmp_path_factory.mktemp("integrity")
    camera = root / "cam.json"
    camera.write_text(json.dumps({"width": 160, "height": 120, "fx": 150.0, "fy": 150.0, "cx": 79.5, "cy": 59.5}))
    dataset = root / "fork01"
    scenes = build_scenes(ScenesConfig(variant="fork01", library=str(lib), grasps=str(grasps), scenes=2,
                                       min_objects=3, max_objects=4, seed=5), dataset, progress=False)
    views = render_dataset(RenderConfig(dataset=str(dataset), views_per_scene=2, camera=str(camera), points=1500,
                                        scenes_per_task=1, seed=1), root / "views.zarr", progress=False)
    oracle = root / "oracle"
    r = run("evaluation", "oracle", "--data", views, "--out", oracle)
    assert r.code == 0, r
    r = run("evaluation", "ap", "--split", "seen", "--data", views, "--predictions", oracle, "--out", root / "ap")
    assert r.code == 0, r
    baseline = json.loads((root / "ap" / "report.json").read_text())["AP"]
    assert baseline > 0
    contact, graspnet, collision = _checkpoints(root)
    return Chain(root, Path(lib), Path(grasps), dataset, Path(scenes), Path(views), camera, oracle, baseline,
                 contact, graspnet, collision)


def ap_of(chain: Chain, tmp_path: Path, *extra: object, predictions: Path | None = None,
          views: Path | None = None) -> tuple[Result, float | None]:
    """Run `evaluation ap` on (by default) the oracle predictions; returns the result and the AP it wrote."""
    out = tmp_path / f"ap-{len(list(tmp_path.glob('ap-*')))}"
    r = run("evaluation", "ap", "--split", "seen", "--data", views or chain.views, "--predictions",
            predictions or chain.oracle, "--out", out, *extra)
    rep = out / "report.json"
    return r, (json.loads(rep.read_text())["AP"] if rep.exists() else None)

