"""The vertex split that makes a mesh ready for per-vertex attributes (glTF,
GPUs), and the tolerant weld that undoes near-duplicate splits.

After :func:`split_vertices`, output vertex ``i`` copies source vertex
``vmap[i]`` (``V2 = V[vmap]``) and every attribute index array maps through
its own ``amap``: ``UV2 = UV[amaps[0]]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import bbox_diagonal
from ..grouping import unique_rows, weld_exact

__all__ = ["Split", "split_vertices", "weld_vertices"]


@dataclass(frozen=True)
class Split:
    """Result of :func:`split_vertices`.

    Attributes
    ----------
    vmap : (n2,) int64
        Source vertex of every output vertex, ascending.
    F2 : (m, 3) int64
        Faces over the output vertices.
    amaps : tuple of (n2,) int64
        For each attribute index array passed in, the attribute row of every
        output vertex.
    """

    vmap: np.ndarray
    F2: np.ndarray
    amaps: tuple[np.ndarray, ...]


def split_vertices(F: np.ndarray, *attribute_faces: np.ndarray) -> Split:
    """Give every distinct corner tuple ``(vertex, attr_1, ..., attr_k)`` its own vertex.

    Parameters
    ----------
    F : (m, 3) int64
        Position indices.
    *attribute_faces : (m, 3) int64
        Index arrays of per-corner attributes (``FUV``, ``FN``, ...).

    Returns
    -------
    Split
        Output vertices are ordered by source vertex, then by attribute
        indices, so a mesh whose attributes are already per vertex
        (``FUV == F``) and whose vertices are all used comes back unchanged
        (``vmap == arange(n)``).

    Examples
    --------
    >>> F = np.array([[0, 1, 2], [2, 1, 3]])
    >>> FUV = np.array([[0, 1, 2], [4, 1, 3]])  # vertex 2 has two UVs
    >>> s = split_vertices(F, FUV)
    >>> s.vmap.tolist(), s.amaps[0].tolist()
    ([0, 1, 2, 2, 3], [0, 1, 2, 4, 3])
    """
    F = np.asarray(F, dtype=np.int64)
    f = F.ravel()
    attrs = [np.asarray(a, dtype=np.int64).ravel() for a in attribute_faces]
    n = int(f.max()) + 1 if len(f) else 0
    # A vertex whose corners all carry the same attribute indices becomes one output vertex; only the
    # corners of the others are sorted (one sort of every corner took 0.25 s of writing a 1.3M-face glTF).
    lows = []
    mixed = np.zeros(n, dtype=bool)
    for a in attrs:
        lo = np.full(n, np.iinfo(np.int64).max)
        hi = np.full(n, -1)
        np.minimum.at(lo, f, a)
        np.maximum.at(hi, f, a)
        mixed |= lo != hi
        lows.append(lo)
    count = (np.bincount(f, minlength=n) > 0).astype(np.int64)
    mixed &= count > 0
    corners = np.flatnonzero(mixed[f])
    keys = np.stack([f[corners]] + [a[corners] for a in attrs], axis=1)
    first, inverse = unique_rows(keys)  # the mixed vertices' distinct tuples, ordered by (vertex, attributes)
    vertex = keys[first, 0]
    count[mixed] = np.bincount(vertex, minlength=n)[mixed]
    offset = np.cumsum(count) - count
    starts = np.flatnonzero(np.diff(vertex, prepend=-1))
    slot = offset[vertex] + np.arange(len(vertex)) - np.repeat(starts, np.diff(np.append(starts, len(vertex))))
    F2 = offset[f]
    F2[corners] = slot[inverse]
    vmap = np.repeat(np.arange(n), count)
    amaps = []
    for j, lo in enumerate(lows):
        amap = lo[vmap]
        amap[slot] = keys[first, 1 + j]
        amaps.append(amap)
    return Split(vmap=vmap, F2=F2.reshape(F.shape), amaps=tuple(amaps))


def weld_vertices(V: np.ndarray, UV: np.ndarray, F: np.ndarray, tol: float = 1e-6):
    """Merge per-vertex-UV vertices that share position and UV within a tolerance.

    Parameters
    ----------
    V : (n, 3) float64
    UV : (n, 2) float64
        One UV per vertex (as after :func:`split_vertices`).
    F : (m, 3) int64
    tol : float
        Positions within ``tol * bounding-box diagonal`` and UVs within ``tol``
        (both per coordinate) merge; chains of close pairs merge as one.

    Returns
    -------
    keep : (n2,) int64
        The surviving vertices (the first of each group).
    F2 : (m, 3) int64
        Faces over the survivors: ``V[keep][F2]``.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if tol < 0:
        raise ValueError("tolerance must be non-negative")
    diag = bbox_diagonal(V) or 1.0
    if tol == 0:
        groups = unique_rows(np.column_stack([weld_exact(V)[1], weld_exact(UV)[1]]))[1]
    else:
        X = np.column_stack([V / (tol * diag), UV / tol])
        pairs = cKDTree(X).query_pairs(1.0, p=np.inf, output_type="ndarray")
        g = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(len(V),) * 2)
        groups = connected_components(g, directed=False)[1]
    first_of_group = np.full(groups.max() + 1, len(V), dtype=np.int64)
    np.minimum.at(first_of_group, groups, np.arange(len(V)))
    keep = np.unique(first_of_group[groups])
    new_index = np.full(len(V), -1, dtype=np.int64)
    new_index[keep] = np.arange(len(keep))
    return keep, new_index[first_of_group[groups]][F]
