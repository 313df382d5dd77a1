"""Running a function in a spawned worker process, so that a crash (a segfault in
native code), a hang or a runaway allocation there becomes an exception here
instead of a dead uvtool.

Used for native code that can die on bad input (xatlas); the batch runner uses
long-lived workers of its own for the same reason.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
from contextlib import contextmanager
from multiprocessing.connection import wait

from .errors import UVToolError

__all__ = ["WorkerFailed", "WorkerCrashed", "WorkerTimeout", "run_isolated", "main_left_out"]


class WorkerFailed(UVToolError):
    """The isolated function raised; the message names its exception."""


class WorkerCrashed(WorkerFailed):
    """The worker process died without answering (a signal, ``os._exit``)."""

    def __init__(self, message: str, exitcode: int | None):
        super().__init__(message)
        self.exitcode = exitcode


class WorkerTimeout(WorkerFailed):
    """The worker did not answer within the time limit (it was killed)."""


def _target(conn, fn, args, kwargs):
    try:
        conn.send(("ok", fn(*args, **kwargs)))
    except BaseException as exc:  # noqa: BLE001 (reported to the parent, which raises)
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


@contextmanager
def main_left_out():
    """Start a spawned process without the caller's ``__main__``: multiprocessing's spawn
    runs the parent's main script again in the child (as ``__mp_main__``), so a user's
    script without an ``if __name__ == "__main__"`` guard would run its whole body again
    there, reach the call that spawns, and kill the worker (it had, silently, for every
    ``unwrap auto`` that fell back to xatlas, and for ``uvtool.batch.run`` on processes).
    Workers run functions of uvtool's (importable) modules only."""
    main = sys.modules["__main__"]
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if k in main.__dict__}
    main.__dict__.pop("__file__", None)
    if "__spec__" in saved:
        main.__spec__ = None
    try:
        yield
    finally:
        main.__dict__.update(saved)


def run_isolated(fn, *args, timeout: float | None = None, what: str = "worker", **kwargs):
    """``fn(*args, **kwargs)`` in a spawned process; its return value (picklable).

    Parameters
    ----------
    fn : callable
        A module-level function of an importable module (spawned processes import it by
        name; the caller's ``__main__`` script is not run there).
    timeout : float, optional
        Seconds to wait; the worker is killed after that.
    what : str
        Name used in error messages (``"xatlas"``).

    Raises
    ------
    WorkerCrashed
        If the process died without answering (``exitcode`` says how: negative
        is the signal number).
    WorkerTimeout
        If it did not answer within ``timeout`` seconds.
    WorkerFailed
        If ``fn`` raised.
    """
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_target, args=(child, fn, args, kwargs), daemon=True)
    with main_left_out():
        proc.start()
    child.close()
    try:
        if not wait([parent, proc.sentinel], timeout):
            proc.kill()
            raise WorkerTimeout(f"{what} did not finish within {timeout:g} s")
        try:
            status, payload = parent.recv()
        except EOFError:
            proc.join()
            raise WorkerCrashed(f"{what} crashed (exit code {proc.exitcode})", proc.exitcode) from None
        if status != "ok":
            raise WorkerFailed(f"{what} failed: {payload}")
        return payload
    finally:
        parent.close()
        proc.join(5)
        if proc.is_alive():
            proc.kill()
            proc.join()
