"""Crash isolation: a worker that kills itself, hangs or raises is an exception, never a dead uvtool."""

import signal

import numpy as np
import pytest

import crashers
from uvtool.isolation import WorkerCrashed, WorkerFailed, WorkerTimeout, run_isolated
from uvtool.unwrapping import xatlas_adapter
from uvtool.unwrapping.xatlas_adapter import UnwrapFailed, run_xatlas

from conftest import DATA


def test_a_result_comes_back():
    assert run_isolated(crashers.square, 7) == 49


def test_a_segfault_is_an_exception_with_the_signal():
    with pytest.raises(WorkerCrashed, match="crashed") as info:
        run_isolated(crashers.segfault, what="probe")
    assert info.value.exitcode == -signal.SIGSEGV


def test_an_exit_without_answer_is_a_crash():
    with pytest.raises(WorkerCrashed) as info:
        run_isolated(crashers.hard_exit)
    assert info.value.exitcode == 7


def test_a_hang_is_killed_at_the_timeout():
    with pytest.raises(WorkerTimeout, match="within 0.5 s"):
        run_isolated(crashers.hang, timeout=0.5)


def test_an_exception_names_its_type():
    with pytest.raises(WorkerFailed, match="RuntimeError: a worker error"):
        run_isolated(crashers.fail)


def test_xatlas_crash_becomes_a_clear_error(monkeypatch):
    monkeypatch.setattr(xatlas_adapter, "_xatlas", crashers.segfault)
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    with pytest.raises(UnwrapFailed, match=r"xatlas crashed \(exit code -11\); try another method"):
        run_xatlas(V, np.array([[0, 1, 2]]))


def test_unwrap_cli_survives_a_crashing_xatlas(tmp_path, monkeypatch, run):
    monkeypatch.setattr(xatlas_adapter, "_xatlas", crashers.segfault)
    r = run("unwrap", "xatlas", DATA / "spot.obj", "-o", tmp_path / "o.glb")
    assert r.exit_code == 1 and "xatlas crashed" in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "o.glb").exists()


def test_a_script_without_a_main_guard_runs_once(tmp_path):
    """Spawn would run the caller's main script again in the worker; a user's script without
    ``if __name__ == "__main__"`` then ran its body twice and killed the worker (every
    ``unwrap auto`` that fell back to xatlas did). The worker now leaves ``__main__`` out."""
    import subprocess
    import sys

    script = tmp_path / "user_script.py"
    script.write_text("import math\nfrom uvtool.isolation import run_isolated\nprint('body ran')\n"
                      "print(run_isolated(math.sqrt, 16.0))\nimport __main__\nprint(hasattr(__main__, '__file__'))\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.split() == ["body", "ran", "4.0", "True"]  # and the script's __file__ is back
