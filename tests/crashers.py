"""Workers that die on purpose, for the crash-isolation tests (imported by name in
spawned processes, so they live in a module of their own)."""

import os
import signal
import time


def segfault(*args, **kwargs):
    """Die by SIGSEGV, as native code does on bad input."""
    signal.raise_signal(signal.SIGSEGV)


def hard_exit(*args, **kwargs):
    """Leave without answering and without a signal."""
    os._exit(7)


def hang(*args, **kwargs):
    time.sleep(600)


def fail(*args, **kwargs):
    raise RuntimeError("a worker error")


def square(x):
    return x * x
