"""Topology on hand-made meshes with known answers, then on the corpus against its MANIFEST."""

import re

import numpy as np
import pytest

from uvtool.io import read_mesh
from uvtool.connectivity import edge_topology, face_components, topology
from uvtool.grouping import sort_keys, unique_rows, weld_exact

from conftest import corpus_manifest

TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])


def torus(n=8, k=6):
    i, j = np.meshgrid(np.arange(n), np.arange(k), indexing="ij")
    a, b = 2 * np.pi * i / n, 2 * np.pi * j / k
    V = np.stack([(2 + np.cos(b)) * np.cos(a), (2 + np.cos(b)) * np.sin(a), np.sin(b)], -1).reshape(-1, 3)
    idx = lambda p, q: (p % n) * k + (q % k)  # noqa: E731
    F = []
    for p in range(n):
        for q in range(k):
            F += [[idx(p, q), idx(p + 1, q), idx(p + 1, q + 1)], [idx(p, q), idx(p + 1, q + 1), idx(p, q + 1)]]
    return V, np.array(F)


def test_single_triangle():
    t = topology(TET_V[:3], np.array([[0, 1, 2]])).counts
    assert (t.vertices, t.edges, t.faces, t.components) == (3, 3, 1, 1)
    assert t.euler_characteristic == 1 and t.boundary_loops == 1 and t.genus == 0


def test_tetrahedron_is_a_sphere():
    t = topology(TET_V, TET_F).counts
    assert (t.euler_characteristic, t.genus, t.boundary_loops) == (2, 0, 0)
    assert t.non_manifold_edges == t.non_manifold_vertices == t.orientation_conflicts == 0


def test_torus_has_genus_one():
    V, F = torus()
    t = topology(V, F).counts
    assert t.euler_characteristic == 0 and t.genus == 1


def test_flipped_face_is_an_orientation_conflict():
    F = TET_F.copy()
    F[0] = F[0, ::-1]
    t = topology(TET_V, F).counts
    assert t.orientation_conflicts == 3 and t.genus is None


def test_three_faces_on_one_edge_is_non_manifold():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], dtype=float)
    F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    t = topology(V, F).counts
    assert t.non_manifold_edges == 1 and t.genus is None


def test_two_tetrahedra_sharing_a_vertex():
    V = np.vstack([TET_V, TET_V[1:] * -1])
    F2 = np.where(TET_F == 0, 0, TET_F + 3)[:, ::-1]
    t = topology(V, np.vstack([TET_F, F2])).counts
    assert t.non_manifold_vertices == 1 and t.components == 2


def test_degenerate_and_duplicate_faces():
    V = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], dtype=float)
    F = np.array([[0, 1, 2], [0, 1, 3], [3, 1, 0], [0, 0, 3]])
    t = topology(V, F).counts
    assert t.degenerate_faces == 2  # collinear (0,1,2) and repeated vertex (0,0,3)
    assert t.duplicate_faces == 1  # (3,1,0) repeats (0,1,3)


def test_welding_makes_split_vertices_one_surface():
    # A tetrahedron stored glTF-style: three vertices per face.
    V = TET_V[TET_F.ravel()]
    F = np.arange(12).reshape(4, 3)
    t = topology(V, F).counts
    assert (t.vertices, t.genus, t.boundary_loops) == (4, 0, 0)


def test_unique_rows_and_weld():
    keys = np.array([[3, 1], [0, 2], [3, 1], [0, 1]])
    first, inv = unique_rows(keys)
    assert keys[first].tolist() == [[0, 1], [0, 2], [3, 1]]
    assert (keys[first][inv] == keys).all()
    big = np.array([[2**40, 2**40], [0, 0], [2**40, 2**40]])  # too wide to pack: lexsort path
    first, inv = unique_rows(big)
    assert len(first) == 2 and (big[first][inv] == big).all()
    first, inv = weld_exact(np.array([[0.0, 1.0], [-0.0, 1.0], [1.0, 1.0]]))
    assert len(first) == 2 and inv[0] == inv[1]


def test_face_components_of_two_pieces():
    F = np.vstack([TET_F, TET_F + 4])
    n, labels = face_components(len(F), edge_topology(F))
    assert n == 2 and len(set(labels[:4])) == 1 and labels[0] != labels[4]


MANIFEST = corpus_manifest()
WITH_STATS = [f for f, r in MANIFEST.items() if r["faces"] not in ("", "n/a")]


