"""How the three command-line tools (``datagen``, ``models``, ``evaluation``) end a command.

A command prints its result and exits 0, or prints **one line** on stderr and exits with

* **2**, a usage error: an unknown, missing, conflicting or out-of-range option (click's
  ``UsageError`` / ``BadParameter``, or :class:`~grasplab_core.errors.OptionError`), named;
* **1**, a data error: a file, store or checkpoint that is missing, damaged, of the wrong kind or
  unwritable (:class:`~grasplab_core.errors.GrasplabError`, ``OSError``), named, with what to do;
* **130**, interrupted (Ctrl-C).

Nothing else reaches the terminal as a traceback: an unexpected exception is one line too, naming
its type (``GRASPLAB_TRACEBACK=1`` shows the traceback, for bug reports). Warnings print as one
``warning:`` line each. click is imported by the tools, not by the core package.
"""

from __future__ import annotations

import os
import sys
import warnings
from pathlib import Path
from typing import Any

from grasplab_core.errors import GrasplabError, OptionError

EXIT_DATA, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 130


def one_line(text: str) -> str:
    """``text`` with its line breaks folded (an error is one line)."""
    return "; ".join(part.strip() for part in str(text).strip().splitlines() if part.strip())


def _show_warning(message: Any, category: type, filename: str, lineno: int, file: Any = None,
                  line: str | None = None) -> None:
    # ours (UserWarning) say what to do; anything else is a library's, named so it can be traced
    kind = "" if category is UserWarning else f"{category.__name__} ({Path(filename).name}:{lineno}): "
    print(f"warning: {kind}{one_line(str(message))}", file=sys.stderr if file is None else file)


def _close_progress_bars() -> None:
    """End the progress bars a failed command left open, so the error starts its own line."""
    tqdm = sys.modules.get("tqdm")
    for bar in list(getattr(getattr(tqdm, "tqdm", None), "_instances", ()) or ()):
        try:
            bar.close()
        except Exception:  # noqa: BLE001, S110 - a bar that cannot close is no reason to hide the error
            pass


def _fail(msg: str, code: int) -> None:
    _close_progress_bars()
    print(f"error: {one_line(msg)}", file=sys.stderr)
    sys.exit(code)


def run(cli: Any, prog: str, argv: list[str] | None = None) -> None:
    """Run a click group as a program: its result, or one line and the exit status above."""
    import click

    warnings.showwarning = _show_warning
    try:
        cli.main(args=argv, prog_name=prog, standalone_mode=False)
    except (click.exceptions.Abort, KeyboardInterrupt):
        _fail("interrupted", EXIT_INTERRUPTED)
    except click.exceptions.UsageError as e:
        where = e.ctx.command_path if e.ctx is not None else prog
        _fail(f"{e.format_message()} (see `{where} --help`)", EXIT_USAGE)
    except click.exceptions.ClickException as e:
        _fail(e.format_message(), e.exit_code or EXIT_DATA)
    except OptionError as e:
        _fail(str(e), EXIT_USAGE)
    except GrasplabError as e:
        _fail(str(e), EXIT_DATA)
    except SystemExit:
        raise
    except Exception as e:  # noqa: BLE001 - the last line of defence against a traceback
        if isinstance(e, OSError):
            where = f"{e.filename}: " if getattr(e, "filename", None) else ""
            _fail(f"{where}{e.strerror or e}; check the path and its permissions (or free disk space)", EXIT_DATA)
        if os.environ.get("GRASPLAB_TRACEBACK"):
            raise
        _fail(f"internal error in `{prog} {' '.join(sys.argv[1:2])}`: {type(e).__name__}: {str(e)[:200]}; "
              "please report it with the command line (GRASPLAB_TRACEBACK=1 shows where)", EXIT_DATA)


def tool(prog: str, package: str, doc: str, info: bool = True) -> Any:
    """The click group of a grasplab tool: ``-h``, ``--version`` of ``package`` and (with ``info``) the shared
    ``PROG info STORE`` command (a store's kind, schema version and row counts, version-checked).

    Run it with :func:`run` (``main() = run(cli, prog)``).
    """
    import click

    @click.group(name=prog, help=doc, context_settings={"help_option_names": ["-h", "--help"]})
    @click.version_option(package_name=package)
    def group() -> None:
        pass

    if info:
        @group.command("info", help="Open a store through the shared schema (version-checked) and print its kind "
                                    f"and row counts.\n\n\b\n{prog} info data/shards.zarr")
        @click.argument("store", type=click.Path(exists=True))
        def info_cmd(store: str) -> None:
            import json

            from grasplab_core.store import open_store

            st = open_store(store)
            click.echo(json.dumps({"kind": st.kind, "schema_version": st.header["schema_version"],
                                   "counts": {g: st.n(g) for g in st.root.group_keys()}}, indent=2))
    return group


def writable_folder(path: str | os.PathLike, option: str) -> None:
    """Create ``path`` (a folder an option names) and check that files can be written in it, before
    any work is done (a command must not fail at its end for want of a writable ``--out``).

    Raises:
        InputError: naming the option, the path and the reason.
    """
    from grasplab_core.errors import InputError

    p = Path(path)
    probe = p / f".write-test-{os.getpid()}"
    try:
        p.mkdir(parents=True, exist_ok=True)
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise InputError(f"{option} {p}: cannot write there ({e.strerror or e}); choose a writable folder") from None
