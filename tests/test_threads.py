"""One BLAS thread for uvtool's work (uvtool.threads): OpenBLAS's spinning threads made
an unwrap ten times slower beside another busy process."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest


CHECK = """
import json
from threadpoolctl import threadpool_info
from uvtool.threads import one_blas_thread

def blas_threads():
    return {lib["filepath"]: lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}

@one_blas_thread
def stage():
    import scipy.spatial  # a stage that loads scipy only when it runs, as unwrap does
    return blas_threads()

inside = stage()
print(json.dumps({"inside": inside, "after": blas_threads()}))
"""


def test_the_limit_reaches_numpys_and_scipys_blas_even_when_scipy_loads_late():
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    out = json.loads(subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True,
                                    check=True).stdout)
    assert len(out["inside"]) >= 2, out  # numpy's OpenBLAS and scipy's own
    assert set(out["inside"].values()) == {1}, out
    assert set(out["after"]) == set(out["inside"])  # lifted after: back to the libraries' own counts
    assert os.cpu_count() == 1 or max(out["after"].values()) > 1, out


def test_the_cli_asks_for_one_blas_thread_unless_the_user_said_otherwise():
    code = "import os, uvtool.cli.main; print(os.environ['OPENBLAS_NUM_THREADS'])"
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "1"
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OPENBLAS_NUM_THREADS": "3"},
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "3"


def test_thread_budget_follows_numba_num_threads_and_one_thread_runs_inline(monkeypatch):
    import threading

    from uvtool.threads import side_thread, thread_budget, thread_pool

    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    assert thread_budget() == 1
    with side_thread() as side:  # inline: the call has run, in this thread, when submit returns
        job = side.submit(threading.get_ident)
        assert job.done() and job.result() == threading.get_ident()
        failing = side.submit(lambda: 1 / 0)
    try:
        failing.result()
    except ZeroDivisionError:
        pass
    else:
        raise AssertionError("the inline executor must deliver the call's exception through result()")
    with thread_pool(8) as pool:
        assert list(pool.map(lambda x: x * x, range(5))) == [0, 1, 4, 9, 16]
    monkeypatch.setenv("NUMBA_NUM_THREADS", "64")
    assert thread_budget() == len(os.sched_getaffinity(0))  # never more than the CPUs this process may use
    monkeypatch.delenv("NUMBA_NUM_THREADS")
    assert thread_budget() == len(os.sched_getaffinity(0))


def test_a_forked_pool_runs_the_kernels_the_parent_ran():
    """A library user bakes, then forks a pool whose workers bake too (multiprocessing's
    default on Linux): every worker answers, with the parent's numbers. (With numba's
    parallel regions on GNU OpenMP the children aborted and the pool hung.)"""
    script = """
import multiprocessing, numpy as np
from uvtool.texture.procedural import noise
P = np.random.default_rng(0).random((50000, 3))
first = noise(P)
with multiprocessing.get_context("fork").Pool(2) as pool:
    again = pool.map(noise, [P, P])
print(all(np.array_equal(first, a) for a in again))
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "True", done.stderr[-2000:]


def test_over_rows_covers_every_row_once_and_raises_a_thread_error(monkeypatch):
    from uvtool.threads import over_rows

    seen = []
    over_rows(10_001, lambda lo, hi: seen.append((lo, hi)), least=10)
    assert sorted(seen)[0][0] == 0 and sorted(seen)[-1][1] == 10_001
    assert all(a[1] == b[0] for a, b in zip(sorted(seen), sorted(seen)[1:]))  # contiguous, disjoint
    monkeypatch.setenv("NUMBA_NUM_THREADS", "1")
    seen.clear()
    over_rows(10_001, lambda lo, hi: seen.append((lo, hi)), least=10)
    assert seen == [(0, 10_001)]  # a budget of one: one call, in the caller's thread
    monkeypatch.delenv("NUMBA_NUM_THREADS")

    def fail(lo, hi):
        if lo == 0:  # the first range: another thread's, when there are two
            raise ValueError("row 0")

    with pytest.raises(ValueError, match="row 0"):
        over_rows(100, fail, least=10)
