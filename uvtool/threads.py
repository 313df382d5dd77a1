"""How many threads uvtool's own work runs on, and one BLAS thread for it.

uvtool runs a few stages beside each other on threads (the analysis's side
thread, the layout picture's rasteriser, the ray tracer's chunks) and splits
its per-texel and per-sample kernels over threads (:func:`over_rows`). They use
:func:`thread_budget` threads: the CPUs this process may run on (its
affinity, so ``taskset -c 0`` means one), or fewer when
``NUMBA_NUM_THREADS`` says so. ``uvtool batch`` sets it to 1 in its workers:
``--jobs N`` is N cores. With a budget of one, :func:`side_thread` runs the work in the
caller's thread instead of oversubscribing the core.

uvtool's dense linear algebra is small (Delaunay barycentric transforms, 2x2
and 3x3 systems, a chart's principal axes), so threaded BLAS gains it nothing,
and OpenBLAS's spinning threads cost it many times over whenever other work
keeps the cores busy: scipy's ``Delaunay.transform`` for 1,000 points took
0.005 s alone and 1.6-15 s beside one busy process, which made an ``unwrap
auto`` of 327k faces take 76 s instead of 7.6 s. The CLI sets
``OPENBLAS_NUM_THREADS=1`` before numpy loads (uvtool.cli.main); library calls
of the stages that use BLAS go through :func:`one_blas_thread`, which limits
the BLAS libraries numpy and scipy load for the call's duration (threadpoolctl,
0.6 ms; a library loaded later would escape it, hence scipy's is loaded first).
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import Executor, Future, ThreadPoolExecutor

__all__ = ["one_blas_thread", "thread_budget", "side_thread", "thread_pool", "over_rows"]


def thread_budget() -> int:
    """Threads uvtool may keep busy at once (at least 1): the CPUs of this
    process's affinity, capped by ``NUMBA_NUM_THREADS`` when that is set."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        cpus = os.cpu_count() or 1
    try:
        cap = int(os.environ.get("NUMBA_NUM_THREADS", "0"))
    except ValueError:
        cap = 0
    return max(1, min(cpus, cap) if cap > 0 else cpus)


class _Inline(Executor):
    """An executor that runs each call at submit time, in the caller's thread."""

    def submit(self, fn, /, *args, **kwargs):
        future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 (future.result() raises it, as a thread's; Ctrl-C is not held)
            future.set_exception(exc)
        return future


def thread_pool(n: int) -> Executor:
    """An executor of up to ``n`` threads, no more than :func:`thread_budget`;
    with one, it runs each call inline. Use it as a context manager."""
    n = min(n, thread_budget())
    return ThreadPoolExecutor(max_workers=n) if n > 1 else _Inline()


def side_thread() -> Executor:
    """One thread for work beside the caller's: a second thread when the budget
    has room for it, else inline."""
    return ThreadPoolExecutor(max_workers=1) if thread_budget() > 1 else _Inline()


def over_rows(rows: int, fn, least: int = 4096) -> None:
    """``fn(lo, hi)`` over ``[0, rows)`` in one range per thread of the budget (ranges of at
    least ``least`` rows), side by side; returns when all are done, re-raising the first
    error. ``fn`` calls a numba kernel compiled ``nogil=True`` that writes only rows
    ``lo..hi`` of its outputs, so the threads run at once.

    This is how uvtool's kernels use several cores, instead of numba's ``parallel=True``:
    numba's threading layer here is GNU OpenMP (TBB, the fork-safe one, does not load
    with numba 0.68), and a process that has run a parallel region cannot fork a worker
    that runs one (the child aborts: "fork() called from a process already using GNU
    OpenMP"; a ``multiprocessing`` pool of bakes after one bake hung). Python threads
    survive a fork: a forked child starts its own."""
    parts = max(1, min(thread_budget(), rows // max(least, 1)))
    if parts == 1:
        fn(0, rows)
        return
    bounds = [rows * k // parts for k in range(parts + 1)]
    with ThreadPoolExecutor(max_workers=parts - 1) as pool:  # the caller's thread takes the last range
        jobs = [pool.submit(fn, lo, hi) for lo, hi in zip(bounds[:-2], bounds[1:-1])]
        fn(bounds[-2], bounds[-1])
        for job in jobs:
            job.result()


def one_blas_thread(fn):
    """Run ``fn`` with the process's BLAS limited to one thread (restored after)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        import scipy.linalg  # noqa: F401 (scipy's own OpenBLAS: loaded now, so the limit reaches it too)
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper
