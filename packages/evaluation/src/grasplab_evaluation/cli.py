"""``evaluation``: command-line interface (heavy imports stay inside the commands)."""

from __future__ import annotations

import json
import sys

import click
from grasplab_core.errors import GrasplabError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="grasplab-evaluation")
def cli() -> None:
    """GraspNet-1Billion AP, collision and refinement metrics: score predictions against scenes stores."""


@cli.command()
@click.argument("store", type=click.Path(exists=True))
def info(store: str) -> None:
    """Open a store through the shared schema (version-checked) and print its kind and row counts.

    \b
    evaluation info data/shards.zarr
    """
    from grasplab_core.store import open_store

    st = open_store(store)
    click.echo(json.dumps({"kind": st.kind, "schema_version": st.header["schema_version"],
                           "counts": {g: st.n(g) for g in st.root.group_keys()}}, indent=2))


def main() -> None:
    """Entry point: errors raised on purpose print one line and exit 2."""
    try:
        cli(standalone_mode=False)
    except click.exceptions.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except GrasplabError as e:
        click.echo(f"error: {e}", err=True)
        sys.exit(2)
