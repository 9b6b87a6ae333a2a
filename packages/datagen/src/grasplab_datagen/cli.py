"""``datagen``: build object libraries, grasps, scenes and shards.

Heavy libraries (trimesh, pybullet, open3d, coacd, dask) are imported inside the commands, so
``datagen --help`` starts fast.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click
from grasplab_core.errors import GrasplabError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="grasplab-datagen")
def cli() -> None:
    """Generate grasp data: objects -> grasps -> scenes -> rendered shards."""


@cli.command()
@click.option("--source", default="pybullet", show_default=True,
              help="'pybullet' (embedded pybullet_data), 'acronym' (with --root) or a folder of meshes.")
@click.option("--root", type=click.Path(file_okay=False), help="ACRONYM root holding grasps/*.h5 and meshes/.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Library folder to write.")
@click.option("--units-scale", default=1.0, show_default=True, type=click.FloatRange(min=0, min_open=True), help="Mesh units -> metres (folder source).")
@click.option("--keep-scale", is_flag=True, help="Folder source: keep each mesh's size (after --units-scale) "
              "instead of rescaling it into the graspable range.")
@click.option("--graspable-only", is_flag=True, help="Drop objects whose smallest extent exceeds the Panda's 0.08 m "
              "opening (by default every object is kept).")
@click.option("--limit", type=click.IntRange(min=1), help="Keep only the first N objects of each split (quick demos).")
@click.option("--similar-fraction", default=0.1, show_default=True, type=click.FloatRange(0, 1), help="Share held out as 'similar'.")
@click.option("--no-hulls", is_flag=True, help="Skip the coacd convex decomposition.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Local Dask worker processes.")
@click.option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:8786).")
@click.option("--seed", default=0, show_default=True)
@click.option("--overwrite", is_flag=True, help="Rebuild from scratch instead of resuming.")
def objects(source: str, root: str | None, out: str, units_scale: float, keep_scale: bool, graspable_only: bool,
            limit: int | None,
            similar_fraction: float, no_hulls: bool, workers: int, scheduler: str | None, seed: int,
            overwrite: bool) -> None:
    """Build an object library: one watertight piece per object, mass, stable poses, coacd hulls.

    \b
    datagen objects --source pybullet --out data/library
    datagen objects --source ~/meshes --units-scale 0.001 --out data/mylib --workers 2
    datagen objects --source ~/meshes --units-scale 0.001 --keep-scale --out data/mylib
    datagen objects --source acronym --root ~/acronym --out data/acronym-lib

    ACRONYM objects keep ACRONYM's scale, mass and centre of mass. Every dropped object is listed
    with its reason.
    """
    from grasplab_core.lock import output_lock

    from grasplab_datagen.config import LibraryConfig
    from grasplab_datagen.objects.library import build_library, library_summary

    cfg = LibraryConfig(source=source, root=root, units_scale=units_scale, keep_scale=keep_scale,
                        graspable_only=graspable_only, limit=limit,
                        similar_fraction=similar_fraction, hulls=not no_hulls, seed=seed)
    with output_lock(out):  # one writer per library folder
        build_library(cfg, out, workers=workers, scheduler=scheduler, overwrite=overwrite)
    _print_summary(library_summary(out))


def _print_summary(s: dict) -> None:
    click.echo(f"library {s['path']} (schema {s['schema_version']})")
    click.echo(f"  objects kept: {s['objects_kept']}   dropped: {s['objects_dropped']}")
    names: dict[str, list[str]] = {}
    for d in s.get("dropped", []):
        names.setdefault(d["reason"].split(";")[0].split("(")[0].strip(), []).append(d["name"])
    for reason, n in sorted(s["dropped_by_reason"].items(), key=lambda kv: -kv[1]):
        who = names.get(reason, [])
        listed = ", ".join(who[:8]) + (f" and {len(who) - 8} more" if len(who) > 8 else "")
        click.echo(f"    dropped {n:4d} x {reason}" + (f": {listed}" if listed else ""))
    click.echo("  splits: " + ", ".join(f"{k} {v}" for k, v in s["splits"].items()))
    for key in ("largest_extent_m", "smallest_extent_m", "mass_kg", "vertices", "hulls", "stable_poses"):
        st = s[key]
        click.echo(f"  {key:18s} min {st['min']:.4g}  median {st['median']:.4g}  max {st['max']:.4g}")
    if s.get("build_seconds_wall") is not None:
        click.echo(f"  build time: {s['build_seconds_wall']:.1f} s wall, "
                   f"{s['object_seconds_total']:.1f} s summed over objects")


@cli.command()
@click.option("--library", required=True, type=click.Path(file_okay=False), help="Library folder.")
@click.option("--grasps-per-object", default=2000, show_default=True, type=click.IntRange(min=1))
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Folder for the .h5 files.")
@click.option("--split", type=click.Choice(["seen", "similar", "novel"]), help="Only this split.")
@click.option("--limit", type=click.IntRange(min=1), help="Only the first N objects (quick demos).")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Local Dask worker processes.")
@click.option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:8786).")
@click.option("--seed", default=0, show_default=True)
def grasps(library: str, grasps_per_object: int, out: str, split: str | None, limit: int | None, workers: int,
           scheduler: str | None, seed: int) -> None:
    """Sample antipodal Panda grasps per object and label them by a pybullet shake test (ACRONYM .h5).

    \b
    datagen grasps --library data/library --grasps-per-object 2000 --out data/grasps --workers 2
    """
    from grasplab_core.lock import output_lock

    from grasplab_datagen.grasps.label import GraspsConfig, grasps_summary, label_library

    cfg = GraspsConfig(library=library, grasps_per_object=grasps_per_object, split=split, limit=limit, seed=seed)
    with output_lock(out):  # one writer per grasps folder
        label_library(cfg, out, workers=workers, scheduler=scheduler)
    _print_grasps(grasps_summary(out))


def _print_grasps(s: dict) -> None:
    click.echo(f"grasps: {s['grasps']} on {s['objects']} objects (labels: {s['simulator']})")
    r = s["success_rate"]
    click.echo(f"  success rate per object: mean {r['mean']:.3f}  median {r['median']:.3f}  "
               f"p10 {r['p10']:.3f}  p90 {r['p90']:.3f}")
    click.echo("  by split: " + ", ".join(f"{k} {v:.3f}" for k, v in s["success_rate_by_split"].items()))
    if s["grasps_sampled_per_second"]:
        click.echo(f"  speed per core: {s['grasps_sampled_per_second']:.1f} grasps/s sampled, "
                   f"{s['grasps_simulated_per_second']:.1f} grasps/s simulated")
    click.echo("  shared schema: " + ("grasps.zarr up to date" if s.get("registered") else
                                      "not registered (run `datagen register-grasps` on the folder)"))
    for f in s["failures"]:
        click.echo(f"  skipped {f['name']}: {f['reason']}")


@cli.command("label")
@click.option("--library", required=True, type=click.Path(file_okay=False), help="Library folder holding the objects.")
@click.option("--grasps", "grasps_path", required=True, type=click.Path(exists=True),
              help="An ACRONYM-layout .h5 file or a folder of them (ACRONYM's grasps/, or a `datagen grasps` folder).")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Folder for the labelled copies.")
@click.option("--limit", type=click.IntRange(min=1), help="Only the first N grasps of each file.")
@click.option("--physics", multiple=True, metavar="NAME=VALUE",
              help="Override a physics constant (PhysicsConfig field), e.g. --physics close_force=10; repeatable.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Local Dask worker processes.")
@click.option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:8786).")
def label(library: str, grasps_path: str, out: str, limit: int | None, physics: tuple[str, ...], workers: int,
          scheduler: str | None) -> None:
    """Label given grasp poses with our pybullet physics, next to their original labels.

    \b
    datagen label --library data/acr --grasps ~/acronym/grasps --out data/acr-labels --workers 2

    Each output file is a copy of its input with grasps/qualities/pybullet/* added (FleX labels
    untouched); summary.json gives, per object, our success rate and, for every other label source
    in the file, its success rate, our agreement with it and Cohen's kappa.
    """
    from grasplab_core.lock import output_lock

    from grasplab_datagen.grasps.relabel import LabelConfig, relabel

    overrides = {}
    for item in physics:
        name, sep, value = item.partition("=")
        try:
            overrides[name.strip()] = float(value) if sep else None
        except ValueError:
            overrides[name.strip()] = None
        if overrides[name.strip()] is None:
            raise click.BadParameter(f"{item!r}: expected NAME=NUMBER, e.g. close_force=10", param_hint="--physics")
    try:
        cfg = LabelConfig(library=library, grasps=grasps_path, limit=limit, physics=overrides)
    except ValueError as e:
        msg = e.errors()[0]["msg"] if hasattr(e, "errors") else str(e)
        raise click.BadParameter(msg.removeprefix("Value error, "), param_hint="--physics") from None
    with output_lock(out):
        summaries = relabel(cfg, out, workers=workers, scheduler=scheduler)
    for s in summaries:
        line = f"{s['name']}: {s['grasps']} grasps, pybullet success {s['success_rate']:.3f}"
        for sim in sorted(k for k, v in s.items() if isinstance(v, dict)):
            v = s[sim]
            line += f" | {sim} {v['success_rate']:.3f}, agreement {v['agreement']:.3f}, kappa {v['kappa']:.3f}"
        click.echo(line)
    click.echo(f"labelled files and summary.json in {out}")


@cli.command("show-grasps")
@click.argument("grasps_dir", type=click.Path(exists=True, file_okay=False))
@click.argument("object_name")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="PNG to write.")
@click.option("--max-grasps", default=60, show_default=True, type=click.IntRange(min=1))
def show_grasps(grasps_dir: str, object_name: str, out: str, max_grasps: int) -> None:
    """Picture of an object with its grasps, green = success, red = failure.

    \b
    datagen show-grasps data/grasps mug --out mug.png
    """
    from grasplab_datagen.grasps.plot import plot_object_grasps

    plot_object_grasps(grasps_dir, object_name, out, max_grasps=max_grasps)
    click.echo(f"wrote {out}")


@cli.command("register-grasps")
@click.argument("grasps_dir", type=click.Path(exists=True, file_okay=False))
@click.option("--library", type=click.Path(file_okay=False), help="Library folder whose splits to record.")
@click.option("--simulator", help="Label source in files that hold several (e.g. flex).")
def register_grasps_cmd(grasps_dir: str, library: str | None, simulator: str | None) -> None:
    """Index a folder of ACRONYM-layout grasp files in the shared schema (GRASPS_DIR/grasps.zarr).

    `datagen grasps` does this itself; use it for a folder of real ACRONYM files.

    \b
    datagen register-grasps data/acronym/grasps --library data/acronym-library
    """
    from grasplab_datagen.grasps.register import register_grasps

    path = register_grasps(grasps_dir, library=library, simulator=simulator)
    click.echo(f"wrote {path}")


@cli.command()
@click.option("--variant", type=click.Choice(["fork01", "col"]), default="fork01", show_default=True,
              help="fork01: collision-free grasps; col: 1:1 colliding / valid labels.")
@click.option("--scenes", "n_scenes", default=10000, show_default=True, type=click.IntRange(min=1), help="Number of scenes.")
@click.option("--library", required=True, type=click.Path(file_okay=False), help="Library folder.")
@click.option("--grasps", "grasps_dir", required=True, type=click.Path(file_okay=False),
              help="Folder of object grasp files (datagen grasps).")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Dataset folder to write.")
@click.option("--split", default="seen", show_default=True, help="Library split the objects come from.")
@click.option("--min-objects", default=8, show_default=True, type=click.IntRange(min=1))
@click.option("--max-objects", default=12, show_default=True, type=click.IntRange(min=1))
@click.option("--support", nargs=3, type=float, default=(0.6, 0.6, 0.6), show_default=True,
              help="Support box extents x y z, m.")
@click.option("--support-clearance", default=0.0, show_default=True, type=click.FloatRange(min=0),
              help="Lower the support for the grasp check, m (Contact-GraspNet: 0.02).")
@click.option("--scenes-per-part", default=16, show_default=True, type=click.IntRange(min=1), help="Scenes per parallel task.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Local Dask worker processes.")
@click.option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:8786).")
@click.option("--seed", default=0, show_default=True)
def scenes(variant: str, n_scenes: int, library: str, grasps_dir: str, out: str, split: str, min_objects: int,
           max_objects: int, support: tuple[float, float, float], support_clearance: float, scenes_per_part: int,
           workers: int, scheduler: str | None, seed: int) -> None:
    """Compose cluttered scenes and label their grasps (ACRONYM-FORK01 / -COL).

    \b
    datagen scenes --variant col --scenes 10000 --library data/library --grasps data/grasps --out data/col
    """
    from grasplab_datagen.scenes.build import ScenesConfig, build_scenes, scenes_summary

    # a value the config refuses is a ConfigError: one line, a usage error (exit 2)
    cfg = ScenesConfig(variant=variant, scenes=n_scenes, library=library, grasps=grasps_dir, split=split,
                       min_objects=min_objects, max_objects=max_objects, support_extents=support,
                       support_clearance=support_clearance, scenes_per_part=scenes_per_part, seed=seed)
    path = build_scenes(cfg, out, workers=workers, scheduler=scheduler)
    _print_scenes(scenes_summary(path))


def _print_scenes(s: dict) -> None:
    click.echo(f"scenes {s['path']} (schema {s['schema_version']}, variant {s['variant']})")
    click.echo(f"  scenes {s['scenes']}   objects placed {s['scene_objects']} "
               f"({s['distinct_objects']} distinct of {s['pool_objects']})   grasps {s['grasps']}")
    for key in ("objects_per_scene", "grasps_per_scene"):
        st = s[key]
        click.echo(f"  {key:18s} min {st['min']:.0f}  mean {st['mean']:.1f}  max {st['max']:.0f}")
    if s.get("collision_free_fraction_of_candidates") is not None:
        click.echo(f"  collision-free share of successful object grasps: {s['collision_free_fraction_of_candidates']:.3f}")
    if "col" in s:
        c = s["col"]
        click.echo(f"  COL: valid {c['valid']}  colliding {c['colliding']} (in clutter {c['colliding_in_clutter']}, "
                   f"perturbed {c['perturbed']})  valid share {c['valid_fraction']:.3f}")
        click.echo(f"       scenes with 1:1 {c['scenes_with_1_to_1']}/{s['scenes']}, "
                   f"half/half {c['scenes_with_half_half']}/{s['scenes']}")
    t = s.get("timing") or {}
    if t:
        sp = t["seconds_per_scene"]
        click.echo(f"  time per scene (one core): mean {sp['mean']:.3f} s (compose {t['compose_seconds_per_scene']:.3f}, "
                   f"label {t['label_seconds_per_scene']:.3f}), max {sp['max']:.3f} s")
        if t.get("grasp_checks_per_second"):
            click.echo(f"  grasp collision checks: {t['grasp_checks']} at {t['grasp_checks_per_second']:.0f}/s")
        click.echo(f"  last run: {t['last_run_wall_seconds']:.1f} s wall on {t['last_run_workers'] or 'a cluster'} worker(s)")


@cli.command("show-scene")
@click.argument("dataset", type=click.Path(exists=True))
@click.argument("scene", type=int)
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="PNG to write.")
@click.option("--max-grasps", default=150, show_default=True, type=click.IntRange(min=1))
@click.option("--crv", is_flag=True, help="Colour the objects by curvature (red concave, green convex).")
def show_scene(dataset: str, scene: int, out: str, max_grasps: int, crv: bool) -> None:
    """Picture of one scene with its grasps coloured by label.

    \b
    datagen show-scene data/col 0 --out scene0.png
    """
    from grasplab_datagen.scenes.plot import plot_scene

    plot_scene(_scenes_store(dataset), scene, out, max_grasps=max_grasps, crv=crv)
    click.echo(f"wrote {out}")


@cli.command("export-cgn")
@click.argument("dataset", type=click.Path(exists=True))
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Folder for scene_contacts/.")
def export_cgn_cmd(dataset: str, out: str) -> None:
    """Write Contact-GraspNet scene_contacts/NNNNNN.npz files from a scenes dataset.

    \b
    datagen export-cgn data/fork01 --out data/fork01-cgn
    """
    from grasplab_datagen.scenes.export import export_cgn

    n = export_cgn(_scenes_store(dataset), out)
    click.echo(f"wrote {n} scenes to {Path(out) / 'scene_contacts'}")


def _scenes_store(target: str) -> Path:
    from grasplab_datagen.scenes.build import STORE_NAME

    p = Path(target)
    return p / STORE_NAME if (p / STORE_NAME).exists() else p


@cli.command()
@click.option("--dataset", required=True, type=click.Path(exists=True), help="Scenes dataset (datagen scenes).")
@click.option("--scenes", "n_scenes", type=click.IntRange(min=1), help="Render the first N scenes (default: all).")
@click.option("--views-per-scene", default=4, show_default=True, type=click.IntRange(min=1))
@click.option("--out", required=True, type=click.Path(), help="Views store to write (SHARDS.zarr).")
@click.option("--camera", default="realsense", show_default=True,
              help="Intrinsics: realsense (640x480), kinect, graspnet-realsense, or a JSON file.")
@click.option("--points", default=20000, show_default=True, type=click.IntRange(min=1), help="Points sampled per view.")
@click.option("--depth-noise", is_flag=True, help="Gaussian depth noise (0.001, clip 0.005) + 3x3 blur.")
@click.option("--all-grasps", is_flag=True, help="Keep every scene grasp per view, not only visible ones.")
@click.option("--features", type=click.Choice(["curvature"]), help="Extra per-point channels (curvature RGB).")
@click.option("--scenes-per-task", default=4, show_default=True, type=click.IntRange(min=1), help="Scenes per parallel task.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(min=1), help="Local Dask worker processes.")
@click.option("--scheduler", help="Address of an existing Dask scheduler (tcp://host:8786).")
@click.option("--seed", default=0, show_default=True)
@click.option("--overwrite", is_flag=True, help="Replace an existing store / start over.")
def render(dataset: str, n_scenes: int | None, views_per_scene: int, out: str, camera: str, points: int,
           depth_noise: bool, all_grasps: bool, features: str | None, scenes_per_task: int, workers: int,
           scheduler: str | None, seed: int, overwrite: bool) -> None:
    """Render depth views of scenes into training shards (points, labels, visible grasps).

    \b
    datagen render --dataset data/col --scenes 10000 --views-per-scene 4 --out data/col-views.zarr --workers 2
    """
    from grasplab_datagen.render.build import RenderConfig, render_dataset, views_summary

    cfg = RenderConfig(dataset=dataset, scenes=n_scenes, views_per_scene=views_per_scene, camera=camera,
                       points=points, depth_noise=depth_noise, all_grasps=all_grasps, features=features,
                       scenes_per_task=scenes_per_task, seed=seed)  # ranges: click options; the rest: RenderConfig
    path = render_dataset(cfg, out, workers=workers, scheduler=scheduler, overwrite=overwrite)
    _print_views(views_summary(path))


def _print_views(s: dict) -> None:
    click.echo(f"views {s['path']} (schema {s['schema_version']}, from a {s['variant']} dataset)")
    d = s["dims"]
    click.echo(f"  views {s['views']} of {s['scenes']} scenes   image {d['W']}x{d['H']}   points/view {d['N']}")
    g, p = s["grasps_per_view"], s["positive_points_per_view"]
    click.echo(f"  grasps per view: mean {g['mean']:.1f} (min {g['min']}, max {g['max']})")
    click.echo(f"  positive points per view: mean {p['mean']:.0f} ({p['fraction']:.2%}, first {p['views_counted']} views)")
    if "col_labels" in s:
        c = s["col_labels"]
        click.echo(f"  COL labels: valid {c['valid']}  colliding {c['colliding']}  valid share {c['valid_fraction']:.3f}")
    click.echo(f"  bytes: {s['bytes'] / 1e6:.1f} MB, {s['bytes_per_view'] / 1e3:.0f} kB per view; "
               f"{s.get('files', 0)} files; chunks: depth {s['chunks']['depth']}, points {s['chunks']['points']}"
               + (f", in shards of {s['shards']['depth'][0]} views" if s.get("shards", {}).get("depth") else ""))
    t = s.get("timing") or {}
    if t:
        per = 1.0 / t["views_per_second_per_core"]
        click.echo(f"  per view (one core): {per * 1e3:.1f} ms = {t['views_per_second_per_core']:.1f} views/s (scene "
                   f"{t.get('scene_seconds_per_view', 0.0) * 1e3:.1f}, render {t['render_seconds_per_view'] * 1e3:.1f}, "
                   f"points {t['points_seconds_per_view'] * 1e3:.1f}, mapping {t['mapping_seconds_per_view'] * 1e3:.1f}, "
                   f"write {t['write_seconds_per_view'] * 1e3:.1f} ms)"
                   + (" - every task was its process's first, so start-up (imports) is included"
                      if t.get("warm_tasks") == 0 else ""))
        click.echo(f"  last run: {t['last_run_wall_seconds']:.1f} s wall on {t['last_run_workers'] or 'a cluster'} worker(s)")


@cli.command()
@click.argument("target", type=click.Path(exists=True))
@click.option("--scene", type=int, multiple=True, help="Scene index (a dataset) or scene id (a GraspNet root; repeatable).")
@click.option("--graspnet", is_flag=True, help="TARGET is a GraspNet-1Billion root: write scenes/.../<camera>/crv/*.png.")
@click.option("--camera", type=click.Choice(["realsense", "kinect"]), default="realsense", show_default=True)
@click.option("--vertices", default=1000, show_default=True, type=click.IntRange(min=4), help="GraspNet models are decimated to this many vertices.")
@click.option("--radius", default=0.01, show_default=True, type=click.FloatRange(min=0, min_open=True), help="Ball radius r, m.")
@click.option("--bound", default=0.1, show_default=True, type=click.FloatRange(min=0, min_open=True), help="Normalisation bound b.")
@click.option("--unmodified", is_flag=True, help="Sum every edge in the ball (no edge filter), for comparison.")
@click.option("--out", type=click.Path(dir_okay=False), help=".ply with curvature vertex colours.")
def curvature(target: str, scene: tuple[int, ...], graspnet: bool, camera: str, vertices: int, radius: float,
              bound: float, unmodified: bool, out: str | None) -> None:
    """Modified mean curvature measure per vertex of a mesh or a scene (.ply), or GraspNet-CRV images.

    \b
    datagen curvature data/library/meshes/mug.obj --out mug_crv.ply
    datagen curvature data/col --scene 0 --out scene0_crv.ply
    datagen curvature /data/graspnet --graspnet --scene 160 --scene 161 --camera realsense
    """
    import numpy as np

    from grasplab_datagen.curvature.scene import mesh_curvature, scene_curvature, write_ply

    p = Path(target)
    if graspnet:
        from grasplab_datagen.render.graspnet_crv import graspnet_crv

        if not scene:
            raise click.UsageError("give the GraspNet scene ids with --scene")
        n = graspnet_crv(target, list(scene), camera, vertices)
        click.echo(f"wrote {n} curvature images under {p / 'scenes'}/scene_*/{camera}/crv/")
        return
    if out is None:
        raise click.UsageError("give --out FILE.ply")
    if p.is_dir():
        if len(scene) != 1:
            raise click.UsageError("TARGET is a dataset: give one --scene")
        parts = scene_curvature(_scenes_store(target), scene[0], radius, bound, not unmodified)
    else:
        v, f, h, c = mesh_curvature(str(p), radius, bound, not unmodified)
        parts = [(v, f, c)]
        click.echo(f"measure: min {h.min():.4f}  median {np.median(h):.4f}  max {h.max():.4f}")
    write_ply(out, parts)
    click.echo(f"wrote {out} ({sum(len(v) for v, _, _ in parts)} vertices)")


