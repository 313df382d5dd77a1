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


def crash_on_bad(job):
    """Batch job: segfault on inputs named *bad*, else the real work."""
    from uvtool.batch.asset import run_job

    if "bad" in os.path.basename(job.input):
        segfault()
    return run_job(job)


def hang_on_bad(job):
    from uvtool.batch.asset import run_job

    if "bad" in os.path.basename(job.input):
        hang()
    return run_job(job)


def hog_on_bad(job):
    """Batch job: take about 1.5 GB of resident memory on inputs named *bad*."""
    import numpy as np

    from uvtool.batch.asset import run_job

    if "bad" in os.path.basename(job.input):
        block = np.ones(200_000_000)  # touched, so resident
        time.sleep(30)
        return {"never": block.sum()}
    return run_job(job)


def crash_mid_write_on_bad(job):
    """Batch job: on inputs named *bad*, write a first output and half of a second one
    (an atomic write's temporary file), then segfault; else the real work."""
    from uvtool.batch.asset import run_job

    if "bad" in os.path.basename(job.input):
        folder = os.path.join(job.outdir, job.rel)
        os.makedirs(folder, exist_ok=True)
        open(os.path.join(folder, "project.glb"), "wb").close()
        open(os.path.join(folder, ".analyze.json.k3j9x2.uvtool-tmp"), "wb").close()
        segfault()
    return run_job(job)