@pytest.mark.slow
@pytest.mark.parametrize("name", WITH_STATS)
def test_corpus_topology_matches_manifest(name, corpus):
    """The MANIFEST's figures were computed independently with trimesh 5.2.5."""
    row = MANIFEST[name]
    mesh = read_mesh(str(corpus / name))
    t = topology(mesh.V, mesh.F).counts
    assert t.faces == int(row["faces"])
    assert t.vertices == int(row["vertices"])
    assert t.components == int(row["components"])
    assert t.boundary_loops == int(row["boundary_loops"])
    genus = re.match(r"g=(\d+)", row["genus-or-euler"])
    chi = int(re.search(r"chi=(-?\d+)", row["genus-or-euler"]).group(1))
    assert t.euler_characteristic == chi
    if genus:
        assert t.genus == int(genus.group(1))
    elif re.search("non-manifold|non-orientable|inconsistent", row["genus-or-euler"]):
        assert t.genus is None
    notes = row["notes"]
    for label, field in [
        ("non-manifold edges", "non_manifold_edges"),
        ("non-manifold vertices", "non_manifold_vertices"),
        ("duplicate faces", "duplicate_faces"),
        ("orientation conflicts \\(2-face edges traversed in the same direction\\)", "orientation_conflicts"),
        ("zero-area faces", "degenerate_faces"),
    ]:
        found = re.search(label + r": (\d+)", notes)
        if found:
            assert getattr(t, field) == int(found.group(1)), field


def test_weld_exact_survives_hash_collisions(monkeypatch):
    """Force every row to the same hash: the exact check must split the one group
    into the right ones, numbered as without collisions."""
    from uvtool import grouping

    rng = np.random.default_rng(0)
    X = rng.random((50, 3))
    X = np.vstack([X, X[:10], X[[3, 3, 7]]])[rng.permutation(63)]
    ref_first, ref_inv = weld_exact(X)
    assert len(ref_first) == 50
    np.testing.assert_array_equal(X[ref_first][ref_inv], X)
    # numbered in order of first occurrence: first ascending, and each group's first row is in it
    assert (np.diff(ref_first) > 0).all() and (ref_inv[ref_first] == np.arange(50)).all()
    for fake in (lambda bits: np.zeros(len(bits), np.uint64),  # everything collides
                 lambda bits: (np.arange(len(bits)) % 3).astype(np.uint64) << np.uint64(60)):  # three colliding groups
        monkeypatch.setattr(grouping, "_row_hash", fake)
        first, inv = weld_exact(X)
        np.testing.assert_array_equal(first, ref_first)
        np.testing.assert_array_equal(inv, ref_inv)


def test_weld_exact_of_float32_is_that_of_its_float64(monkeypatch):
    """An STL's corners are welded as the file's float32: the same groups and numbering as the
    widened float64 rows (-0.0 with 0.0, rows a bit apart kept apart), with and without hash
    collisions; integer input is taken as float64."""
    from uvtool import grouping

    rng = np.random.default_rng(5)
    base = rng.standard_normal((40, 3)).astype(np.float32)
    X = base[rng.integers(0, 40, 300)]
    X[1], X[2] = -0.0, 0.0
    X[5] = np.nextafter(X[6], np.float32(np.inf))  # one ulp from another row
    want = weld_exact(X.astype(np.float64))
    for fake in (None, lambda bits: np.zeros(len(bits), np.uint64)):
        with monkeypatch.context() as patch:
            if fake is not None:
                patch.setattr(grouping, "_row_hash", fake)
            got = weld_exact(X)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
    assert got[1][1] == got[1][2] and got[1][5] != got[1][6]
    np.testing.assert_array_equal(weld_exact(np.array([[1, 2], [1, 2], [0, 0]]))[1], [0, 0, 1])


def test_graph_components_with_and_without_numba_agree(monkeypatch):
    """Union-find (numba loaded) and the vectorised rounds (numba-free start-up) label alike."""
    import numba  # noqa: F401  (loaded: graph_components takes the union-find path)

    from uvtool import connectivity

    rng = np.random.default_rng(3)
    cases = [(int(rng.integers(1, 60)), int(rng.integers(0, 120))) for _ in range(200)] + [(5000, 4000)]
    for n, e in cases:
        a, b = rng.integers(0, n, e), rng.integers(0, n, e)
        fast = connectivity.graph_components(n, a, b)
        with monkeypatch.context() as patch:
            patch.setattr(connectivity, "_union_find", lambda size: None)
            slow = connectivity.graph_components(n, a, b)
        assert fast[0] == slow[0] and np.array_equal(fast[1], slow[1])
    path = np.arange(999)  # a long chain, numbered from its far end
    count, labels = connectivity.graph_components(1000, path[::-1] + 1, path[::-1])
    assert count == 1 and not labels.any()


