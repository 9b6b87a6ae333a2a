"""The schema version and the compatibility rule checked on every open.

Rules (lerobot style, direction explicit):

* **major** changes whatever a reader could misread (a renamed/removed array, a dtype, shape,
  unit, frame or label meaning). A reader refuses any other major.
* **minor** adds optional arrays or groups. A reader of an older minor ignores what it does not
  know and warns once; a reader of a newer minor reads older data as is.

History:

* 1.0: the layout of :mod:`grasplab_core.spec`.
* 1.1: the ``grasps`` kind (``grasp_objects``, ``object_grasps``).
* 1.2: integrity (:mod:`grasplab_core.integrity`): every chunk ends its codecs with a crc32c
  checksum, the root holds a manifest of every file (size and hash) and the header a
  ``content_digest``, ``command`` and ``references`` (the digests of the stores it was built
  from). Minor: a 1.1 reader reads 1.2 stores as before (zarr checks the checksums). This reader
  reads 1.1 stores with a warning that damage to them cannot be detected, and ``validate``
  reports them unverifiable (rebuild them to get checksums).
* 2.0: names say what a thing is: ``grasps/width`` and ``view_grasps/width`` (the distance between
  the two finger contacts, never the gripper opening) are ``contact_width``. Major: a 1.x reader
  would not find the array it reads, and a ``width`` could be taken for the opening. This reader
  reads 1.x stores through a migration (:data:`MIGRATED_MAJORS`, :func:`grasplab_core.spec.stored_name`):
  an array renamed since the store's version is read under its new name from its old one, the
  values and their meaning unchanged; a 1.x reader refuses 2.0 stores (a newer major).
"""

from __future__ import annotations

import warnings

from grasplab_core.errors import SchemaVersionError

SCHEMA_VERSION = "2.0"
"""Version of the on-disk layout written by this package (separate from package versions)."""

MIGRATED_MAJORS: tuple[int, ...] = (1,)
"""Older majors this reader still reads, through the renames the spec records (``ArraySpec.formerly``)."""


def parse_version(version: str) -> tuple[int, int]:
    """Parse ``"MAJOR.MINOR"`` into a tuple of ints.

    Raises:
        SchemaVersionError: when the string is not of that form.
    """
    try:
        major, minor = (int(x) for x in str(version).split("."))
    except ValueError:
        raise SchemaVersionError(
            f"schema version {version!r} is not of the form MAJOR.MINOR; the store is not a "
            "grasplab store or its attributes are damaged (run `datagen validate` on it)"
        ) from None
    return major, minor


def check_compatible(found: str, where: str, supported: str = SCHEMA_VERSION) -> None:
    """Check that data written with schema ``found`` can be read by a reader of ``supported``.

    Args:
        found: version stored in the data.
        where: the store path, named in the message.
        supported: the reader's version (defaults to this package's).

    An older major this reader migrates (:data:`MIGRATED_MAJORS`) is compatible: its renamed
    arrays are read under their new names (:func:`grasplab_core.spec.stored_name`).

    Raises:
        SchemaVersionError: on a major mismatch, with the command that fixes it.
    """
    f_major, f_minor = parse_version(found)
    s_major, s_minor = parse_version(supported)
    if f_major < s_major and not (supported == SCHEMA_VERSION and f_major in MIGRATED_MAJORS):
        raise SchemaVersionError(
            f"{where} was written with grasplab schema {found}; this grasplab-core reads "
            f"{s_major}.x. Regenerate it with the current `datagen` (the command that made it is "
            f"in its attributes: `datagen inspect {where} --json`), or read it with "
            f"`pip install 'grasplab-core>={f_major}.0,<{f_major + 1}'`."
        )
    if f_major > s_major:
        raise SchemaVersionError(
            f"{where} was written with grasplab schema {found}, newer than this grasplab-core "
            f"({supported}). Upgrade: `pip install -U 'grasplab-core>={f_major}.0,<{f_major + 1}'`."
        )
    if f_major == s_major and f_minor > s_minor:
        warnings.warn(
            f"{where} uses schema {found}, newer than this reader's {supported}: arrays added "
            "since are ignored",
            stacklevel=3,
        )
