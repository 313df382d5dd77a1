"""Batch processing of asset libraries: the same steps over many meshes, in
long-lived workers (or on Dask), with crash isolation, resumption, one JSON line
per asset and a summary.

``uvtool.batch.run(inputs, steps, outdir)`` yields one record per asset as it
finishes; ``uvtool batch`` is a thin layer over it.

Files in OUTDIR
---------------
``<rel>/<step>.glb``, ``<rel>/<step>.json``
    Each asset's outputs, in a folder named after its path relative to the
    input it was found under (``rel``), each file written atomically.
``results.jsonl``
    One record per asset, appended, flushed and fsynced as each finishes
    (schema ``uvtool schema batch-record``).
``summary.json``
    Counts by status, percentiles of the summary metrics, the worst assets,
    wall time and rate (schema ``uvtool schema batch``).
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Iterator

from ..errors import UVToolError
from .asset import SCRATCH, Job, job_key
from .inputs import Asset, find_assets
from .steps import BatchUsageError, Step, load_recipe, parse_steps

__all__ = ["run", "find_assets", "parse_steps", "load_recipe", "Step", "Asset", "BatchUsageError", "summarize",
           "RESULTS", "SUMMARY", "BATCH_SCHEMA_VERSION", "STATUSES"]

RESULTS = "results.jsonl"
SUMMARY = "summary.json"
BATCH_SCHEMA_VERSION = "1.0"
STATUSES = ("ok", "failed", "timeout", "crashed", "gated")
METRICS = ("charts", "stretch_l2", "flips", "overlaps", "utilization")


def _prepare_outdir(outdir: str) -> None:
    try:
        os.makedirs(outdir, exist_ok=True)
    except OSError as exc:
        raise UVToolError(f"{outdir}: cannot create the output folder ({exc.strerror})") from None
    if not os.access(outdir, os.W_OK | os.X_OK):
        raise UVToolError(f"{outdir}: the output folder is not writable")
    shutil.rmtree(os.path.join(outdir, SCRATCH), ignore_errors=True)  # left by an interrupted run


def _read_results(path: str) -> dict[str, dict]:
    """The last complete record per input (a line torn by a kill is skipped)."""
    done: dict[str, dict] = {}
    try:
        with open(path) as fh:
            for line in fh:
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(rec, dict) and "input" in rec and "key" in rec:
                    done[rec["input"]] = rec
    except FileNotFoundError:
        pass
    return done


def _complete(rec: dict, key: str, outdir: str) -> bool:
    """Whether a recorded asset needs no work: same key, a final status, every output present."""
    if rec.get("key") != key or rec.get("status") not in STATUSES:
        return False
    return all(os.path.isfile(os.path.join(outdir, p)) for p in rec.get("outputs", []))


class _ResultsFile:
    """results.jsonl: one line per record, flushed and fsynced, so a kill loses at most the line being written."""

    def __init__(self, path: str, keep: list[dict]):
        tmp = path + ".tmp"
        with open(tmp, "w") as fh:  # the records kept by a resume, rewritten whole (no torn lines)
            for rec in keep:
                fh.write(json.dumps(rec, allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        self.fh = open(path, "a")  # noqa: SIM115 (kept open for the batch)

    def write(self, rec: dict) -> None:
        try:
            self.fh.write(json.dumps(rec, allow_nan=False) + "\n")
            self.fh.flush()
            os.fsync(self.fh.fileno())
        except OSError as exc:
            raise UVToolError(f"cannot append to {self.fh.name} ({exc.strerror}); the records before this one "
                              "are intact, --resume continues") from None

    def close(self) -> None:
        self.fh.close()


def run(inputs, steps: str | list[Step], outdir: str, *, jobs: int | None = None, executor: str = "process",
        scheduler: str | None = None, timeout: float | None = None, max_memory: int | None = None,
        resume: bool = False, fail_if: tuple[str, ...] = (), progress: Callable[[dict, int, int], None] | None = None,
        stdin=None, job_function=None) -> Iterator[dict]:
    """Run ``steps`` over every asset of ``inputs``; yield each asset's record as it finishes.

    Parameters
    ----------
    inputs : sequence of str
        Files, folders, globs, ``@list.txt``, ``-`` (see :func:`find_assets`).
    steps : str or list of Step
        ``"unwrap auto --padding 4; analyze"`` or :func:`parse_steps`'s result.
    outdir : str
    jobs : int, optional
        Workers (default: the CPU count).
    executor : {"process", "dask"}
    scheduler : str, optional
        Dask scheduler address (default: an embedded LocalCluster).
    timeout : float, optional
        Seconds one asset may take.
    max_memory : int, optional
        Bytes of resident memory one worker may use.
    resume : bool
        Skip assets whose recorded key (input bytes, steps, uvtool version)
        matches and whose outputs are all present; their records are kept.
    fail_if : tuple of str
        Gates on each asset's analyze report (status ``gated`` when one holds).
    progress : callable, optional
        ``progress(record, done, total)`` after each asset (skipped ones included).
    stdin : file, optional
        Where ``-`` reads paths from (default ``sys.stdin``).
    job_function : callable, optional
        A module-level replacement for :func:`uvtool.batch.asset.run_job`
        (``Job -> record``), run in the workers; for tests and extensions.

    Yields
    ------
    dict
        The results.jsonl record of each asset (skipped ones first, with
        ``"resumed": true``). When the iteration ends, summary.json is written.
    """
    steps = parse_steps(steps) if isinstance(steps, str) else list(steps)
    if fail_if:
        from ..metrics.gates import parse_gate
        from ..schemas import load_schema

        for text in fail_if:
            parse_gate(text).check_keys(load_schema("report"))
    if executor not in ("process", "dask"):
        raise BatchUsageError(f"unknown executor {executor!r} (process or dask)")
    assets = find_assets(inputs, stdin=stdin)
    outdir = os.path.abspath(outdir)
    _prepare_outdir(outdir)
    start = time.perf_counter()
    results_path = os.path.join(outdir, RESULTS)
    previous = _read_results(results_path) if resume else {}
    todo, kept, records = [], [], []
    for index, asset in enumerate(assets):
        try:
            key = job_key(asset.path, tuple(steps), tuple(fail_if))
        except OSError as exc:
            raise UVToolError(f"{asset.path}: cannot read ({exc.strerror})") from None
        old = previous.get(asset.path)
        if old is not None and _complete(old, key, outdir):
            kept.append(old)
        else:
            todo.append(Job(index, asset.path, asset.rel, outdir, tuple(steps), key, tuple(fail_if)))
    # Largest files first: the longest assets start early, so the last worker does not finish
    # alone long after the others (longest-processing-time-first scheduling).
    todo.sort(key=lambda job: (-os.path.getsize(job.input), job.index))
    out = _ResultsFile(results_path, kept)
    total, done = len(assets), 0
    try:
        for rec in kept:
            records.append(rec)
            done += 1
            if progress:
                progress(rec, done, total)
            yield {**rec, "resumed": True}
        if todo:
            n = max(1, jobs or os.cpu_count() or 1)
            if executor == "dask":
                from .dask_executor import run_dask

                stream = run_dask(todo, n, scheduler, timeout, max_memory, job_function)
            else:
                from .pool import run_processes

                stream = run_processes(todo, n, timeout, max_memory, job_function)
            for rec in stream:
                out.write(rec)
                records.append(rec)
                done += 1
                if progress:
                    progress(rec, done, total)
                yield rec
    finally:
        out.close()
        shutil.rmtree(os.path.join(outdir, SCRATCH), ignore_errors=True)
    summary = summarize(records, time.perf_counter() - start, total)
    from ..io import atomic_write

    atomic_write(os.path.join(outdir, SUMMARY), (json.dumps(summary, indent=2, allow_nan=False) + "\n").encode())


def _percentiles(values: list[float]) -> dict | None:
    import numpy as np

    if not values:
        return None
    x = np.asarray(values, dtype=np.float64)
    q = np.percentile(x, [50, 90, 99])
    return {"min": float(x.min()), "p50": float(q[0]), "p90": float(q[1]), "p99": float(q[2]), "max": float(x.max())}


def summarize(records: list[dict], wall_seconds: float, total: int | None = None) -> dict:
    """summary.json of a batch: counts by status, metric percentiles, the worst assets, rate.

    Parameters
    ----------
    records : list of dict
        results.jsonl records.
    wall_seconds : float
        Of this run (resumed assets count as done at no cost).
    """
    counts = {s: sum(1 for r in records if r["status"] == s) for s in STATUSES}
    measured = [r for r in records if r.get("summary")]
    metrics = {m: _percentiles([r["summary"][m] for r in measured if r["summary"][m] is not None]) for m in METRICS}

    def worst(metric):
        ranked = sorted((r for r in measured if r["summary"][metric] is not None),
                        key=lambda r: (-r["summary"][metric], r["input"]))
        return [{"input": r["input"], metric: r["summary"][metric]} for r in ranked[:10]]

    return {
        "schema_version": BATCH_SCHEMA_VERSION,
        "assets": total if total is not None else len(records),
        "status": counts,
        "metrics": metrics,
        "worst_stretch_l2": worst("stretch_l2"),
        "worst_overlaps": worst("overlaps"),
        "wall_seconds": round(wall_seconds, 3),
        "assets_per_minute": round(len(records) / wall_seconds * 60, 2) if wall_seconds > 0 else None,
    }