def test_face_components_with_and_without_numba_agree(monkeypatch):
    """The half-edge union-find (numba loaded) labels faces as the pair arrays' rounds do,
    with and without a mask of the half-edges that join."""
    import numba  # noqa: F401

    from uvtool import connectivity

    rng = np.random.default_rng(5)
    for _ in range(100):
        m = int(rng.integers(1, 80))
        F = rng.integers(0, max(3, m // 2), (m, 3))
        et = edge_topology(F)
        for joins in (None, rng.random(3 * m) < 0.7):
            fast = face_components(m, et, joins)
            with monkeypatch.context() as patch:
                patch.setattr(connectivity, "_union_find", lambda size: None)
                slow = face_components(m, et, joins)
            assert fast[0] == slow[0] and np.array_equal(fast[1], slow[1])


def test_edge_topology_counted_and_sorted_agree(monkeypatch):
    """Half-edges counted into rows by vertex (numba loaded) and edge keys sorted (numba-free
    start-up) give the same arrays, dtypes included: random faces with repeated vertices,
    repeated faces and edges of three or more faces, a hub of more than SHORT_ROW edges
    (its row merge-sorted), and a mesh of distinct edges only."""
    import numba  # noqa: F401

    from uvtool import connectivity
    from uvtool.csr import SHORT_ROW

    rng = np.random.default_rng(8)
    cases = [rng.integers(0, max(3, m // 2), (m, 3)) for m in rng.integers(1, 200, 150)]
    k = 3 * SHORT_ROW
    ring = np.arange(1, k + 1)
    cases.append(np.stack([np.zeros(k, np.int64), ring, np.roll(ring, -1)], 1)[rng.permutation(k)])  # a fan
    cases.append(np.arange(300).reshape(-1, 3))  # a soup: every edge its own
    for F in cases:
        fast = edge_topology(F)
        with monkeypatch.context() as patch:
            patch.setattr(connectivity, "_csr", lambda size: None)
            slow = edge_topology(F)
        for name in ("edges", "he_edge", "he_order", "start", "count", "he_first"):
            a, b = getattr(fast, name), getattr(slow, name)
            assert a.dtype == b.dtype and np.array_equal(a, b), name


def test_compact_labels_is_np_unique():
    from uvtool.grouping import compact_labels

    rng = np.random.default_rng(4)
    for labels in (np.zeros(0, np.int64), np.array([5]), rng.integers(0, 50, 300), rng.integers(0, 5, 40) * 7,
                   np.array([3, 3, 0, 9, 0])):
        used, dense = compact_labels(labels)
        want_used, want_dense = np.unique(labels, return_inverse=True)
        np.testing.assert_array_equal(used, want_used)
        np.testing.assert_array_equal(dense, want_dense)
        assert dense.dtype == np.int64


@pytest.mark.parametrize("bound", [2**20, 2**45, 2**58, 2**62])
def test_sort_keys_matches_a_stable_argsort_for_narrow_and_wide_keys(bound):
    """Keys that carry their index in 63 bits, keys split by their top bits first
    (8- and 16-bit parts) and keys too wide for either: the same order, ties by index."""
    rng = np.random.default_rng(bound % 1000)
    for r in (1, 2, 1000, 300_000):
        keys = rng.integers(0, bound, r, dtype=np.int64)
        keys[rng.integers(0, r, r // 3)] = keys[rng.integers(0, r, r // 3)]  # ties
        values, order = sort_keys(keys, bound)
        expected = np.argsort(keys, kind="stable")
        assert np.array_equal(order, expected) and np.array_equal(values, keys[expected])


def test_edge_topology_is_int32_and_matches_int64_keys_beyond_46341_vertices():
    """Edge arrays are int32 (half the memory); with 62,500 vertices an edge key a * n + b
    exceeds 2^31, so the edges, the half-edges' edges and their first half-edges must still be
    what plain int64 keys give."""
    k = 250
    i, j = np.meshgrid(np.arange(k - 1), np.arange(k - 1), indexing="ij")
    a = (i * k + j).ravel()
    F = np.concatenate([np.stack([a, a + k, a + k + 1], 1), np.stack([a, a + k + 1, a + 1], 1)])
    F = F[np.random.default_rng(0).permutation(len(F))]
    et = edge_topology(F)
    for name in ("edges", "he_edge", "he_order", "start", "count", "he_first"):
        assert getattr(et, name).dtype == np.int32, name
    src, dst = F.ravel(), F[:, [1, 2, 0]].ravel()
    key = np.minimum(src, dst) * np.int64(k * k) + np.maximum(src, dst)
    want, inverse = np.unique(key, return_inverse=True)
    np.testing.assert_array_equal(et.edges[:, 0].astype(np.int64) * (k * k) + et.edges[:, 1], want)
    np.testing.assert_array_equal(et.he_edge, inverse)
    np.testing.assert_array_equal(et.count, np.bincount(inverse))
    first = np.full(len(want), len(key))
    np.minimum.at(first, inverse, np.arange(len(key)))
    np.testing.assert_array_equal(et.he_first, first[inverse])  # each edge's first half-edge, in index order
