"""The on-disk schema: every group and array a grasplab store may hold, with units and frames.

A *store* is one Zarr v3 group on disk. Its root attributes hold ``grasplab`` =
``{"schema_version", "kind", "dims", "complete", "groups", ...}``. A store holds the groups its
*kind* requires (and possibly optional ones):

========== ========================================= ==========================
kind       groups                                    written by
========== ========================================= ==========================
library    objects, stable_poses                     ``datagen objects``
grasps     grasp_objects, object_grasps              ``datagen grasps`` / ``register-grasps``
scenes     scenes, scene_objects, grasps             ``datagen scenes``
views      views, view_grasps                        ``datagen render``
========== ========================================= ==========================

Layout rules (diffusion_policy style):

* Every array of a group shares the group's leading axis (one row per object, scene, grasp...).
* Ragged relations are flat child groups plus an ``*_ends`` array in the parent: the rows of
  child group ``C`` that belong to parent row ``i`` are ``ends[i-1]:ends[i]`` (``ends[-1]`` of
  the first row is 0). See :data:`RAGGED`.
* Chunks run along the leading axis only; every array is zstd-compressed.
* Transforms are named ``<to>_from_<from>``: ``world_from_cam @ p_cam = p_world``.
* Trailing dimensions given as letters (``"H"``, ``"W"``, ``"N"``, ``"C"``) are fixed per store
  and recorded in the ``dims`` attribute.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from grasplab_core.version import parse_version

KINDS: dict[str, tuple[str, ...]] = {
    "library": ("objects", "stable_poses"),
    "grasps": ("grasp_objects", "object_grasps"),
    "scenes": ("scenes", "scene_objects", "grasps"),
    "views": ("views", "view_grasps"),
}
"""Store kind -> groups it must hold."""


@dataclass(frozen=True)
class ArraySpec:
    """One array of a group.

    Attributes:
        name: array name inside its group.
        dtype: numpy dtype string (``"str"`` for variable-length UTF-8).
        shape: trailing shape after the leading axis; ints are fixed, letters come from ``dims``.
        unit: physical unit ("m", "kg", "rad", "1" for dimensionless, "index", "label").
        frame: coordinate frame of geometric quantities ("" when not geometric).
        doc: meaning, including label provenance.
        required: whether every store of the group's kind must hold it.
        since: schema version that introduced it (under this name).
        formerly: its name in stores of a schema older than ``since`` (a rename: such a store is
            read under ``name`` from the array ``formerly``, see :func:`stored_name`); "" when new.
        chunk_rows: rows per chunk when it differs from the group's (big per-row arrays such as
            depth images are chunked one row each, so that parallel writers never share a chunk).
    """

    name: str
    dtype: str
    shape: tuple[int | str, ...]
    unit: str
    frame: str
    doc: str
    required: bool = True
    since: str = "1.0"
    chunk_rows: int | None = None
    formerly: str = ""

    def trailing_shape(self, dims: dict[str, int]) -> tuple[int, ...]:
        """Resolve letter dimensions with a store's ``dims``."""
        out = []
        for d in self.shape:
            if isinstance(d, str):
                if d not in dims:
                    raise KeyError(d)
                out.append(int(dims[d]))
            else:
                out.append(d)
        return tuple(out)

    @property
    def np_dtype(self) -> np.dtype:
        """The numpy dtype (StringDType for ``"str"``)."""
        if self.dtype == "str":
            return np.dtypes.StringDType()
        return np.dtype(self.dtype)


@dataclass(frozen=True)
class GroupSpec:
    """A group: arrays sharing one leading axis.

    Attributes:
        name: group path in the store.
        axis: name of the leading axis (for docs and error messages).
        doc: what one row is.
        arrays: its arrays.
        chunk_rows: rows per chunk along the leading axis.
    """

    name: str
    axis: str
    doc: str
    arrays: tuple[ArraySpec, ...]
    chunk_rows: int = 4096
    by_name: dict[str, ArraySpec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "by_name", {a.name: a for a in self.arrays})


