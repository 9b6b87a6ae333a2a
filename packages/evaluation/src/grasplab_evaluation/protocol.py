"""The GraspNet-1Billion evaluation protocol (graspnetAPI 1.2.11), every constant in one place.

Each step, in the reference's order (anchors note graspnet_eval §1.3-1.7), for one frame:

1. widths clipped to [0, ``max_width``];
2. greedy NMS: a grasp suppresses every lower-scored one closer than ``nms_translation`` AND
   ``nms_rotation`` (geodesic angle; the gripper's 180-degree twin is *not* merged);
3. each grasp goes to the object owning the model point nearest its translation (models
   voxelised at ``model_voxel``);
4. the ``per_object`` best of each object, then every grasp scoring at least the ``top_k``-th best;
5. collision / empty check against the full scene (model points + a table grid of pitch
   ``table_grid``), cropped per object to its model box grown by ``crop_margin``; any point in a
   finger or the palm collides; fewer than ``empty_points`` points between the fingers is empty;
6. force closure: the smallest friction coefficient in ``frictions`` at which both contacts of the
   closing line pass the antipodal test (angle between normal and line <= atan(mu));
7. P(k, mu) = #{successes at mu among the first min(k, n)} / k for k = 1..``top_k``; AP = the mean
   over scenes, frames, k and mu.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class Protocol:
    """Constants of the AP protocol (defaults = graspnetAPI 1.2.11).

    Attributes:
        max_width: width clip, m.
        nms_translation: NMS translation threshold, m.
        nms_rotation: NMS rotation threshold, rad (30 degrees).
        model_voxel: voxel of the object model points, m.
        per_object: grasps kept per object before the global cut.
        top_k: grasps per frame (k = 1..top_k).
        frictions: friction coefficients mu, ascending.
        height: gripper height of the collision check, m (the row's own height is ignored).
        depth_base: finger length behind the grasp point, m.
        finger_width: finger and palm thickness, m.
        crop_margin: scene points within the object's model box grown by this, m.
        empty_points: fewer points than this between the fingers is an empty grasp.
        table_grid: pitch of the table point grid, m.
        table_thickness: depth of the table grid below its top, m.
    """

    max_width: float = 0.1
    nms_translation: float = 0.03
    nms_rotation: float = 30.0 / 180.0 * 3.141592653589793
    model_voxel: float = 0.008
    per_object: int = 10
    top_k: int = 50
    frictions: tuple[float, ...] = (0.2, 0.4, 0.6, 0.8, 1.0, 1.2)
    height: float = 0.02
    depth_base: float = 0.02
    finger_width: float = 0.01
    crop_margin: float = 0.05
    empty_points: int = 10
    table_grid: float = 0.008
    table_thickness: float = 0.05

    def to_dict(self) -> dict:
        return asdict(self)

    def digest(self) -> str:
        """Hash of the constants (in every report, so that numbers are comparable)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


DEVIATIONS: tuple[str, ...] = (
    "Force closure on GraspNet-1Billion models repeats dexnet's floating-point operations on the "
    "model's textured.sdf (float32 poses through Euler degrees, float32 grid transforms, np.linspace "
    "samples, LAPACK solve and np.roots for the quadratic zero crossing, SVD plane normals, arccos "
    "angles), vectorised; models without a .sdf (our library objects) use ray casting on the triangle "
    "mesh with the hit triangle's normal instead: same closing line, same jaw travel, same antipodal "
    "test with the normal's sign ignored.",
    "Contact angles within an ulp or two of atan(mu) (e.g. normals at exactly 45 degrees on box edges) "
    "follow this numpy's arccos; graspnetAPI's verdict there depends on its numpy build and CPU "
    "(numpy 1.23 uses SVML's arccos on AVX-512 and libm's elsewhere, which differ in the last bit for "
    "a third of all inputs), so no evaluator can match it on every machine.",
    "Sample points outside the SDF grid get the distance to the grid plus ten surface thresholds; "
    "dexnet takes the distance to 1000 surface cells drawn at random (unseeded) when the model loads. "
    "Both are far from the surface; with dexnet's padding no accepted contact depends on them.",
    "The prediction folder is checked before scoring (the reference crashes mid-way): a frame "
    "without a file, an unreadable or truncated file, one of a non-numeric dtype or the wrong shape, "
    "or more rows than --max-rows is an error naming the file (--allow-missing scores missing frames "
    "zero); a file with no grasps scores zero with a warning; rows with NaN or a non-orthonormal "
    "rotation are dropped with a warning naming the file and row.",
    "Equal confidences: NMS breaks ties by row order (stable sort); the reference's std::sort leaves "
    "their order unspecified, and numpy's quicksort (the per-object and final sorts, used here too) "
    "orders ties differently across numpy versions.",
    "Frames: every annotated frame found on disk is evaluated (the reference assumes 256 per scene); "
    "scenes of the split missing on disk are skipped with a warning.",
    "Embedded datasets: the table grid covers the scene's support top (its extents), not a fixed "
    "1 m square, and object model points are area-uniform samples of the library mesh (5 per cm^2) "
    "voxelised like GraspNet's point models.",
    "The minimum friction is found from one contact computation per grasp (the smallest mu whose "
    "atan no contact angle exceeds), which equals the reference's scan from 1.2 downwards because "
    "dexnet's contacts do not depend on mu.",
)
"""Deliberate differences from graspnetAPI, listed in every report."""
