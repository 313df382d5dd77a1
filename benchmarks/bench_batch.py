"""Batch throughput: what `uvtool batch` gains over one process per asset.

Prints one JSON object with, on this machine in one run:

* assets per minute over ../shared/corpus with --jobs 1 and --jobs 2 (goal: >= 1.7x);
* the per-asset overhead of `batch --jobs 1` against running the same steps
  in-process one asset after another (goal: <= 50 ms per asset);
* the process executor against Dask on a LocalCluster (goal: Dask within 15%);
* N `info` steps as a shell loop of `uvtool info` against one `uvtool batch`
  with its default --jobs (the CPU count) and with --jobs 1 (goal: >= 10x faster).

Usage: python benchmarks/bench_batch.py [--steps STEPS] [--info-count 300] [--skip-dask]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus"
DEFAULT_STEPS = "project cubemap; analyze --resolution 512"
UVTOOL = [sys.executable, "-c", "import sys; from uvtool.cli.main import main; sys.argv[0] = 'uvtool'; main()"]


def batch_seconds(inputs: list[str], steps: str, outdir: str, jobs: int, executor: str = "process") -> tuple[float, dict]:
    shutil.rmtree(outdir, ignore_errors=True)
    t = time.perf_counter()
    out = subprocess.run([*UVTOOL, "batch", *inputs, "-o", outdir, "--steps", steps, "--jobs", str(jobs),
                          "--executor", executor, "--quiet"], capture_output=True, text=True)
    seconds = time.perf_counter() - t
    if out.returncode not in (0, 1):
        raise SystemExit(f"batch failed ({out.returncode}): {out.stderr}")
    return seconds, json.loads(out.stdout)


def in_process_seconds(inputs: list[str], steps: str, outdir: str) -> float:
    """The same steps on the same assets, one after another in this process (after a warm-up)."""
    from uvtool.batch import find_assets, parse_steps
    from uvtool.batch.asset import Job, run_job

    parsed = tuple(parse_steps(steps))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assets = find_assets(inputs)
    shutil.rmtree(outdir, ignore_errors=True)
    os.makedirs(outdir)
    run_job(Job(-1, assets[0].path, "warmup", outdir, parsed, "", ()))  # compile and load outside the timing
    t = time.perf_counter()
    for i, a in enumerate(assets):
        run_job(Job(i, a.path, a.rel, outdir, parsed, "", ()))
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", default=DEFAULT_STEPS)
    ap.add_argument("--info-count", type=int, default=300)
    ap.add_argument("--skip-dask", action="store_true")
    args = ap.parse_args()
    if not CORPUS.is_dir():
        raise SystemExit(f"needs the corpus at {CORPUS}")
    work = Path(tempfile.mkdtemp(prefix="uvtool-bench-batch-"))
    inputs = [str(CORPUS)]
    tiny = [str(CORPUS / "zero_area_face.obj")]  # one face: what a batch costs before any real work
    out = {"benchmark": "batch", "steps": args.steps, "cpus": os.cpu_count()}
    f1, _ = batch_seconds(tiny, args.steps, str(work / "t1"), 1)
    f2, _ = batch_seconds(tiny, args.steps, str(work / "t2"), 2)
    s1, sum1 = batch_seconds(inputs, args.steps, str(work / "j1"), 1)
    s2, sum2 = batch_seconds(inputs, args.steps, str(work / "j2"), 2)
    n = sum1["assets"]
    out["corpus"] = {"assets": n, "status_jobs1": sum1["status"], "seconds_jobs1": round(s1, 2),
                     "seconds_jobs2": round(s2, 2), "assets_per_minute_jobs1": round(n / s1 * 60, 1),
                     "assets_per_minute_jobs2": round(n / s2 * 60, 1), "speedup_jobs2": round(s1 / s2, 2),
                     "start_up_seconds_jobs1": round(f1, 2), "start_up_seconds_jobs2": round(f2, 2),
                     "speedup_jobs2_after_start_up": round((s1 - f1) / (s2 - f2), 2), "goal_speedup": 1.7}
    s_lib = in_process_seconds(inputs, args.steps, str(work / "lib"))
    out["overhead"] = {"in_process_seconds": round(s_lib, 2), "batch_jobs1_seconds": round(s1, 2),
                       "batch_start_up_seconds": round(f1, 2),
                       "per_asset_ms": round((s1 - f1 - s_lib) / n * 1000, 1),
                       "per_asset_ms_with_start_up": round((s1 - s_lib) / n * 1000, 1), "goal_ms": 50,
                       "note": "start-up: a batch of one one-face asset (process start, worker import, numba "
                               "cache loads); the in-process run is timed after a warm-up asset"}
    if not args.skip_dask:
        fd, _ = batch_seconds(tiny, args.steps, str(work / "td"), 2, "dask")
        sd, _ = batch_seconds(inputs, args.steps, str(work / "dask"), 2, "dask")
        out["dask"] = {"process_jobs2_seconds": round(s2, 2), "dask_jobs2_seconds": round(sd, 2),
                       "dask_over_process": round(sd / s2, 3), "dask_start_up_seconds": round(fd, 2),
                       "dask_over_process_after_start_up": round((sd - fd) / (s2 - f2), 3), "goal": 1.15}
    small = work / "small"
    small.mkdir()
    for k in range(args.info_count):
        shutil.copy(ROOT / "data" / "spot.obj", small / f"spot{k:04d}.obj")
    files = sorted(str(p) for p in small.iterdir())
    t = time.perf_counter()
    for f in files:
        subprocess.run([*UVTOOL, "info", f, "--json"], capture_output=True, check=True)
    loop = time.perf_counter() - t
    sb, _ = batch_seconds([str(small)], "info", str(work / "info"), 1)
    jobs = os.cpu_count() or 1
    sd, _ = batch_seconds([str(small)], "info", str(work / "info_default"), jobs)
    out["info_loop"] = {"count": args.info_count, "shell_loop_seconds": round(loop, 2),
                        "batch_jobs1_seconds": round(sb, 2), "speedup_jobs1": round(loop / sb, 1),
                        f"batch_default_jobs{jobs}_seconds": round(sd, 2), "speedup": round(loop / sd, 1),
                        "goal_speedup": 10,
                        "note": "speedup: a shell loop against `uvtool batch` as a user runs it (--jobs defaults "
                                "to the CPU count); speedup_jobs1: with one worker"}
    shutil.rmtree(work, ignore_errors=True)
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
