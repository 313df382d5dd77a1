"""Charts parametrised on forked workers (uvtool.unwrapping.workers): the same layout as
without them, and a worker that dies costs nothing but its speed."""

import hashlib
import os
import sys

import numpy as np
import pytest
import trimesh

from uvtool import Mesh
from uvtool.unwrapping import merge_trials, merging, pipeline, unwrap, workers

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


@pytest.fixture(scope="module")
def sphere():
    s = trimesh.creation.icosphere(subdivisions=5)  # 7 charts after 4 merges
    return Mesh(np.asarray(s.vertices), np.asarray(s.faces, dtype=np.int64), name="sphere")


def test_packed_jobs_give_each_charts_map_as_it_is_alone():
    """A worker's call carries its charts as one array a field (packed_jobs) and sends the maps
    back alike: the same maps as one call a chart, including a chart no method maps (None) and
    smoothed starting shapes given for some charts only, or for all."""
    tri = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), np.array([[0, 1, 2]]))
    square = (np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]], float), np.array([[0, 1, 2], [0, 2, 3]]))
    tet = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float),  # closed: no flat map
           np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]))
    common = (("flat", "slim", "lscm", "planar"), "slim", 1.5, 1e-12)

    def job(mesh, start):
        V, F = mesh
        return (V, F.astype(np.int64), np.array([0, 0, 1.0]), np.full(len(F), 0.5), start, *common)

    for starts in ([None, None, None], [None, square[0] * 1.01, None], [tri[0], square[0], tet[0]]):
        jobs = [job(m, s) for m, s in zip((tri, square, tet), starts)]
        alone = [pipeline.parametrise_chart(*j) for j in jobs]
        assert alone[2][0] is None and alone[0][0] is not None
        packed = pipeline.unpacked(pipeline.parametrise_packed(pipeline.packed_jobs(jobs)))
        assert [m for _, m in packed] == [m for _, m in alone]
        assert all((a is None and b is None) or np.array_equal(a, b) for (a, _), (b, _) in zip(alone, packed))


def _speculate_every_trial(monkeypatch, batched: bool) -> None:
    """Every merge trial goes to a worker ahead of its turn: one a call, or (``batched``) as small
    unions several to a call, each call after one face's worth left to the caller."""
    monkeypatch.setattr(merging, "SPECULATE_FACES", 10**9 if batched else 0)
    monkeypatch.setattr(merging, "TRIAL_BATCH_FACES", 10**6)
    monkeypatch.setattr(merging, "CALLER_TRIAL_FACES", 1)


@pytest.mark.parametrize("batched", [False, True])
def test_merge_trials_on_workers_give_the_very_layout_of_one_process(sphere, monkeypatch, batched):
    """Trials handed to a worker ahead of their turn (some then passed over: a chart they
    touch merged first; a call all of whose pairs are passed over is dropped) leave the
    decisions, taken in order, as they were."""
    alone = unwrap(sphere, "auto", measure=False)
    assert alone.info["merges"] > 0
    _with_workers(monkeypatch, 2)
    _speculate_every_trial(monkeypatch, batched)
    sent = []
    submit = workers.ChartWorkers.submit
    monkeypatch.setattr(workers.ChartWorkers, "submit", lambda self, key, work, *a: (
        sent.append(key) if work is merge_trials.trials else None) or submit(self, key, work, *a))
    shared = unwrap(sphere, "auto", measure=False)
    assert sent and (any(len(key) > 1 for key in sent) if batched else True), sent
    assert _digest(shared) == _digest(alone) and shared.info["merges"] == alone.info["merges"]


def _trial_dies_in_a_worker(*args):
    if os.getpid() != PARENT:
        os._exit(1)
    return _trial(*args)


_trial = merge_trials.trial


@pytest.mark.parametrize("batched", [False, True])
def test_a_worker_that_dies_in_a_merge_trial_leaves_it_to_the_caller(sphere, monkeypatch, batched):
    alone = unwrap(sphere, "auto", measure=False)
    _with_workers(monkeypatch, 2)
    _speculate_every_trial(monkeypatch, batched)
    monkeypatch.setattr(merge_trials, "trial", _trial_dies_in_a_worker)
    assert _digest(unwrap(sphere, "auto", measure=False)) == _digest(alone)


def test_collect_and_drop(monkeypatch):
    """A call is collected from its worker, or run here when none started it; a dropped one
    is never handed back."""
    _with_workers(monkeypatch, 2)
    with workers.ChartWorkers(1) as w:
        for key in range(4):  # one worker: one call running, one queued, then none idle
            if w.idle():
                w.submit(key, pow, 3, key)
        assert sorted(w.pending.values()) == [0, 1] and not w.idle()
        w.drop(0)
        assert w.collect(1, pow, 3, 1) == 3  # from the worker, or taken back and run here
        w.submit(2, pow, 3, 2)
        assert w.collect(2, pow, 3, 2) == 9 and not w.pending and w.finished() == []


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


def test_the_pipes_to_the_workers_hold_a_whole_chart(monkeypatch):
    """A call of a chart of 10k faces (~1 MB pickled) fits in the pipe at once, so the worker never
    waits for the caller's feeder thread, which waits for the GIL through the caller's libigl calls."""
    import fcntl

    _with_workers(monkeypatch, 2)
    with workers.ChartWorkers(100) as pool:
        ends = (pool._pool._call_queue._writer, pool._pool._result_queue._writer)
        assert [fcntl.fcntl(c.fileno(), fcntl.F_GETPIPE_SZ) for c in ends] == [workers.PIPE_BYTES] * 2