def _a(name: str, dtype: str, shape: tuple[int | str, ...], unit: str, frame: str, doc: str,
       required: bool = True, chunk_rows: int | None = None, since: str = "1.0", formerly: str = "") -> ArraySpec:
    return ArraySpec(name, dtype, shape, unit, frame, doc, required, since=since, chunk_rows=chunk_rows,
                     formerly=formerly)


def stored_name(spec: ArraySpec, schema_version: str) -> str:
    """The name ``spec``'s array has in a store of ``schema_version``: ``spec.formerly`` in a store
    older than the rename (``spec.since``), else ``spec.name``. The migration of older majors: the
    values and their meaning are the same, only the name changed."""
    if spec.formerly and parse_version(str(schema_version)) < parse_version(spec.since):
        return spec.formerly
    return spec.name


def stored_names(group: str, schema_version: str) -> dict[str, str]:
    """``{name: name in the store}`` of ``group``'s arrays in a store of ``schema_version``."""
    return {a.name: stored_name(a, schema_version) for a in GROUPS[group].arrays}


def chunk_rows(group: str, array: str) -> int:
    """Rows per chunk of ``group/array`` along the leading axis."""
    g = GROUPS[group]
    return g.by_name[array].chunk_rows or g.chunk_rows


T44 = (4, 4)

