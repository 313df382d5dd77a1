"""Cutting a chart into pieces: in two when no map of it passes the checks
(:func:`split`), and across or along it when it would not pack
(:func:`cut_for_packing`). Every piece comes with the chart's vertices it keeps.
"""

from __future__ import annotations

import numpy as np

from ..breadth_first import hops, side_components
from ..grouping import compact_labels
from .charts import ChartMesh, chart_areas, face_adjacency
from .chart_shapes import concatenated, distinct, min_box, min_boxes, turned, turned_extents, uv_areas

__all__ = ["split", "far_apart", "chart_pieces", "cut_for_packing"]


def split(chart: ChartMesh) -> list[tuple[ChartMesh, np.ndarray]]:
    """Two (or more, if disconnected) pieces: faces go to the nearer of two
    far-apart seeds. Each piece comes with the chart's vertices it keeps
    (``chart.V[used]`` are its positions)."""
    F = chart.F
    q = len(F)
    start, nbr = face_adjacency(F)
    a, b = far_apart(chart.V[F].mean(axis=1))
    da, db = hops(start, nbr, a), hops(start, nbr, b)
    side = ((db >= 0) & ((da < 0) | (db < da))).astype(np.int64)
    # Keep pieces edge-connected: every connected part of each side is its own chart.
    n, labels = side_components(start, nbr, side)
    if n < 2:  # the adjacency did not separate them (e.g. faces joined only at vertices)
        labels = np.arange(q) % 2
        n = 2
    return chart_pieces(chart, labels, n)


def far_apart(c: np.ndarray) -> tuple[int, int]:
    """Two far-apart points of ``c`` (q, d): the farthest from the mean, and the farthest from that."""
    a = int(np.argmax(np.linalg.norm(c - c.mean(axis=0), axis=1)))
    return a, int(np.argmax(np.linalg.norm(c - c[a], axis=1)))


def chart_pieces(chart: ChartMesh, labels: np.ndarray, n: int) -> list[tuple[ChartMesh, np.ndarray]]:
    """The chart's faces labelled ``k`` as chart ``k`` (0..n-1), each with the chart's vertices it keeps."""
    pieces = []
    for k in range(n):
        faces = np.flatnonzero(labels == k)
        used = np.unique(chart.F[faces])
        local = np.full(len(chart.V), -1, dtype=np.int64)
        local[used] = np.arange(len(used))
        pieces.append((ChartMesh(chart.V[used], local[chart.F[faces]], chart.faces[faces], chart.vertices[used]), used))
    return pieces


def _cut_across(chart: ChartMesh, UV: np.ndarray, angle: float, count: int) -> list[tuple[ChartMesh, np.ndarray]]:
    """The chart cut across its long axis (``angle`` turns it along x) into ``count`` bands of equal
    length; a band that falls apart is one piece per part."""
    x = turned(UV[chart.F].mean(axis=1), angle)[:, 0]
    band = np.minimum(((x - x.min()) / (np.ptp(x) or 1.0) * count).astype(np.int64), count - 1)
    start, nbr = face_adjacency(chart.F)
    n, labels = side_components(start, nbr, band)
    return chart_pieces(chart, labels, n)


def _absorb_specks(rows: np.ndarray, nbr: np.ndarray, labels: np.ndarray, min_faces: int) -> tuple[int, np.ndarray]:
    """Pieces of fewer than ``min_faces`` faces (a saw-tooth border's teeth left alone in a band) joined to a
    neighbouring piece; ``rows``, ``nbr``: the face adjacency as pairs. Returns the count and labels 0..n-1."""
    for _ in range(8):
        small = np.bincount(labels)[labels] < min_faces
        edge = small[rows] & ~small[nbr]
        if not small.any() or not edge.any():
            break
        labels = labels.copy()
        labels[rows[edge]] = labels[nbr[edge]]
    uniq, labels = compact_labels(labels)
    return len(uniq), labels


