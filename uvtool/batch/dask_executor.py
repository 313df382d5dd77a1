"""The Dask executor: the same per-asset function on a Dask cluster, an embedded
``distributed.LocalCluster`` (one single-threaded worker process per job) or an
existing one (``--scheduler tcp://HOST:PORT``).

A task cannot be killed from outside in Dask, so each asset guards itself:
``faulthandler`` (a C watchdog thread, which fires even while native code holds
the GIL) ends the worker process at the time limit, and a thread watching the
resident memory ends it past ``max_memory``; each first writes why into a
status file beside the scratch folder. The nanny restarts the worker; the
client reads the status file to tell a time-out or a memory overrun from a
crash. With ``allowed-failures`` 0 a dead worker fails the task at once, and with
``worker-saturation`` 1.0 a worker holds only the task it runs, so no other
asset dies with it (on an external cluster, set both in the scheduler's
configuration, or crashed assets are retried first).
"""

from __future__ import annotations

import logging
import os
import threading
import time

from .asset import SCRATCH, Job, run_job
from .pool import SINGLE_THREADED, failure_record, rss_bytes

__all__ = ["run_dask", "guarded_job"]


def _status_path(job: Job) -> str:
    return os.path.join(job.outdir, SCRATCH, f"{job.index}.status")


def _adaptive_malloc() -> None:
    """glibc: the mmap and trim thresholds a plain process grows to by itself
    (32 MiB and twice that). A Dask nanny starts its workers with
    ``MALLOC_TRIM_THRESHOLD_=65536``, which freezes them at 128 KiB and 64 KiB:
    then every array over 128 KiB is mapped afresh and faulted in page by page
    (a corpus batch: 8x the page faults, 1.5x the time of the process executor).
    Set here, on the worker, it holds on clusters uvtool did not start too."""
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.mallopt(-3, 32 << 20)  # M_MMAP_THRESHOLD
        libc.mallopt(-1, 64 << 20)  # M_TRIM_THRESHOLD
    except (OSError, AttributeError):  # not glibc
        pass


def guarded_job(job: Job, timeout: float | None, max_memory: int | None, target=None) -> dict:
    """:func:`run_job` with a time limit and a memory limit that end this process."""
    import faulthandler

    _adaptive_malloc()

    os.makedirs(os.path.join(job.outdir, SCRATCH), exist_ok=True)
    status = open(_status_path(job), "w")  # noqa: SIM115 (faulthandler needs the file open until cancelled)
    done = threading.Event()

    def watch_memory():
        while not done.wait(0.1):
            rss = rss_bytes(os.getpid()) or 0
            if rss > max_memory:
                status.write(f"memory {rss}\n")
                status.flush()
                os._exit(70)

    try:
        status.write(f"started {time.time()}\n")
        status.flush()
        if timeout is not None:  # faulthandler appends "Timeout (h:mm:ss)!" and a traceback when it fires
            faulthandler.dump_traceback_later(timeout, exit=True, file=status)
        if max_memory is not None:
            threading.Thread(target=watch_memory, daemon=True).start()
        return (target or run_job)(job)
    finally:
        done.set()
        if timeout is not None:
            faulthandler.cancel_dump_traceback_later()
        status.close()
        os.unlink(_status_path(job))


def _started(job: Job) -> bool:
    """Whether the job's worker began it (its status file has a ``started`` line)."""
    try:
        with open(_status_path(job)) as fh:
            return any(line.startswith("started ") for line in fh)
    except OSError:
        return False


def _dead_record(job: Job, seconds: float, timeout: float | None, max_memory: int | None, error: Exception) -> dict:
    try:
        with open(_status_path(job)) as fh:
            lines = fh.read().splitlines()
        os.unlink(_status_path(job))
    except OSError:
        lines = []
    fired = [ln for ln in lines if ln.startswith(("Timeout (", "memory "))]
    started = [float(ln.split()[1]) for ln in lines if ln.startswith("started ")]
    if started:
        seconds = time.time() - started[-1]
    overdue = timeout is not None and started and seconds >= timeout  # the watchdog's own line may be lost
    if (fired and fired[-1].startswith("Timeout (")) or (not fired and overdue):
        return failure_record(job, "timeout", f"took longer than --timeout {timeout:g} s", seconds)
    if fired:
        rss = int(fired[-1].split()[1])
        return failure_record(job, "failed", f"used more than --max-memory ({max_memory / 2**20:.0f} MB resident)",
                              seconds, round(rss / 2**20, 1))
    return failure_record(job, "crashed", f"the Dask worker died while processing this asset ({type(error).__name__})",
                          seconds)


def run_dask(jobs: list[Job], n_workers: int, scheduler: str | None = None, timeout: float | None = None,
             max_memory: int | None = None, target=None):
    """Yield the record of every job as it finishes, computed on Dask.

    Parameters
    ----------
    jobs : list of Job
    n_workers : int
        Workers of the embedded LocalCluster (ignored with ``scheduler``).
    scheduler : str, optional
        Address of an existing scheduler (``tcp://HOST:PORT``); its workers
        need uvtool installed and OUTDIR and the inputs at the same paths.
    """
    import dask
    from distributed import Client, LocalCluster, as_completed

    # One task per worker thread at a time (worker-saturation 1.0): when a worker dies, only the asset
    # it was running is involved; with allowed-failures 0 that asset fails at once and no other does.
    # The worker's statistical profiler samples the running task's stack every 10 ms: off, it costs
    # time on pure-Python-heavy assets and nobody reads it here. Its event loop measures its own
    # latency every 20 ms, its system monitor samples psutil every 0.5 s and the nanny the worker's
    # memory every 0.1 s, each taking the GIL from the asset: once a second (or 5 s) is enough for
    # tasks that run seconds (-5% of a corpus batch's summed asset time).
    # The embedded cluster's workers get the process executor's environment (one thread each) as the
    # nanny's `environ`, set in the worker only: its `pre-spawn-environ` is written into this process's
    # own os.environ, where NUMBA_NUM_THREADS would cap this process's own thread budget (uvtool.threads).
    with dask.config.set({"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.daemon": False, "distributed.admin.tick.limit": "1h",
                          "distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                          "distributed.admin.system-monitor.interval": "5s",
                          "distributed.worker.memory.monitor-interval": "1s"}):
        cluster = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR, env=dict(SINGLE_THREADED))
        client = Client(scheduler or cluster)
        try:
            started = time.perf_counter()
            def submit(job, attempt=""):
                return client.submit(guarded_job, job, timeout, max_memory, target, pure=False,
                                     key=f"uvtool-asset-{job.index}-{job.key[:16]}{attempt}")

            futures = {submit(job): job for job in jobs}
            pending = as_completed(futures)
            resubmitted = set()
            for future in pending:
                job = futures[future]
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 (KilledWorker and the like: the worker died)
                    if not _started(job) and job.index not in resubmitted:
                        # Lost with a worker that died running another asset, before this one began
                        # (a worker under load can hold a task it has not started): run it again, once.
                        resubmitted.add(job.index)
                        again = submit(job, "-again")
                        futures[again] = job
                        pending.add(again)
                        continue
                    yield _dead_record(job, time.perf_counter() - started, timeout, max_memory, exc)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