GROUPS: dict[str, GroupSpec] = {
    g.name: g
    for g in [
        GroupSpec(
            "objects", "O", "one object of the library, repaired to a single watertight piece",
            (
                _a("name", "str", (), "", "", "unique object name, e.g. 'random_007' or 'mug'"),
                _a("split", "str", (), "", "", "benchmark split: 'seen', 'similar' or 'novel'"),
                _a("source", "str", (), "", "", "where the mesh came from (path or 'pybullet_data:...')"),
                _a("mesh_path", "str", (), "", "object", "repaired watertight mesh, relative to the store's parent folder, in metres"),
                _a("hull_path", "str", (), "", "object", "coacd convex hulls (one .obj with one body per hull), relative; '' when not computed"),
                _a("scale", "f8", (), "1", "", "factor applied to the source mesh units to get metres"),
                _a("mass", "f8", (), "kg", "", "mass = density x volume"),
                _a("density", "f8", (), "kg/m^3", "", "density used for mass and simulation"),
                _a("friction", "f8", (), "1", "", "Coulomb friction coefficient for simulation"),
                _a("volume", "f8", (), "m^3", "", "volume of the watertight mesh"),
                _a("com", "f8", (3,), "m", "object", "centre of mass"),
                _a("inertia", "f8", (3, 3), "kg m^2", "object", "inertia tensor about the centre of mass"),
                _a("extents", "f8", (3,), "m", "object", "axis-aligned bounding-box extents"),
                _a("n_vertices", "i4", (), "1", "", "vertices of the repaired mesh"),
                _a("n_hulls", "i4", (), "1", "", "number of convex hulls (0 when not computed)"),
                _a("stable_pose_ends", "i8", (), "index", "", "end offsets into stable_poses"),
            ),
            chunk_rows=1024,
        ),
        GroupSpec(
            "stable_poses", "P", "one resting pose of an object on a horizontal plane z = 0",
            (
                _a("support_from_object", "f8", T44, "m", "support<-object", "pose that rests the object on the plane z = 0 (trimesh.poses.compute_stable_poses)"),
                _a("probability", "f8", (), "1", "", "probability of the pose under random drops (sums to 1 per object)"),
            ),
        ),
        GroupSpec(
            "grasp_objects", "GO", "one object's grasp file registered in a grasps store (since 1.1)",
            (
                _a("name", "str", (), "", "", "object name (the library's, or the ACRONYM file stem)", since="1.1"),
                _a("split", "str", (), "", "", "the library split of the object; 'unknown' without a library", since="1.1"),
                _a("grasp_file", "str", (), "", "", "the object's ACRONYM-layout .h5, relative to the store's parent folder", since="1.1"),
                _a("simulator", "str", (), "", "", "label provenance: 'pybullet' (ours) or 'flex' (ACRONYM)", since="1.1"),
                _a("success_rate", "f8", (), "1", "", "fraction of the object's grasps that succeeded", since="1.1"),
                _a("grasp_ends", "i8", (), "index", "", "end offsets into object_grasps", since="1.1"),
            ),
            chunk_rows=1024,
        ),
        GroupSpec(
            "object_grasps", "OG", "one grasp of an isolated object (ACRONYM hand frame: x closing, z approach, origin at the hand base)",
            (
                _a("obj_from_grasp", "f8", T44, "m", "object<-grasp", "hand-base pose in the object's frame", since="1.1"),
                _a("success", "bool", (), "label", "", "the physics label (grasps/qualities/<simulator>/object_in_gripper)", since="1.1"),
                _a("chord_width", "f4", (), "m", "", "antipodal chord the sampler found (our files only)", required=False, since="1.1"),
            ),
            chunk_rows=16384,
        ),
        GroupSpec(
            "scenes", "S", "one cluttered scene: a support and objects resting on it",
            (
                _a("support_extents", "f8", (3,), "m", "support", "box extents of the support"),
                _a("world_from_support", "f8", T44, "m", "world<-support", "pose of the support box centre"),
                _a("seed", "i8", (), "1", "", "seed the scene was generated from"),
                _a("object_ends", "i8", (), "index", "", "end offsets into scene_objects"),
                _a("grasp_ends", "i8", (), "index", "", "end offsets into grasps"),
            ),
            chunk_rows=1024,
        ),
        GroupSpec(
            "scene_objects", "K", "one object placed in a scene",
            (
                _a("object_index", "i4", (), "index", "", "row in the library's objects group"),
                _a("object_name", "str", (), "", "", "the library object's name (for readers without the library)"),
                _a("world_from_object", "f8", T44, "m", "world<-object", "object pose in the scene"),
            ),
        ),
        GroupSpec(
            "grasps", "G", "one Franka Panda grasp in a scene (ACRONYM hand frame: x closing, z approach, origin at the hand base)",
            (
                _a("world_from_grasp", "f4", T44, "m", "world<-grasp", "hand-base pose"),
                _a("contacts", "f4", (2, 3), "m", "world", "finger contacts of the simplified fork (left, right): first hits of rays from the pad centres along the closing axis; perturbed grasps carry their source's contacts moved with the hand"),
                _a("contact_width", "f4", (), "m", "", "the distance between the two finger contacts (not the gripper opening, which is the Panda's 0.08 m when a grasp is checked); 'width' before 2.0", since="2.0", formerly="width"),
                _a("scene_object", "i4", (), "index", "", "row of the grasped object within its scene's scene_objects"),
                _a("object_grasp", "i8", (), "index", "", "row of the grasp in the object's grasp file; -1 for perturbed grasps"),
                _a("physics_success", "bool", (), "label", "", "object grasp succeeded in isolation (pybullet shake test, or FleX for ACRONYM files); false for perturbed grasps, which were never simulated"),
                _a("collision_free", "bool", (), "label", "", "the Panda collision mesh does not collide with the scene (python-fcl)"),
                _a("col_label", "i1", (), "label", "", "FORK01-COL label: 0 valid, 1 colliding, -1 not part of the COL set"),
                _a("col_kind", "i1", (), "label", "", "0 valid, 1 successful-in-isolation but colliding in clutter, 2 perturbed valid grasp, -1 none"),
                _a("source_grasp", "i8", (), "index", "", "for perturbed grasps, the row (in this group) of the valid grasp they came from; -1 otherwise"),
            ),
            chunk_rows=16384,
        ),
        GroupSpec(
            "views", "V", "one rendered depth view of a scene",
            (
                _a("scene_index", "i8", (), "index", "", "row of the scene in the scenes store"),
                _a("depth", "f4", ("H", "W"), "m", "cam", "depth along the optical axis; 0 = no return", chunk_rows=1),
                _a("segmentation", "i2", ("H", "W"), "label", "", "-1 no hit, 0 support, k+1 = k-th object of the scene", chunk_rows=1),
                _a("intrinsics", "f8", (3, 3), "px", "cam", "pinhole matrix K (OpenCV: x right, y down, z forward)"),
                _a("world_from_cam", "f8", T44, "m", "world<-cam", "camera pose (OpenCV camera frame)"),
                _a("points", "f4", ("N", 3), "m", "cam", "N points sampled from the back-projected depth", chunk_rows=1),
                _a("point_instance", "i2", ("N",), "label", "", "segmentation label of each point", chunk_rows=1),
                _a("point_grasp", "i4", ("N",), "index", "", "grasp a positive point inherits (row within the view's view_grasps); -1 negative", chunk_rows=1),
                _a("grasp_ends", "i8", (), "index", "", "end offsets into view_grasps"),
                _a("point_features", "f4", ("N", "C"), "1", "", "optional extra channels (e.g. curvature RGB); names in attrs 'feature_names'", required=False, chunk_rows=1),
            ),
            chunk_rows=4096,
        ),
        GroupSpec(
            "view_grasps", "VG", "a scene grasp seen from one view, in that camera's frame",
            (
                _a("cam_from_grasp", "f4", T44, "m", "cam<-grasp", "hand-base pose in the camera frame"),
                _a("contacts", "f4", (2, 3), "m", "cam", "finger contacts"),
                _a("contact_width", "f4", (), "m", "", "the distance between the two finger contacts (as grasps.contact_width); 'width' before 2.0", since="2.0", formerly="width"),
                _a("col_label", "i1", (), "label", "", "copied from grasps.col_label"),
                _a("visible", "bool", (), "label", "", "a contact maps to a sampled point within the contact radius"),
                _a("scene_grasp", "i8", (), "index", "", "row in the scenes store's grasps group"),
            ),
            chunk_rows=16384,
        ),
    ]
}


