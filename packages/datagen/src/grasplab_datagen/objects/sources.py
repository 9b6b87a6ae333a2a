"""Where object meshes come from: the embedded ``pybullet_data``, a user folder, or ACRONYM."""

from __future__ import annotations

import hashlib
import importlib.util
import re
from dataclasses import dataclass
from pathlib import Path

from grasplab_core.errors import InputError

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")

# Household meshes of pybullet_data: the `novel` split (never used in training).
# name -> path inside pybullet_data.
PYBULLET_HOUSEHOLD: dict[str, str] = {
    "mug": "objects/mug.obj",
    "duck": "duck.obj",
    "bunny": "bunny.obj",
    "teddy": "teddy2_VHACD_CHs.obj",
    "soccerball": "soccerball.obj",
    "torus": "torus/torus_textured.obj",
    "lego": "lego/lego.obj",
    "jenga": "jenga/jenga.obj",
    "domino": "domino/domino.obj",
    "toy_cube": "toys/cube.obj",
    "toy_cylinder": "toys/cylinder.obj",
    "toy_prism": "toys/prism.obj",
    "concave_box": "toys/concave_box.obj",
    "shape_sorter": "toys/shape_sorter.obj",
    "sphere": "sphere_smooth.obj",
}
PYBULLET_RANDOM_SCALE = 0.015
"""Scale of the random objects in their URDFs (mesh units -> m)."""


@dataclass(frozen=True)
class SourceObject:
    """One mesh to turn into a library object.

    Attributes:
        name: unique object name.
        path: mesh file.
        source: provenance string stored in the library.
        scale: mesh units -> metres before size normalisation.
        split: 'seen', 'similar' or 'novel'; None = decided by the hash rule.
        normalize_size: whether to rescale into the graspable size range.
        mass: kg, given by the source (ACRONYM's ``object/mass``); None = density x volume.
        com: (3,) centre of mass in the mesh frame, m, given by the source; None = the mesh's.
    """

    name: str
    path: Path
    source: str
    scale: float = 1.0
    split: str | None = None
    normalize_size: bool = True
    mass: float | None = None
    com: tuple[float, float, float] | None = None


def pybullet_data_dir() -> Path:
    """The installed pybullet_data folder (without importing pybullet)."""
    spec = importlib.util.find_spec("pybullet_data")
    if spec is None or not spec.submodule_search_locations:
        raise InputError("pybullet_data not found: install pybullet (`make setup`)")
    return Path(next(iter(spec.submodule_search_locations)))


def pybullet_sources() -> list[SourceObject]:
    """The embedded library: 1000 random objects (seen/similar) and the household meshes (novel)."""
    root = pybullet_data_dir()
    out = [
        SourceObject(f"random_{d.name}", d / f"{d.name}.obj", f"pybullet_data:random_urdfs/{d.name}",
                     PYBULLET_RANDOM_SCALE)
        for d in sorted((root / "random_urdfs").iterdir()) if (d / f"{d.name}.obj").exists()
    ]
    for name, rel in PYBULLET_HOUSEHOLD.items():
        if (root / rel).exists():
            out.append(SourceObject(name, root / rel, f"pybullet_data:{rel}", 1.0, "novel"))
    return out


def _safe_name(rel: Path) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(rel.with_suffix("")).replace("/", "__"))


def folder_sources(folder: str | Path, units_scale: float = 1.0, keep_scale: bool = False) -> list[SourceObject]:
    """Every mesh file under ``folder`` (recursively), in metres after ``units_scale``.

    With ``keep_scale`` the meshes keep exactly that size (no rescaling into the graspable range).

    Raises:
        InputError: when the folder is missing or holds no mesh file.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"--source {folder}: not a folder; give a folder of meshes, 'pybullet' or 'acronym'")
    files = sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    if not files:
        seen = sorted({p.suffix or p.name for p in folder.rglob("*") if p.is_file()})[:8]
        raise InputError(f"--source {folder}: no mesh files ({', '.join(MESH_SUFFIXES)}) found"
                         + (f"; it holds {', '.join(seen)}" if seen else " (the folder is empty)"))
    return [SourceObject(_safe_name(p.relative_to(folder)), p, str(p), units_scale, normalize_size=not keep_scale)
            for p in files]


def acronym_sources(root: str | Path) -> list[SourceObject]:
    """ACRONYM: ``ROOT/grasps/*.h5`` whose ``object/file`` is relative to ``ROOT`` (ShapeNetSem meshes).

    The object keeps ACRONYM's scale, mass and centre of mass and is not size-normalised, so its
    grasps (in the mesh frame) and its FleX labels stay valid.

    Raises:
        InputError: when ``ROOT/grasps`` holds no .h5 file.
    """
    import h5py

    root = Path(root)
    files = sorted((root / "grasps").glob("*.h5"))
    if not files:
        raise InputError(f"--root {root}: no ACRONYM grasp files in {root / 'grasps'}/*.h5")
    out = []
    for f in files:
        try:
            with h5py.File(f, "r") as h:
                mesh = h["object/file"][()]
                scale = float(h["object/scale"][()])
                mass = float(h["object/mass"][()]) if "object/mass" in h else None
                com = tuple(float(x) for x in h["object/com"][:]) if "object/com" in h else None
        except (OSError, KeyError, ValueError) as e:
            raise InputError(f"{f}: not an ACRONYM grasp file ({e}); expected keys object/file, object/scale") from None
        mesh = mesh.decode() if isinstance(mesh, bytes) else str(mesh)
        out.append(SourceObject(f.stem, root / mesh, f"acronym:{f.name}", scale, None, False, mass, com))
    return out


def hash_split(name: str, similar_fraction: float, seed: int) -> str:
    """Deterministic 'seen' / 'similar' assignment from the name (independent of order and workers)."""
    h = int.from_bytes(hashlib.sha256(f"{seed}:{name}".encode()).digest()[:8], "big") / 2**64
    return "similar" if h < similar_fraction else "seen"
