"""The process executor: long-lived worker processes that import uvtool once and
take one asset at a time.

The parent watches every worker: an answer is the asset's record; a worker
that dies without answering (a segfault in native code, the kernel's OOM
killer) is a ``crashed`` asset, one that runs past ``timeout`` is killed and
``timeout``, one whose resident memory passes ``max_memory`` is killed and
``failed``. Each is replaced by a fresh worker and the batch goes on.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
from collections import deque
from multiprocessing.connection import wait

from ..isolation import main_left_out
from .asset import Job, discard_outputs

__all__ = ["run_processes", "failure_record", "rss_bytes"]

POLL = 0.1  # seconds between checks of time and memory


def _die_with_parent() -> None:
    """Linux: end this worker when the batch process dies (even by SIGKILL), so no orphan
    goes on writing into OUTDIR while a resumed batch redoes its asset."""
    try:
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _serve(conn, target) -> None:
    """Worker loop: import uvtool once, then process jobs until told to stop."""
    _die_with_parent()
    run_job = target
    if run_job is None:
        from .asset import run_job

    while True:
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        conn.send(run_job(job))


def rss_bytes(pid: int) -> int | None:
    """Resident set size of process ``pid`` (Linux /proc), or None."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def failure_record(job: Job, status: str, error: str, seconds: float, peak_mb: float | None = None) -> dict:
    """The record of an asset that could not report itself (crash, time-out, memory); the
    files its steps had written are discarded, as a failing asset's are."""
    discard_outputs(job)
    return {"input": job.input, "output_dir": job.rel, "status": status, "error": error, "key": job.key,
            "outputs": [], "warnings": [], "summary": None, "seconds": round(seconds, 3), "peak_rss_mb": peak_mb}


# Every worker runs its numeric libraries (BLAS, OpenMP) and uvtool's own threads (their budget is
# NUMBA_NUM_THREADS, uvtool.threads) on one thread:
# --jobs N is N cores, not N x N threads fighting over them, and --jobs 1 leaves the other
# cores alone (a shared build box, a CI slot). Assets are the unit of parallelism here.
SINGLE_THREADED = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                   "NUMBA_NUM_THREADS": "1"}


class _Worker:
    def __init__(self, ctx, target):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, target), daemon=True)
        saved = {k: os.environ.get(k) for k in SINGLE_THREADED}
        os.environ.update(SINGLE_THREADED)  # a spawned child takes the environment as it is at start()
        try:
            with main_left_out():  # a user's script without a main guard is not run again there
                self.proc.start()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        child.close()
        self.job: Job | None = None
        self.started = 0.0
        self.peak = 0

    def give(self, job: Job) -> None:
        self.job, self.started, self.peak = job, time.perf_counter(), 0
        self.conn.send(job)

    def kill(self) -> None:
        self.proc.kill()
        self.proc.join()
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def run_processes(jobs: list[Job], n_workers: int, timeout: float | None = None, max_memory: int | None = None,
                  target=None):
    """Yield the record of every job as it finishes (not in job order).

    Parameters
    ----------
    jobs : list of Job
    n_workers : int
        Worker processes (each takes one asset at a time).
    timeout : float, optional
        Seconds one asset may take.
    max_memory : int, optional
        Bytes of resident memory one worker may use.
    target : callable, optional
        The module-level function a worker runs per job (default
        :func:`uvtool.batch.asset.run_job`; the tests give ones that crash).
    """
    ctx = mp.get_context("spawn")
    pending = deque(jobs)
    workers = [_Worker(ctx, target) for _ in range(min(n_workers, len(jobs)))]
    for w in workers:
        w.give(pending.popleft())
    try:
        while any(w.job is not None for w in workers):
            busy = [w for w in workers if w.job is not None]
            wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], POLL)
            now = time.perf_counter()
            for i, w in enumerate(workers):
                if w.job is None:
                    continue
                record, replace = None, False
                if w.conn.poll():
                    try:
                        record = w.conn.recv()
                    except (EOFError, OSError):
                        record, replace = _crashed(w, now), True
                elif not w.proc.is_alive():
                    record, replace = _crashed(w, now), True
                elif timeout is not None and now - w.started > timeout:
                    w.kill()
                    record = failure_record(w.job, "timeout", f"took longer than --timeout {timeout:g} s",
                                            now - w.started)
                    replace = True
                else:
                    rss = rss_bytes(w.proc.pid) or 0
                    w.peak = max(w.peak, rss)
                    if max_memory is not None and rss > max_memory:
                        w.kill()
                        record = failure_record(w.job, "failed", f"used more than --max-memory "
                                                f"({max_memory / 2**20:.0f} MB resident)", now - w.started,
                                                round(rss / 2**20, 1))
                        replace = True
                if record is None:
                    continue
                w.job = None
                if replace:
                    workers[i] = w = _Worker(ctx, target)
                if pending:
                    w.give(pending.popleft())
                yield record
    finally:
        for w in workers:
            if w.job is not None:
                w.kill()
            else:
                w.stop()


def _crashed(w: _Worker, now: float) -> dict:
    w.proc.join(1)
    code = w.proc.exitcode
    how = f"signal {-code}" if code is not None and code < 0 else f"exit code {code}"
    if w.proc.is_alive():
        w.kill()
    else:
        w.conn.close()
    return failure_record(w.job, "crashed", f"the worker died ({how}) while processing this asset",
                          now - w.started, round(w.peak / 2**20, 1) if w.peak else None)
