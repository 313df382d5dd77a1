"""The one-simple-boundary-loop certificate of injectivity (metrics.injectivity)."""

from __future__ import annotations

import numpy as np

from uvtool.metrics.injectivity import simple_boundary_loop
from uvtool.metrics.overlap import find_overlaps
from uvtool.geometry import double_areas

from conftest import grid


def test_a_flat_disk_is_certified():
    V, F = grid(5)
    assert simple_boundary_loop(V[:, :2], F)


def test_a_strip_bent_over_itself_is_not():
    # A 1 x 8 strip of quads bent round so its end overlaps its start: faces stay CCW, the boundary crosses.
    n = 9
    t = np.linspace(0, 1.6 * np.pi, n)
    inner, outer = np.column_stack([np.cos(t), np.sin(t)]), 1.5 * np.column_stack([np.cos(t), np.sin(t)])
    UV = np.vstack([inner, outer])
    F = np.array([f for i in range(n - 1) for f in ([i, i + 1, n + i + 1], [i, n + i + 1, n + i])])
    assert simple_boundary_loop(UV, F)  # 1.6 pi: no overlap yet
    t = np.linspace(0, 2.3 * np.pi, n)
    UV = np.vstack([np.column_stack([np.cos(t), np.sin(t)]), 1.5 * np.column_stack([np.cos(t), np.sin(t)])])
    assert find_overlaps(UV[F], np.ones(len(F), bool)).pairs > 0
    assert not simple_boundary_loop(UV, F)


def test_two_loops_and_pinches_are_not_certified():
    # An annulus (two boundary loops) is left to the full test.
    n = 12
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    UV = np.vstack([np.column_stack([np.cos(t), np.sin(t)]), 2 * np.column_stack([np.cos(t), np.sin(t)])])
    F = np.array([f for i in range(n) for f in ([i, (i + 1) % n, n + (i + 1) % n], [i, n + (i + 1) % n, n + i])])
    assert not simple_boundary_loop(UV, F)
    # Two triangles meeting at one vertex: the loop passes that vertex twice.
    UV = np.array([[0.0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]])
    F = np.array([[0, 1, 2], [0, 3, 4]])
    assert not simple_boundary_loop(UV, F)
    # Two triangles whose separate corners sit on the same UV point: the boundary touches itself.
    UV = np.array([[0.0, 0], [1, 0], [0, 1], [0, 0], [-1, 0], [0, -1]])
    F = np.array([[0, 1, 2], [0, 2, 3], [3, 4, 5]])
    assert not simple_boundary_loop(UV, F)


def test_certificate_agrees_with_the_full_test_on_random_charts():
    # Random star-shaped fans, some folded past a full turn: certified only when the exact test finds no overlap.
    rng = np.random.default_rng(3)
    certified = overlapping = 0
    for _ in range(200):
        n = int(rng.integers(8, 20))
        turn = rng.uniform(1.0, 3.0) * np.pi
        t = np.sort(rng.uniform(0, turn, n))
        r = rng.uniform(0.3, 1.0, n)
        UV = np.vstack([[0.0, 0.0], np.column_stack([r * np.cos(t), r * np.sin(t)])])
        F = np.array([[0, i, i + 1] for i in range(1, n)])
        if not (double_areas(UV, F) > 0).all():
            continue
        pairs = find_overlaps(UV[F], np.ones(len(F), bool)).pairs
        overlapping += pairs > 0
        if simple_boundary_loop(UV, F):
            certified += 1
            assert pairs == 0
    assert certified > 20 and overlapping > 20
