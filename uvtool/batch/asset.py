"""One asset of a batch: run the steps in a scratch folder, move the outputs into
place, and describe what happened as one JSON-ready result.

:func:`run_job` is what every executor runs (in a long-lived worker process
or a Dask worker); it never raises for a problem of the asset itself.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import time
from dataclasses import dataclass

import click

from .._version import __version__
from ..errors import GateFailed, UVToolError
from ..files import TEMP_SUFFIX
from .steps import Step, run_step

__all__ = ["Job", "job_key", "run_job", "discard_outputs", "SCRATCH", "analyze_summary", "peak_rss_mb",
           "reset_peak_rss"]

SCRATCH = ".uvtool-scratch"  # OUTDIR/.uvtool-scratch: the Dask executor's status files


@dataclass(frozen=True)
class Job:
    """What a worker needs to process one asset.

    Attributes
    ----------
    index : int
        Position in the batch (orders results.jsonl after a resume).
    input : str
        Absolute path of the mesh.
    rel : str
        Its path relative to the input root it was found under: the outputs
        go to ``OUTDIR/rel/`` (a folder named after the file).
    outdir : str
    steps : tuple of Step
    key : str
        :func:`job_key`: the input's bytes, the steps and the uvtool version.
    fail_if : tuple of str
        Gates evaluated against the asset's analyze report.
    """

    index: int
    input: str
    rel: str
    outdir: str
    steps: tuple[Step, ...]
    key: str
    fail_if: tuple[str, ...] = ()


def job_key(path: str, steps: tuple[Step, ...], fail_if: tuple[str, ...] = ()) -> str:
    """sha256 of the input's bytes, the canonical steps, the gates and the uvtool version."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    h.update(b"\0" + __version__.encode())
    for step in steps:
        h.update(b"\0" + step.canonical.encode())
    for gate in fail_if:
        h.update(b"\0gate " + gate.encode())
    return h.hexdigest()


def analyze_summary(report: dict | None) -> dict | None:
    """The figures results.jsonl carries from an analyze-shaped report (analyze, unwrap, pack)."""
    if not report or "injectivity" not in report:
        return None
    return {
        "charts": report["charts"]["count"],
        "stretch_l2": report["distortion"]["stretch_l2"],
        "flips": report["injectivity"]["flipped_faces"],
        "overlaps": report["injectivity"]["overlapping_face_pairs"],
        "utilization": report["texels"]["utilization"],
    }


def reset_peak_rss() -> None:
    """Reset this process's peak resident set size (Linux: /proc/self/clear_refs), so the
    next reading is the peak of the next asset, not of the worker's life."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pass


def peak_rss_mb() -> float | None:
    """Peak resident set size since the last :func:`reset_peak_rss`, in MB (None where unknown)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return round(int(line.split()[1]) / 1024, 1)
    except OSError:
        pass
    return None


def run_job(job: Job) -> dict:
    """Process one asset; returns its results.jsonl record (status ok, failed or gated).

    The steps run with OUTDIR as the working directory and write straight into
    ``OUTDIR/rel/`` (each file atomically), reading the previous step's output
    by its path relative to OUTDIR: so every report names the same paths in
    every run, wherever OUTDIR is. An asset that fails leaves none of its
    files behind, and one starts from a clean folder (:func:`discard_outputs`:
    a run killed mid-write leaves a temporary file). Crashes and time-outs
    cannot be reported from inside: the executor that notices them writes
    those records and discards the files.
    """
    import json

    start = time.perf_counter()
    reset_peak_rss()
    record = {"input": job.input, "output_dir": job.rel, "status": "ok", "error": None, "key": job.key}
    written: list[str] = []
    notes: list[str] = []
    summary_report = None
    cwd = os.getcwd()
    discard_outputs(job)
    try:
        os.chdir(job.outdir)
        os.makedirs(job.rel, exist_ok=True)
        mesh = job.input
        for step in job.steps:
            try:
                mesh_out, report_out, step_warnings = run_step(step, mesh, job.rel)
            finally:
                written += [n for n in _files_of(step, job.rel) if n not in written]
            notes += [f"{step.label}: {w}" for w in step_warnings]
            if report_out and os.path.exists(report_out):
                with open(report_out) as fh:
                    report = json.load(fh)
                if "injectivity" in report:
                    summary_report = report
            if mesh_out:
                mesh = mesh_out
        if job.fail_if:
            from ..metrics.gates import failed_gates, parse_gate

            if summary_report is None:
                raise UVToolError("--fail-if needs an analyze, unwrap or pack step (nothing measured the layout)")
            failed = failed_gates([parse_gate(g) for g in job.fail_if], summary_report)
            if failed:
                record["status"], record["error"] = "gated", "quality gate failed: " + " | ".join(failed)
    except GateFailed as exc:  # an analyze step's own --fail-if: its report is kept, as the CLI keeps it
        record["status"], record["error"] = "gated", str(exc)
    except (UVToolError, click.ClickException) as exc:
        record["status"] = "failed"
        record["error"] = exc.format_message() if isinstance(exc, click.ClickException) else str(exc)
    except MemoryError:
        record["status"], record["error"] = "failed", "out of memory"
    except Exception as exc:  # noqa: BLE001 (one bad asset never stops the batch)
        record["status"] = "failed"
        record["error"] = f"unexpected {type(exc).__name__}: {exc} (a bug in uvtool)"
    finally:
        if record["status"] == "failed":
            discard_outputs(job)
            written = []
        os.chdir(cwd)
    record["outputs"] = written
    record["warnings"] = notes
    record["summary"] = analyze_summary(summary_report) if record["status"] != "failed" else None
    record["seconds"] = round(time.perf_counter() - start, 3)
    record["peak_rss_mb"] = peak_rss_mb()
    return record


def discard_outputs(job: Job) -> None:
    """Remove what ``job``'s steps leave in ``OUTDIR/rel/``: their outputs, and the
    temporary files of writes that were cut off (``.NAME.XXXXXX.uvtool-tmp``, left
    when a worker is killed or crashes mid-write). Other files there stay."""
    folder = os.path.join(job.outdir, job.rel)
    ours = {os.path.basename(p) for step in job.steps for p in step.argv("input", folder)[1:] if p}
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        if entry.name in ours or (entry.name.startswith(".") and entry.name.endswith(TEMP_SUFFIX)):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)


def _files_of(step: Step, folder: str) -> list[str]:
    """The files ``step`` wrote into ``folder`` (paths relative to OUTDIR)."""
    _, mesh_out, report_out = step.argv("input", folder)
    return [p for p in (mesh_out, report_out) if p and os.path.exists(p)]
