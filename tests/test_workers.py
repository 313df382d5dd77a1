"""Charts parametrised on forked workers (uvtool.unwrapping.workers): the same layout as
without them, and a worker that dies costs nothing but its speed."""

import hashlib
import os
import sys

import numpy as np
import pytest
import trimesh

from uvtool import Mesh
from uvtool.unwrapping import pipeline, unwrap, workers

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers are forked on Linux only")


@pytest.fixture(scope="module")
def bumpy():
    s = trimesh.creation.icosphere(subdivisions=4)
    V = np.asarray(s.vertices) * (1 + 0.3 * np.sin(4 * np.asarray(s.vertices)[:, :1]))
    return Mesh(V, np.asarray(s.faces, dtype=np.int64), name="bumpy")


def _digest(result):
    uv = result.mesh.uv(0)
    return hashlib.sha256(uv.UV.tobytes() + uv.FUV.tobytes()).hexdigest()


def _with_workers(monkeypatch, n):
    monkeypatch.setattr(workers, "PARALLEL_FACES", 0)
    monkeypatch.setattr(workers, "thread_budget", lambda: n)


def test_workers_give_the_very_layout_of_one_process(bumpy, monkeypatch):
    alone = unwrap(bumpy, "auto", measure=False)
    _with_workers(monkeypatch, 3)  # two workers beside the caller
    used = []
    original = workers.ChartWorkers.submit
    monkeypatch.setattr(workers.ChartWorkers, "submit", lambda self, *a: used.append(1) or original(self, *a))
    shared = unwrap(bumpy, "auto", measure=False)
    assert used, "no chart went to a worker"
    assert _digest(shared) == _digest(alone)
    assert shared.info["charts"] == alone.info["charts"] and shared.info["splits"] == alone.info["splits"]


PARENT = os.getpid()


def _dies_in_a_worker(*args):
    if os.getpid() != PARENT:
        os._exit(1)  # as a worker killed for its memory would
    return _parametrise(*args)


_parametrise = pipeline.parametrise_chart


def test_a_worker_that_dies_leaves_its_charts_to_the_caller(bumpy, monkeypatch):
    alone = unwrap(bumpy, "auto", measure=False)
    _with_workers(monkeypatch, 2)
    monkeypatch.setattr(pipeline, "parametrise_chart", _dies_in_a_worker)
    assert _digest(unwrap(bumpy, "auto", measure=False)) == _digest(alone)


def test_no_workers_on_one_core_or_a_small_mesh(monkeypatch):
    monkeypatch.setattr(workers, "thread_budget", lambda: 1)
    with workers.ChartWorkers(10**7) as w:
        assert not w.idle()
    monkeypatch.setattr(workers, "thread_budget", lambda: 2)
    with workers.ChartWorkers(workers.PARALLEL_FACES - 1) as w:
        assert not w.idle()


def _unwrap_in_a_pool_worker(mesh):
    workers.PARALLEL_FACES, workers.thread_budget = 0, lambda: 2  # as a caller on two free cores
    return _digest(unwrap(mesh, "auto", measure=False))


def test_a_daemonic_caller_unwraps_alone(bumpy):
    """A multiprocessing.Pool worker is daemonic and may not fork workers of its own."""
    import multiprocessing

    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.apply(_unwrap_in_a_pool_worker, (bumpy,)) == _digest(unwrap(bumpy, "auto", measure=False))
