"""Errors with messages that say what went wrong, where, and what to do about it.

The command-line tools print one of these as one ``error:`` line (:mod:`grasplab_core.cli`):
:class:`OptionError` exits 2 (usage), every other :class:`GrasplabError` exits 1 (data).
"""

from __future__ import annotations


class GrasplabError(Exception):
    """Base class of every error grasplab raises on purpose (never a library traceback)."""


class SchemaVersionError(GrasplabError):
    """A store was written with a schema major this reader cannot read."""


class StoreError(GrasplabError):
    """A store is missing, incomplete, of the wrong kind or malformed."""


class InputError(GrasplabError):
    """A user-supplied file or argument is unusable."""


class OptionError(InputError):
    """A command-line option is unusable (out of range, unknown value): a usage error, exit status 2."""


class MissingExtraError(GrasplabError):
    """An optional extra of grasplab-core is not installed: the message names the ``pip install`` that adds it."""


def missing_extra(extra: str, module: str, cause: ImportError) -> MissingExtraError:
    """The one-line error of a core module whose extra is missing (raise it ``from None``).

    Args:
        extra: the extra of ``grasplab-core`` the module needs (``parallel``, ``collision``).
        module: the module that needs it (``grasplab_core.parallel``).
        cause: the ImportError of the missing import; its module name goes into the message.
    """
    what = getattr(cause, "name", None) or str(cause)
    return MissingExtraError(f"{module} needs {what}, which is not installed: "
                             f"pip install 'grasplab-core[{extra}]'")
