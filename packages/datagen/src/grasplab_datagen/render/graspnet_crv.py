"""GraspNet-CRV: a curvature RGB image for every annotated frame of a GraspNet-1Billion root (§4.2.2).

A renderer of :mod:`grasplab_datagen.curvature`'s colours (so it lives in ``render``: ``curvature``
imports nothing of ``render``, which keeps the package free of import cycles).

For each frame the scene is rebuilt from the frame's annotation (model -> camera poses of
``scenes/scene_%04d/<camera>/annotations/%04d.xml``, read by :mod:`grasplab_core.graspnet`), every model (``models/%03d/textured.obj``)
decimated by quadric error metrics to about ``target_vertices`` (1000 in the thesis) and coloured
by the modified mean curvature measure, then ray cast with the camera's intrinsics: each pixel
gets its hit triangle's interpolated vertex colour. Written as
``scenes/scene_%04d/<camera>/crv/%04d.png`` next to the frame's rgb/depth, atomically.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
from grasplab_core.errors import InputError
from grasplab_core.files import atomic_path
from grasplab_core.graspnet import INTRINSICS, GraspNetLayout, model_file


@lru_cache(maxsize=128)
def model_colours(root: str, oid: int, target_vertices: int, radius: float, bound: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decimated model (V, F) and its curvature colours (V, 3)."""
    import trimesh

    from grasplab_datagen.curvature.measure import curvature_colours, decimate, mean_curvature_measure

    m = trimesh.load(model_file(root, oid, "textured.obj"), force="mesh", process=False)
    v, f, _ = decimate(np.asarray(m.vertices), np.asarray(m.faces), target_vertices)
    return v, f, curvature_colours(mean_curvature_measure(v, f, radius), bound)


def render_crv_frame(root: str | Path, scene: int, camera: str, ann: int, target_vertices: int = 1000,
                     radius: float = 0.01, bound: float = 0.1) -> np.ndarray:
    """(H, W, 3) uint8 curvature image of one frame (black where nothing is hit)."""
    from grasplab_core.cameras import Intrinsics
    from grasplab_core.grasps import transform_points

    from grasplab_datagen.render.raycast import SceneRaycaster

    meshes, cols = [], []
    for j, (oid, t) in enumerate(GraspNetLayout(root, camera).annotation(scene, ann)):
        v, f, c = model_colours(str(root), oid, target_vertices, radius, bound)
        meshes.append((transform_points(t.astype(np.float64), v), f, j + 1))
        cols.append(c)
    K = Intrinsics(*INTRINSICS[camera])
    rc = SceneRaycaster(meshes, threads=0)
    _, seg, hit = rc.render(K, np.eye(4), hits=True)
    img = np.zeros((K.height * K.width, 3))
    g, tri, uv = hit["geometry"], hit["triangle"], hit["uv"]
    for gi in np.unique(g[g >= 0]):
        m = g == gi
        f = rc.faces[gi][tri[m]]
        u, w = uv[m, 0:1], uv[m, 1:2]
        c = cols[gi]
        img[m] = (1 - u - w) * c[f[:, 0]] + u * c[f[:, 1]] + w * c[f[:, 2]]
    return (img.reshape(K.height, K.width, 3) * 255).round().astype(np.uint8)


def graspnet_crv(root: str | Path, scenes: list[int], camera: str = "realsense", target_vertices: int = 1000,
                 progress: bool = True) -> int:
    """Write crv/%04d.png for every annotated frame of the scenes; skips finished frames (resumable)."""
    from PIL import Image
    from tqdm import tqdm

    layout = GraspNetLayout(root, camera)
    jobs = []
    for s in scenes:
        d = layout.camera_dir(s)
        if not (d / "annotations").is_dir():
            raise InputError(f"{d}/annotations: missing; expected GraspNet-1Billion's layout")
        (d / "crv").mkdir(exist_ok=True)
        jobs += [(s, a, layout.frame_file(s, "crv", a)) for a in layout.frames(s)]
    done = 0
    for s, a, out in tqdm(jobs, desc="GraspNet-CRV frames", disable=not progress):
        if out.exists():
            continue
        img = render_crv_frame(root, s, camera, a, target_vertices)
        with atomic_path(out) as tmp:
            Image.fromarray(img).save(tmp, format="PNG")
        done += 1
    return done
