"""Charts parametrised on the other cores: forked worker processes beside the caller.

Charts are independent, and parametrising them is most of an unwrap on large
meshes. Threads do not help there (libigl's calls hold the GIL: 8 rough charts
of 30-47k faces took 1.9-2.1 s on one thread, 1.4-1.5 s on two); processes do
(1.1 s with one forked worker beside the caller). Workers are forked, so they
start in milliseconds with everything imported and compiled (a spawned or
forkserver worker first imports numpy, scipy, libigl and numba: 2 s, more than
it saves on most meshes), and they run only serial code (no numba parallel
region, one BLAS thread: :func:`uvtool.threads.one_blas_thread`).

The chart merging's trials (:func:`uvtool.unwrapping.merging.merge_charts`) go
to the same workers: a later pair no trial in flight touches is tried there
while the caller tries the pair whose turn it is (1.3M-face sphere: merging
3.1 -> 1.8 s, the same charts); small unions in batches (a 3,000-part mesh's
10k trials: merging 1.78 -> 1.3 s).

A pool is used only where it pays: Linux (fork is the platform's own way
there), :func:`~uvtool.threads.thread_budget` above one (``taskset -c 0`` or
``uvtool batch``'s workers mean one), at least :data:`PARALLEL_FACES` faces,
and a caller that may have children (not a daemonic process, such as a
``multiprocessing.Pool`` worker). The caller keeps parametrising too; each side takes the largest chart
left. A chart's map does not depend on where it was computed, so results are
the same with and without workers. A worker that dies (killed for memory, say)
is not fatal: its charts are done in the caller, and the rest of the unwrap too.
"""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_for
from concurrent.futures.process import BrokenProcessPool

from ..threads import thread_budget

__all__ = ["ChartWorkers", "PARALLEL_FACES"]

PARALLEL_FACES = 20_000  # below, a fork and the charts' transfer cost about what a second core saves
# (medians of 3, in process: the 82k-face noisy icosphere 1.43 -> 1.07 s, kitten 1.5 -> 1.4, face (34k
# faces) 1.1-1.2 either way)


PIPE_BYTES = 1 << 20  # the pipes to and from the workers: Linux's ceiling for a process without privileges


def _widen_pipes(pool: ProcessPoolExecutor) -> None:
    """Let a call and its answer sit whole in the pipes to and from the workers, up to
    :data:`PIPE_BYTES` (a chart of 10k faces pickles to about 1 MB). At Linux's default 64 KB the
    caller's feeder thread writes the rest while the worker reads, and between chunks it waits
    for the GIL, which the caller holds through each of its own libigl calls (60-110 ms on the
    rough 82k-face sphere's charts): the worker sat idle 20-50 ms before each chart. The
    executor keeps its queues' connections private; where they are not as expected, the pipes
    stay as they are."""
    import fcntl

    for queue in (getattr(pool, "_call_queue", None), getattr(pool, "_result_queue", None)):
        try:
            fcntl.fcntl(queue._writer.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), PIPE_BYTES)
        except (AttributeError, OSError, ValueError):  # another executor, a lower ceiling, a closed pipe
            pass


class ChartWorkers:
    """Up to ``thread_budget() - 1`` forked processes that run ``work(*args)`` for the caller;
    a context manager. With none (small meshes, one core, not Linux, a daemonic caller),
    :meth:`idle` is always False and nothing is ever submitted.

    Attributes
    ----------
    pending : dict
        The calls submitted and not yet handed back, as future: key.
    """

    def __init__(self, faces: int):
        n = thread_budget() - 1 if faces >= PARALLEL_FACES and sys.platform.startswith("linux") else 0
        if multiprocessing.current_process().daemon:  # a daemonic process (a multiprocessing.Pool's
            n = 0  # worker, say) may not have children: the caller does every chart
        self._pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork")) if n > 0 else None
        if self._pool is not None:
            _widen_pipes(self._pool)
        self._slots = n
        self.pending: dict[Future, object] = {}

    def __enter__(self) -> "ChartWorkers":
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if self._pool is not None:  # on an error (Ctrl-C too) the caller does not wait for a worker's chart
            self._pool.shutdown(wait=kind is None, cancel_futures=True)

    def idle(self) -> bool:
        """Whether the workers would take one more call: each keeps one queued behind the one it
        runs, so it never waits for the caller to hand it the next."""
        return self._pool is not None and len(self.pending) < 2 * self._slots

    def take_back(self):
        """The key of a call no worker has started (cancelled: the caller does it now), or None."""
        for future, key in list(self.pending.items()):
            if future.cancel():
                del self.pending[future]
                return key
        return None

    def submit(self, key, work, *args) -> None:
        """Run ``work(*args)`` on a worker; :meth:`finished` hands back ``(key, future)``."""
        self.pending[self._pool.submit(work, *args)] = key

    def collect(self, key, work, *args):
        """The result of the call submitted under ``key``: waited for if a worker has started
        it, else taken back and ``work(*args)`` run here, as it is when its worker died
        (then nothing more is submitted)."""
        future = self._pop(key)
        if not future.cancel():
            try:
                return future.result()
            except BrokenProcessPool:
                self._retire()
        return work(*args)

    def drop(self, key) -> None:
        """Forget the call submitted under ``key``: cancelled if no worker has started it
        (a started one finishes unread)."""
        self._pop(key).cancel()

    def _pop(self, key) -> Future:
        future = next(f for f, k in self.pending.items() if k == key)
        del self.pending[future]
        return future

    def _retire(self) -> None:
        """After a worker died: no pool, nothing more submitted."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool, self._slots = None, 0

    def finished(self, wait: bool = False) -> list:
        """``(key, future)`` of the calls done (with ``wait``, at least one if any is pending).
        After a worker died, every call it had is handed back with ``future=None``: the caller
        does that work itself, and no more is submitted."""
        if not self.pending:
            return []
        done = wait_for(self.pending, timeout=None if wait else 0, return_when=FIRST_COMPLETED).done
        out = []
        for future in done:
            key = self.pending.pop(future)
            try:
                future.result()
            except BrokenProcessPool:
                out.extend([(key, None)] + [(k, None) for k in self.pending.values()])
                self.pending.clear()
                self._retire()
                return out
            except Exception:  # noqa: BLE001 (re-raised by the caller's future.result(), as it would be here)
                pass
            out.append((key, future))
        return out
