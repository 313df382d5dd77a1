"""Chart borders redrawn along minimum cuts (uvtool.unwrapping.borders), with hand answers."""

import numpy as np
import pytest

from uvtool.breadth_first import side_components
from uvtool.unwrapping.borders import _max_flow_cut, straighten_borders
from uvtool.unwrapping.charts import face_adjacency


def _grid(n):
    """An n x n grid of unit squares in the plane z = 0, two triangles each; (V, F, face centres)."""
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return V, F, V[F].mean(axis=1)


def _border_length(V, F, labels):
    """3D length of the edges between faces of different labels."""
    start, nbr = face_adjacency(F)
    rows = np.repeat(np.arange(len(F)), np.diff(start))
    total = 0.0
    for f, g in zip(rows, nbr):
        if f < g and labels[f] != labels[g]:
            shared = np.intersect1d(F[f], F[g])
            total += np.linalg.norm(V[shared[0]] - V[shared[1]])
    return total


def _straighten(V, F, labels, cos_limit=np.cos(np.radians(65.0))):
    start, nbr = face_adjacency(F)
    normals = np.tile([0.0, 0.0, 1.0], (len(F), 1))
    F = np.array(F, dtype=np.int64)
    F.setflags(write=False)  # read-only, as Topology.Fw is: the kernel variant segment uses (no extra compile)
    return straighten_borders(labels, start, nbr, F, V, normals, np.ones(len(F)), cos_limit)


def test_a_zigzag_border_becomes_the_straight_line():
    n = 8
    V, F, c = _grid(n)
    # Rows alternate between the border at x = 4 and x = 5: a saw of n - 1 unit steps.
    labels = (c[:, 0] > n / 2 + (np.floor(c[:, 1]) % 2)).astype(np.int64)
    assert _border_length(V, F, labels) == pytest.approx(n + n - 1)
    new, redrawn = _straighten(V, F, labels)
    assert redrawn >= 1
    # Any curve from the bottom edge to the top one is at least n long; a straight grid line is n.
    assert _border_length(V, F, new) == pytest.approx(n)
    x_left = c[new == new[0], 0]
    assert x_left.max() < c[new != new[0], 0].min()  # one vertical grid line separates the charts
    assert 1 <= np.ceil(x_left.max()) <= n - 1  # (every such line is as short; the band picks one)


def test_faces_outside_the_other_charts_cone_stay():
    V, F, c = _grid(8)
    labels = (c[:, 0] > 4 + (np.floor(c[:, 1]) % 2)).astype(np.int64)
    new, redrawn = _straighten(V, F, labels, cos_limit=1.5)  # no face lies within any cone
    assert redrawn == 0
    np.testing.assert_array_equal(new, labels)


def test_a_small_chart_inside_the_band_is_absorbed():
    V, F, c = _grid(8)
    labels = np.zeros(len(F), dtype=np.int64)
    labels[(np.floor(c[:, 0]) == 3) & (np.floor(c[:, 1]) == 3)] = 1  # one square, two faces
    assert _border_length(V, F, labels) == pytest.approx(4)
    new, _ = _straighten(V, F, labels)
    assert (new == 0).all()


def test_every_chart_stays_edge_connected():
    rng = np.random.default_rng(3)
    V, F, c = _grid(12)
    labels = np.minimum((c[:, 0] + rng.uniform(-1.5, 1.5, len(F))) // 4, 2).astype(np.int64)
    start, nbr = face_adjacency(F)
    labels = side_components(start, nbr, np.maximum(labels, 0))[1]
    new, _ = _straighten(V, F, labels)
    assert side_components(start, nbr, new)[0] == new.max() + 1  # one piece per label, labels dense
    assert _border_length(V, F, new) <= _border_length(V, F, labels)


def test_pairs_side_by_side_give_the_sequential_labels(monkeypatch):
    """Waves of pairs that share no chart, split between two threads, redraw every border as the
    one-thread order does (a grid of 40 x 40 squares in 100 jagged charts: many pairs, long waves)."""
    from uvtool.unwrapping import borders

    rng = np.random.default_rng(5)
    V, F, c = _grid(40)
    labels = ((c[:, 0] + rng.uniform(-1.5, 1.5, len(F))) // 4 * 10
              + (c[:, 1] + rng.uniform(-1.5, 1.5, len(F))) // 4).astype(np.int64)
    start, nbr = face_adjacency(F)
    labels = side_components(start, nbr, np.clip(labels, 0, None))[1]
    monkeypatch.setattr(borders, "SPLIT_FACES", 8)  # split every wave of two or more pairs
    waves, halves = [], borders._halves
    monkeypatch.setattr(borders, "_halves", lambda pairs, cost: (waves.append(len(pairs)), halves(pairs, cost))[1])
    monkeypatch.setattr(borders, "thread_budget", lambda: 2)
    two, redrawn_two = _straighten(V, F, labels)
    assert waves, "no wave was split"
    monkeypatch.setattr(borders, "thread_budget", lambda: 1)
    one, redrawn_one = _straighten(V, F, labels)
    np.testing.assert_array_equal(two, one)
    assert redrawn_two == redrawn_one > 0


def test_max_flow_of_a_chain_cuts_its_weakest_link():
    # source -> 0 -5- 1 -1- 2 -5- 3 -> sink, the terminal links unbreakable
    eu, ev = np.array([0, 1, 2]), np.array([1, 2, 3])
    src = np.array([np.inf, 0, 0, 0])
    snk = np.array([0, 0, 0, np.inf])
    side, flow = _max_flow_cut(4, eu, ev, np.array([5.0, 1.0, 5.0]), src, snk)
    assert flow == pytest.approx(1.0)
    np.testing.assert_array_equal(side, [True, True, False, False])


def test_max_flow_adds_parallel_paths():
    # source -4-> 0 -2-> sink, source -3-> 1 -6-> sink, 0 -1- 1: the cheapest cut keeps 0 with the
    # source: 3 (source-1) + 2 (0-sink) + 1 (0-1) = 6; the others cost 7, 8 and 11
    side, flow = _max_flow_cut(2, np.array([0]), np.array([1]), np.array([1.0]),
                               np.array([4.0, 3.0]), np.array([2.0, 6.0]))
    assert flow == pytest.approx(6.0)
    np.testing.assert_array_equal(side, [True, False])