@dataclass(frozen=True)
class RaggedSpec:
    """``parent.ends`` are end offsets of ``parent``'s rows into group ``child``."""

    parent: str
    ends: str
    child: str


RAGGED: tuple[RaggedSpec, ...] = (
    RaggedSpec("grasp_objects", "grasp_ends", "object_grasps"),
    RaggedSpec("objects", "stable_pose_ends", "stable_poses"),
    RaggedSpec("scenes", "object_ends", "scene_objects"),
    RaggedSpec("scenes", "grasp_ends", "grasps"),
    RaggedSpec("views", "grasp_ends", "view_grasps"),
)


def spec_as_markdown() -> str:
    """Render the schema as Markdown tables (docs/schema.md is generated from this)."""
    lines = []
    for kind, groups in KINDS.items():
        lines.append(f"### kind `{kind}`: groups {', '.join(f'`{g}`' for g in groups)}\n")
    for g in GROUPS.values():
        lines.append(f"\n### group `{g.name}` (axis {g.axis}): {g.doc}\n")
        lines.append("| array | dtype | shape | unit | frame | meaning |")
        lines.append("|---|---|---|---|---|---|")
        for a in g.arrays:
            shape = "(" + ", ".join([g.axis, *[str(d) for d in a.shape]]) + ")"
            opt = "" if a.required else " *(optional)*"
            lines.append(f"| `{a.name}` | {a.dtype} | {shape} | {a.unit} | {a.frame} | {a.doc}{opt} |")
    lines.append("\n### ragged relations\n")
    for r in RAGGED:
        lines.append(f"- `{r.parent}/{r.ends}` -> rows of `{r.child}`")
    return "\n".join(lines) + "\n"
