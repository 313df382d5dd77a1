"""Batch throughput: what `uvtool batch` gains over one process per asset.

Prints one JSON object with, on this machine in one run:

* assets per minute over ../shared/corpus with --jobs 1 and --jobs 2 (goal: >= 1.7x);
* the per-asset overhead of `batch --jobs 1` against running the same steps
  in-process one asset after another (goal: <= 50 ms per asset);
* the process executor against Dask on a LocalCluster (goal: Dask within 15%);
* N `info` steps as a shell loop of `uvtool info` against one `uvtool batch`
  with its default --jobs (the CPU count) and with --jobs 1 (goal: >= 10x faster).

Two recipes by default: a light one (a projection and its report: the batch's own
costs show) and the library job of the README (unwrap and report). Each corpus
figure is the median of --repeats runs taken in turn.

Usage: python benchmarks/bench_batch.py [--steps STEPS ...] [--repeats 3] [--info-count 300] [--skip-dask]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT.parent / "shared" / "corpus"
RECIPES = ("project cubemap; analyze --resolution 512", "unwrap auto; analyze")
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
    """The same steps on the same assets, one after another in this process (after a warm-up),
    on one thread as a batch worker runs them."""
    from uvtool.batch.pool import SINGLE_THREADED

    os.environ.update(SINGLE_THREADED)  # before numba loads: the steps below load it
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


def in_process_run(steps: str, outdir: str) -> float:
    """:func:`in_process_seconds` over the corpus in a fresh process (as a batch worker starts)."""
    code = (f"import sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); import bench_batch; "
            f"print(bench_batch.in_process_seconds([{str(CORPUS)!r}], {steps!r}, {outdir!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def corpus_runs(steps: str, work: Path, repeats: int, dask: bool, in_process: bool) -> dict:
    """Median seconds of `batch` over the corpus with --jobs 1, --jobs 2 and Dask (--jobs 2),
    and with ``in_process`` of the same steps in one process, run in turn ``repeats`` times so
    that the machine's drift hits each alike."""
    runs = {"jobs1": [], "jobs2": [], **({"dask2": []} if dask else {}), **({"in_process": []} if in_process else {})}
    status = None
    for _ in range(repeats):
        for name in runs:
            if name == "in_process":
                runs[name].append(in_process_run(steps, str(work / name)))
                continue
            jobs, executor = (1, "process") if name == "jobs1" else (2, "dask" if name == "dask2" else "process")
            seconds, summary = batch_seconds([str(CORPUS)], steps, str(work / name), jobs, executor)
            runs[name].append(seconds)
            status = status or summary["status"]
            assert summary["status"] == status, f"{name} gave {summary['status']}, not {status}"
    med = {k: statistics.median(v) for k, v in runs.items()}
    n = summary["assets"]
    out = {"steps": steps, "assets": n, "status": status, "repeats": repeats,
           "seconds": {k: [round(x, 2) for x in v] for k, v in runs.items()},
           "median_seconds": {k: round(v, 2) for k, v in med.items()},
           "assets_per_minute_jobs1": round(n / med["jobs1"] * 60, 1),
           "assets_per_minute_jobs2": round(n / med["jobs2"] * 60, 1),
           "speedup_jobs2": round(med["jobs1"] / med["jobs2"], 2), "goal_speedup": 1.7}
    if dask:
        out |= {"dask_over_process": round(med["dask2"] / med["jobs2"], 3), "goal_dask_over_process": 1.15}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", action="append",
                    help=f"a recipe to time over the corpus (repeatable; default: {' and '.join(map(repr, RECIPES))})")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--info-count", type=int, default=300)
    ap.add_argument("--skip-dask", action="store_true")
    args = ap.parse_args()
    if not CORPUS.is_dir():
        raise SystemExit(f"needs the corpus at {CORPUS}")
    recipes = args.steps or list(RECIPES)
    work = Path(tempfile.mkdtemp(prefix="uvtool-bench-batch-"))
    tiny = [str(CORPUS / "zero_area_face.obj")]  # one face: what a batch costs before any real work
    out = {"benchmark": "batch", "cpus": os.cpu_count()}
    f1, _ = batch_seconds(tiny, recipes[0], str(work / "t1"), 1)
    f2, _ = batch_seconds(tiny, recipes[0], str(work / "t2"), 2)
    out["start_up_seconds"] = {"jobs1": round(f1, 2), "jobs2": round(f2, 2)}
    if not args.skip_dask:
        fd, _ = batch_seconds(tiny, recipes[0], str(work / "td"), 2, "dask")
        out["start_up_seconds"]["dask2"] = round(fd, 2)
    out["start_up_seconds"]["note"] = ("a batch of one one-face asset: process start, worker start, imports, "
                                       "numba's first load")
    out["corpus"] = [corpus_runs(steps, work, args.repeats, not args.skip_dask, i == 0)
                     for i, steps in enumerate(recipes)]
    light = out["corpus"][0]
    s1, s_lib = light["median_seconds"]["jobs1"], light["median_seconds"]["in_process"]
    n = light["assets"]
    out["overhead"] = {"steps": recipes[0], "in_process_seconds": s_lib, "batch_jobs1_seconds": s1,
                       "batch_start_up_seconds": round(f1, 2),
                       "per_asset_ms": round((s1 - f1 - s_lib) / n * 1000, 1),
                       "per_asset_ms_with_start_up": round((s1 - s_lib) / n * 1000, 1), "goal_ms": 50,
                       "note": "medians; the in-process runs (a fresh process each, in turn with the batches) are "
                               "timed after a warm-up asset, on one thread like a worker"}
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