@cli.command()
@click.argument("mesh", type=click.Path(exists=True, dir_okay=False))
@click.option("--vertices", default=1000, show_default=True, type=click.IntRange(min=4), help="Target vertex count.")
@click.option("--out", required=True, type=click.Path(dir_okay=False))
def decimate(mesh: str, vertices: int, out: str) -> None:
    """Quadric error metric simplification; prints the Hausdorff distance it costs.

    \b
    datagen decimate big.obj --vertices 1000 --out small.ply
    """
    import trimesh

    from grasplab_datagen.curvature.measure import decimate as run

    m = trimesh.load(mesh, force="mesh", process=False)
    v, f, d = run(m.vertices, m.faces, vertices)
    trimesh.Trimesh(v, f, process=False).export(out)
    click.echo(f"{len(m.vertices)} -> {len(v)} vertices, Hausdorff distance {d * 1000:.2f} mm; wrote {out}")


@cli.command("show-view")
@click.argument("shards", type=click.Path(exists=True))
@click.argument("view", type=int)
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="PNG to write.")
def show_view(shards: str, view: int, out: str) -> None:
    """Picture of one view: depth, segmentation, points with positive contacts.

    \b
    datagen show-view data/col-views.zarr 0 --out view0.png
    """
    from grasplab_datagen.render.plot import plot_view

    plot_view(shards, view, out)
    click.echo(f"wrote {out}")


