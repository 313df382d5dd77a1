"""``uvtool batch``: the same steps over a library of assets, in parallel, resumable."""

from __future__ import annotations

import json
import os
import re
import sys

import click

from ..errors import EXIT_ERROR, EXIT_GATE
from . import options as opt
from .limits import memory_share, size_option
from .progress import BatchProgress


@click.command("batch")
@click.argument("inputs", nargs=-1, required=True)
@click.option("-o", "--output", "outdir", required=True, type=click.Path(file_okay=False),
              help="Output folder: outputs mirror the inputs' relative paths; results.jsonl, summary.json.")
@click.option("--steps", metavar="STEPS", help='Commands to chain, ";"-separated, e.g. "unwrap auto --padding 4; analyze".')
@click.option("--recipe", type=click.Path(dir_okay=False), help='TOML file with steps = ["unwrap auto", "analyze"].')
@click.option("--jobs", "-j", type=click.IntRange(1, 1024), help="Workers, one core each [default: the CPU count].")
@click.option("--executor", type=click.Choice(["process", "dask"]), default="process", show_default=True,
              help="process: long-lived local worker processes; dask: a Dask cluster (needs uvtool[dask]).")
@click.option("--scheduler", metavar="ADDR", help="dask: an existing scheduler (tcp://HOST:PORT) instead of a local cluster.")
@click.option("--timeout", type=click.FloatRange(0, min_open=True), help="Seconds one asset may take.")
@click.option("--max-memory", callback=size_option, metavar="SIZE",
              help="Resident memory one worker may use (e.g. 4G) [default: 3/4 of physical memory / --jobs].")
@click.option("--resume", is_flag=True, help="Skip assets already done with the same input bytes, steps and uvtool version.")
@click.option("--fail-if", "fail_if", multiple=True, metavar="EXPR",
              help="Mark an asset gated (exit 3) when EXPR holds for its analyze report.")
@opt.quiet
def command(inputs, outdir, steps, recipe, jobs, executor, scheduler, timeout, max_memory, resume, fail_if, quiet):
    """Run STEPS over every mesh of INPUTS: files, folders (recursive), globs,
    @list.txt (one path a line) or - (paths on stdin).

    Each asset runs in a long-lived worker that imports uvtool once; an
    error, a crash, --timeout or --max-memory fails that asset only. Every
    asset's outputs go to OUTDIR/<its relative path>/<step>.glb|.json;
    OUTDIR/results.jsonl gets one line per asset as it finishes and
    OUTDIR/summary.json (also printed) the totals. Exit 0 when every asset
    is ok, 1 if any failed, timed out or crashed, 3 if a gate held.

    \b
    Examples:
      uvtool batch assets/ -o out/ --steps "unwrap auto --padding 4; analyze --resolution 2048"
      find lib -name '*.glb' | uvtool batch - -o out/ --steps "bake --source marble" --jobs 8
      uvtool batch @todo.txt -o out/ --recipe lightmaps.toml --resume --timeout 600
      uvtool batch scans/ -o out/ --steps "unwrap auto" --executor dask --scheduler tcp://10.0.0.5:8786
    """
    from ..batch import load_recipe, parse_steps, run

    if bool(steps) == bool(recipe):
        raise click.UsageError("give --steps or --recipe (one of them)")
    parsed = parse_steps(steps) if steps else load_recipe(recipe)
    if scheduler and executor != "dask":
        raise click.UsageError("--scheduler goes with --executor dask")
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise click.UsageError("--executor dask needs Dask: pip install 'uvtool[dask]'") from None
    n = jobs or os.cpu_count() or 1
    if max_memory is None:
        max_memory = memory_share(n)
    progress = BatchProgress(quiet)
    statuses = []
    try:
        for rec in run(inputs, parsed, outdir, jobs=n, executor=executor, scheduler=scheduler, timeout=timeout,
                       max_memory=max_memory, resume=resume, fail_if=fail_if, progress=progress):
            statuses.append(rec["status"])
    finally:
        progress.close()
    with open(os.path.join(outdir, "summary.json")) as fh:
        opt.emit_json(json.load(fh))
    if any(s in ("failed", "timeout", "crashed") for s in statuses):
        sys.exit(EXIT_ERROR)
    if "gated" in statuses:
        sys.exit(EXIT_GATE)
