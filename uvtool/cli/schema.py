"""``uvtool schema``: print the JSON Schema of one of uvtool's JSON outputs."""

from __future__ import annotations

import click

from ..schemas import SCHEMAS, load_schema
from .options import emit_json


@click.command("schema")
@click.argument("name", type=click.Choice(SCHEMAS))
def command(name: str):
    """Print the JSON Schema (draft 2020-12) of output NAME.

    \b
    report   uvtool analyze
    info     uvtool info --json

    \b
    Example:
      uvtool schema report > report.schema.json
    """
    emit_json(load_schema(name))