@cli.command()
@click.argument("target", type=click.Path(exists=True))
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def inspect(target: str, as_json: bool) -> None:
    """Summarise a library folder or any grasplab store.

    \b
    datagen inspect data/library
    datagen inspect data/library --json
    datagen inspect data/grasps
    """
    from grasplab_core.store import read_header

    from grasplab_datagen.objects.library import STORE_NAME, library_summary

    p = Path(target)
    if p.is_dir() and any(p.glob("*.h5")):
        from grasplab_datagen.grasps.label import grasps_summary

        gs = grasps_summary(p)
        click.echo(json.dumps(gs, indent=2)) if as_json else _print_grasps(gs)
        return
    store = p / STORE_NAME if (p / STORE_NAME).exists() else _scenes_store(target)
    header = read_header(store)
    if header.get("kind") == "library":
        s = library_summary(p)
        if as_json:
            click.echo(json.dumps(s, indent=2))
        else:
            _print_summary(s)
        return
    if header.get("kind") == "views":
        from grasplab_datagen.render.build import views_summary

        vs = views_summary(store)
        click.echo(json.dumps(vs, indent=2)) if as_json else _print_views(vs)
        return
    if header.get("kind") == "scenes":
        from grasplab_datagen.scenes.build import scenes_summary

        sc = scenes_summary(store)
        click.echo(json.dumps(sc, indent=2)) if as_json else _print_scenes(sc)
        return
    from grasplab_core.store import open_store

    st = open_store(store)
    info = {"path": str(store), "kind": st.kind, "schema_version": st.header["schema_version"],
            "counts": {g: st.n(g) for g in st.root.group_keys()}, "dims": st.dims}
    click.echo(json.dumps(info, indent=2) if as_json else "\n".join(f"{k}: {v}" for k, v in info.items()))


