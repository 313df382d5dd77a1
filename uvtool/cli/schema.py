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
    info     uvtool info --json
    report   uvtool analyze
    project  uvtool project --report
    seams    uvtool seams --json
    unwrap   uvtool unwrap --report (the analyze report plus `unwrap`)
    pack     uvtool pack --report (the analyze report plus `pack`)
    bake     uvtool bake --report
    displace uvtool displace --report
    plot     uvtool plot --report
    render   uvtool render --report
    envmap   uvtool envmap --report
    batch    uvtool batch: summary.json (also printed)
    batch-record  uvtool batch: one line of results.jsonl

    \b
    Example:
      uvtool schema report > report.schema.json
    """
    emit_json(load_schema(name))