def _cut_along(chart: ChartMesh, UV: np.ndarray, box: float) -> list[tuple[ChartMesh, np.ndarray]] | None:
    """The fewest bands of equal distance along the chart from one end (2, 3, 4, 6 or 8) whose
    minimal rectangles total under :data:`CUT_SAVING` of ``box``, the chart's; None if none do.
    A band may part in two (around a loop), not in more; specks a saw-tooth border leaves alone
    in a band join a neighbour. Distance is measured between face centres in UV over the face adjacency
    (Dijkstra), so the cuts run straight across a strip."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    start, nbr = face_adjacency(chart.F)
    c = UV[chart.F].mean(axis=1)
    q = len(c)
    rows = np.repeat(np.arange(q), np.diff(start))
    graph = csr_matrix((np.linalg.norm(c[rows] - c[nbr], axis=1) + 1e-300, (rows, nbr)), shape=(q, q))
    dist = dijkstra(graph, indices=far_apart(c)[1])  # from one end
    far = float(dist.max())
    if not np.isfinite(far) or far <= 0:
        return None
    for count in (2, 3, 4, 6, 8):
        n, labels = side_components(start, nbr, np.minimum((dist / far * count).astype(np.int64), count - 1))
        n, labels = _absorb_specks(rows, nbr, labels, max(2, q // (20 * count)))
        if n > 2 * count:  # bands fall apart in many pieces: not a strip (a loop's band may part in two)
            continue
        pieces = chart_pieces(chart, labels, n)
        if sum(min_box(UV[used])[1] for _, used in pieces) < CUT_SAVING * box:
            return pieces
    return None


FILL = 0.4  # a chart filling less of its smallest bounding rectangle is a candidate for a cut along it
CUT_SAVING = 0.6  # the pieces' rectangles must total at most this share of the chart's
LONG = 0.5  # a chart longer than this share of the atlas's side (all charts at one density) is cut across
ASPECT = 4.0  # ... when it is also this many times longer than wide
CUT_MIN_FACES = 16


def _measures(charts: list[tuple[ChartMesh, np.ndarray]]) -> dict:
    """By id of a chart's ChartMesh, for those of at least :data:`CUT_MIN_FACES` faces: its UV
    area, :func:`~uvtool.unwrapping.chart_shapes.min_box` (angle, area) and the extent of its UVs turned
    by that angle, computed for all charts in a few numba passes (a chart at a time they cost
    60 µs, and a kitbashed mesh has thousands) with the same arithmetic, once for the copies of
    a part's chart (they hold its arrays)."""
    charts = [(c, UV) for c, UV in charts if len(c.F) >= CUT_MIN_FACES]
    if not charts:
        return {}
    first, inverse = distinct([UV for _, UV in charts], [c.F for c, _ in charts])  # copies: once
    UV, F, p_off, f_off = concatenated([charts[k][1] for k in first], [charts[k][0].F for k in first])
    angles, boxes = min_boxes(UV, p_off)
    extents = turned_extents(UV, p_off, np.cos(angles), np.sin(angles))
    areas = uv_areas(UV, F, p_off, f_off)
    return {id(c): (float(areas[d]), float(angles[d]), float(boxes[d]), extents[d])
            for (c, _), d in zip(charts, inverse.tolist())}


def cut_for_packing(done: list[tuple[ChartMesh, np.ndarray]],
                     area: np.ndarray) -> tuple[list[tuple[ChartMesh, np.ndarray]], int]:
    """Cut the charts a packer cannot place well: pieces keep the chart's UVs
    (a part of an injective layout is injective, its distortion unchanged).

    * A long chart (a strip, a tube, a limb) whose length at the common texel
      density exceeds :data:`LONG` of the side of the square all charts would
      fill, and its width :data:`ASPECT` times, sets the atlas's size alone:
      it is cut across its long axis into pieces no longer than that.
    * A curved chart (a bent strip, the rim of a bent sheet, a loop) that
      fills under :data:`FILL` of its minimal bounding rectangle is cut into
      the fewest bands along it whose rectangles total under
      :data:`CUT_SAVING` of its own (:func:`_cut_along`; a packer wastes the
      space a banana encloses); pieces are cut again while that pays.

    Compact charts, however shaped, stay whole, and every cut runs across a
    thin part (a short seam).

    Parameters
    ----------
    done : list of (ChartMesh, (p, 2) UV)
    area : (m,) float64 3D face areas

    Returns
    -------
    charts : the charts, cut
    areas : list of float, each one's 3D area (``area[chart.faces].sum()``)
    cuts : int
    """
    sums = chart_areas([c for c, _ in done], area)
    total = float(sum(sums))  # numpy scalars added in turn, as the charts' own sums were
    side = np.sqrt(total / 0.7)  # the atlas's side at a typical utilization
    known = _measures(done)
    out, out_areas, cuts = [], [], 0
    for (chart, UV), a3 in zip(reversed(done), sums[::-1].tolist()):  # last first, each piece as it is cut
        if len(chart.F) < CUT_MIN_FACES:
            out.append((chart, UV))
            out_areas.append(a3)
            continue
        stack = [(chart, UV, a3)]
        while stack:
            chart, UV, a3 = stack.pop()
            if len(chart.F) >= CUT_MIN_FACES:
                a2, angle, box, extent = known.pop(id(chart), None) or _measures([(chart, UV)])[id(chart)]
                scale = np.sqrt(a3 / a2) if a2 > 0 else 0.0
                extent = extent * scale  # (length, width) at the common density
                pieces = None
                if extent[0] > LONG * side and extent[0] > ASPECT * extent[1]:
                    pieces = _cut_across(chart, UV, angle, int(np.ceil(extent[0] / (LONG * side))))
                elif a2 < FILL * box:
                    pieces = _cut_along(chart, UV, box)
                if pieces is not None and len(pieces) > 1:
                    stack.extend((piece, UV[used], float(area[piece.faces].sum())) for piece, used in pieces)
                    cuts += 1
                    continue
            out.append((chart, UV))
            out_areas.append(a3)
    return out, out_areas, cuts