@cli.command()
@click.argument("target", type=click.Path(exists=True))
def validate(target: str) -> None:
    """Check a store and every store it was built from; print every problem and exit 1 if any.

    Every file is hashed against the manifest written with the store (nothing missing, added,
    truncated or changed), every chunk decoded (its checksum checked), the schema, the ragged
    offsets and the transforms checked; then the same for its inputs (a views store's scenes
    store, a scenes store's library and grasps), which must still hold what it was built from.

    \b
    datagen validate data/col-views.zarr
    datagen validate data/library
    """
    from grasplab_core.store import read_header, validate_store

    from grasplab_datagen.objects.library import STORE_NAME

    p = Path(target)
    store = p / STORE_NAME if (p / STORE_NAME).exists() else _scenes_store(target)
    problems = validate_store(store)
    if problems:
        for pr in problems:
            click.echo(f"problem: {pr}")
        try:
            cmd = read_header(store).get("command")
        except GrasplabError:
            cmd = None
        click.echo(f"{store}: {len(problems)} problem(s)" + (f"; rebuild it with `{cmd}`" if cmd else ""))
        sys.exit(1)
    refs = read_header(store).get("references") or {}
    click.echo(f"{store}: valid" + (f" (and its inputs: {', '.join(refs)})" if refs else ""))


def main() -> None:
    """Entry point: a result, or one line on stderr (exit 2 usage, 1 data; :mod:`grasplab_core.cli`)."""
    from grasplab_core.cli import run

    run(cli, "datagen")


if __name__ == "__main__":
    main()
