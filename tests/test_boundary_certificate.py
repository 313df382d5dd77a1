"""The boundary certificate of injectivity (metrics.injectivity.certify_injective)
and its use by find_overlaps."""

from __future__ import annotations

import numpy as np

from uvtool.metrics.injectivity import certify_injective
from uvtool.metrics.overlap import find_overlaps
from uvtool.geometry import double_areas

from conftest import grid


def certified(UV, F):
    return certify_injective(UV[F], F)


def scan_pairs(UV, F):
    return find_overlaps(UV[F], np.ones(len(F), bool)).pairs


def annulus(n=12, r0=1.0, r1=2.0, centre=(0.0, 0.0)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([np.cos(t), np.sin(t)])
    UV = np.vstack([r0 * ring, r1 * ring]) + centre
    F = np.array([f for i in range(n) for f in ([i, (i + 1) % n, n + (i + 1) % n], [i, n + (i + 1) % n, n + i])])
    return UV, F


def test_a_flat_disk_is_certified_and_so_is_its_mirror_image():
    V, F = grid(5)
    assert certified(V[:, :2], F)
    assert certified(V[:, :2] * [-1, 1], F)  # every face clockwise: a chart mirrored as a whole


def test_a_strip_bent_over_itself_is_not():
    # A 1 x 8 strip of quads bent round so its end overlaps its start: faces stay CCW, the boundary crosses.
    n = 9
    F = np.array([f for i in range(n - 1) for f in ([i, i + 1, n + i + 1], [i, n + i + 1, n + i])])
    for turn, overlapping in ((1.6, False), (2.3, True)):
        t = np.linspace(0, turn * np.pi, n)
        UV = np.vstack([np.column_stack([np.cos(t), np.sin(t)]), 1.5 * np.column_stack([np.cos(t), np.sin(t)])])
        assert (scan_pairs(UV, F) > 0) == overlapping
        assert certified(UV, F) != overlapping


def test_holes_and_charts_in_holes_are_certified():
    UV, F = annulus()
    assert certified(UV, F)
    # A small disk inside the hole: two charts, three loops, nothing covered twice.
    V, G = grid(3)
    inner = V[:, :2] * 0.5 - 0.25
    UV2, F2 = np.vstack([UV, inner]), np.vstack([F, G + len(UV)])
    assert scan_pairs(UV2, F2) == 0 and certified(UV2, F2)


def test_a_chart_lying_inside_another_is_not():
    # Boundaries never meet, but the small chart lies on the big one's faces: covered twice.
    V, F = grid(4)
    big = V[:, :2] * 4.0
    small = V[:, :2] * 0.3 + 1.1
    UV, F2 = np.vstack([big, small]), np.vstack([F, F + len(V)])
    assert scan_pairs(UV, F2) > 0
    assert not certified(UV, F2)
    # A triangle lying on an annulus's faces, away from its loops: refused too.
    UV, F = annulus()
    ring_piece = np.array([[1.4, -0.05], [1.6, -0.05], [1.5, 0.1]])
    assert not certified(np.vstack([UV, ring_piece]), np.vstack([F, [[24, 25, 26]]]))


def test_pinches_touches_folds_and_flips_are_not_certified():
    # Two triangles meeting at one vertex: the boundary passes that vertex twice.
    UV = np.array([[0.0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]])
    assert not certified(UV, np.array([[0, 1, 2], [0, 3, 4]]))
    # Two triangles whose separate corners sit on the same UV point: the boundary touches itself.
    UV = np.array([[0.0, 0], [1, 0], [0, 1], [0, 0], [-1, 0], [0, -1]])
    assert not certified(UV, np.array([[0, 1, 2], [0, 2, 3], [3, 4, 5]]))
    # A closed fan that winds twice round its centre: every edge is interior but the rim, which crosses itself.
    n = 9
    t = np.linspace(0, 4 * np.pi, n, endpoint=False)
    UV = np.vstack([[0.0, 0.0], np.column_stack([np.cos(t), np.sin(t)])])
    F = np.array([[0, 1 + i, 1 + (i + 1) % n] for i in range(n)])
    assert scan_pairs(UV, F) > 0 and not certified(UV, F)
    # One face of a grid flipped: its edges run the same way as its neighbours'.
    V, F = grid(4)
    UV = V[:, :2].copy()
    UV[6] = UV[6] + [0.0, 0.9]
    assert (double_areas(UV, F) < 0).any()
    assert not certified(UV, F)


def random_layout(rng):
    """A few random star-shaped fans (some folded past a full turn), scattered so some overlap."""
    UV, F = [], []
    for _ in range(int(rng.integers(1, 4))):
        n = int(rng.integers(6, 14))
        t = np.sort(rng.uniform(0, rng.uniform(1.0, 2.6) * np.pi, n))
        r = rng.uniform(0.3, 1.0, n)
        pts = np.vstack([[0.0, 0.0], np.column_stack([r * np.cos(t), r * np.sin(t)])]) + rng.uniform(0, 3, 2)
        if rng.random() < 0.5:
            pts = pts * [-1, 1]
        F.append(np.array([[0, i, i + 1] for i in range(1, n)]) + sum(len(u) for u in UV))
        UV.append(pts)
    return np.vstack(UV), np.vstack(F)


def test_certificate_agrees_with_the_full_test_on_random_layouts():
    rng = np.random.default_rng(3)
    certified_count = overlapping = 0
    for _ in range(300):
        UV, F = random_layout(rng)
        if (double_areas(UV, F) == 0).any():
            continue
        pairs = scan_pairs(UV, F)
        overlapping += pairs > 0
        if certified(UV, F):
            certified_count += 1
            assert pairs == 0
        # find_overlaps with the shared corners gives the same answer whichever way it takes.
        assert find_overlaps(UV[F], np.ones(len(F), bool), corners=F).pairs == pairs
    assert certified_count > 40 and overlapping > 40


def test_one_midpoint_a_loop():
    """An annulus has two boundary loops: one half-edge of each is tested, each on its loop."""
    from uvtool.metrics.injectivity import _one_per_loop, _oriented_boundary

    UV, F = annulus(n=12)
    border = _oriented_boundary(UV, F, np.empty(3 * len(F), np.int32))
    assert len(border) == 24  # 12 rim edges, 12 hole edges, each once, counter-clockwise
    picked = _one_per_loop(border, len(UV))
    sources = border[picked, 1]
    assert len(picked) == 2 and sorted(s < 12 for s in sources) == [False, True]  # one inner, one outer


def test_a_fan_around_a_hub_is_certified_and_a_wedge_on_top_is_not():
    """A hub vertex with thousands of half-edges (faces shuffled): each is counted by binary
    search in its sorted row; a copy of one wedge laid over the disc is caught."""
    k = 2000
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    UV = np.vstack([[0.0, 0.0], np.column_stack([np.cos(t), np.sin(t)])])
    F = np.array([[0, 1 + i, 1 + (i + 1) % k] for i in range(k)])[np.random.default_rng(3).permutation(k)]
    assert certified(UV, F)
    UV2 = np.vstack([UV, [[0.5, 0.1], [0.6, 0.1], [0.55, 0.2]]])  # a small separate triangle inside the disc
    assert not certified(UV2, np.vstack([F, [[k + 1, k + 2, k + 3]]]))
