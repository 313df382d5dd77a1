"""Repeated parts: found by connectivity and a similarity fit, charted once, given to every copy."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from uvtool import Mesh, topology, unwrap
from uvtool.seams import uv_charts
from uvtool.unwrapping.options import UnwrapOptions
from uvtool.unwrapping.repeats import TOLERANCE, find_repeats


def _turn(angle: float, axis: int) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _assembled(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    Vs, Fs, n = [], [], 0
    for V, F in parts:
        Vs.append(V)
        Fs.append(F + n)
        n += len(V)
    return np.vstack(Vs), np.vstack(Fs)


def _box(scale=1.0, stretch=(1.0, 1.0, 1.0), R=np.eye(3), at=(0.0, 0.0, 0.0)):
    b = trimesh.creation.box()
    return (np.asarray(b.vertices) * stretch * scale) @ R.T + at, np.asarray(b.faces, np.int64)


def _found(V, F):
    topo = topology(V, F)
    return find_repeats(topo.Fw, topo.parts, V[topo.weld_first], np.zeros(len(F), bool))


def test_copies_are_found_up_to_turn_mirror_scale_and_move_with_the_smallest_first():
    mirror = np.diag([-1.0, 1.0, 1.0])
    V, F = _assembled([
        _box(2.0, at=(5, 0, 0)),                                   # part 0: faces 0-11
        _box(0.5, R=_turn(0.7, 2) @ _turn(0.3, 0), at=(0, 9, 0)),  # part 1, the smallest
        _box(1.0, stretch=(1, 1, 3)),                              # part 2: the same faces, not similar
        _box(1.5, R=mirror @ _turn(1.1, 1), at=(-7, 0, 2)),        # part 3: mirrored
    ])
    r = _found(V, F)
    assert len(r.faces) == 1 and r.copies == 2
    assert r.faces[0][:, 0].tolist() == [12, 36, 0]  # by size, the smallest (the representative) first
    assert (r.faces[0] == np.array([12, 36, 0])[:, None] + np.arange(12)).all()  # faces correspond in order
    corners = _box()[1].ravel()
    _, at = np.unique(corners, return_index=True)
    appearance = corners[np.sort(at)]  # the box's vertices in order of first use
    assert (r.vertices[0] == np.array([8, 24, 0])[:, None] + appearance).all()


def test_reordered_faces_degenerate_faces_and_shapes_beyond_the_tolerance_are_not_copies():
    V0, F0 = _box()
    # The same box with its faces in another order: not recognised (parts must keep their order).
    V, F = _assembled([(V0, F0), (V0 + 5, F0[::-1].copy())])
    assert _found(V, F) is None
    # A copy moved by more than the tolerance at one vertex: its own part; just within: a copy.
    radius = np.sqrt(((V0 - V0.mean(axis=0)) ** 2).sum(axis=1).mean())
    for shift, copies in ((3 * TOLERANCE, 0), (0.3 * TOLERANCE, 1)):
        V1 = V0.copy()
        V1[0, 0] += shift * radius
        r = _found(*_assembled([(V0, F0), (V1 + 5, F0)]))
        assert (r.copies if r is not None else 0) == copies
    # The same faces degenerate in both, or not.
    V, F = _assembled([(V0, F0), (V0 + 5, F0)])
    topo = topology(V, F)
    one = np.zeros(len(F), bool)
    one[3] = True
    assert find_repeats(topo.Fw, topo.parts, V, one) is None
    one[15] = True
    assert find_repeats(topo.Fw, topo.parts, V, one).copies == 1


def test_parts_too_small_to_pay_are_left_alone():
    tri = (np.eye(3), np.array([[0, 1, 2]]))
    assert _found(*_assembled([tri, (tri[0] + 3, tri[1])])) is None


def _similar_triangles(A: np.ndarray, B: np.ndarray) -> bool:
    """Whether UV triangles A, B (k, 3, 2) have the same shapes up to one common scale."""
    def sides(T):
        return np.linalg.norm(T - T[:, [1, 2, 0]], axis=2)
    a, b = sides(A), sides(B)
    return np.allclose(a / a.sum(), b / b.sum(), rtol=1e-6, atol=1e-9)


def test_every_copy_gets_the_charts_and_uvs_of_its_representative():
    s = trimesh.creation.icosphere(subdivisions=2)
    P = np.asarray(s.vertices)
    F1 = np.asarray(s.faces, np.int64)
    rng = np.random.default_rng(3)
    turns = [_turn(*rng.uniform(0, 6, 1), k % 3) for k in range(4)]
    V, F = _assembled([(P * (1 + 0.3 * k) @ turns[k].T + [4.0 * k, 0, 0], F1) for k in range(4)]
                      + [_box(0.7, stretch=(1, 2, 0.5), at=(0, 6, 0))])
    mesh = Mesh(V, F)
    out = unwrap(mesh, "auto", UnwrapOptions(resolution=512))
    u = out.report["unwrap"]
    assert u["repeated_parts"] == 3
    inj = out.report["injectivity"]
    assert inj["flipped_faces"] == 0 and inj["overlapping_face_pairs"] == 0
    # The counts stand for the whole mesh: the charts flattened, less the merges, are the charts (no
    # chart here is cut for packing, which would add its pieces).
    assert u["cuts_for_packing"] == 0
    assert sum(u["chart_methods"].values()) - u["merges"] == u["charts"]
    uv = out.mesh.uv(0)
    T = uv.UV[uv.FUV]  # (m, 3, 2)
    n = len(F1)
    rep = 0  # the smallest sphere
    for k in range(1, 4):
        assert _similar_triangles(T[rep * n:(rep + 1) * n], T[k * n:(k + 1) * n])
    # The same chart structure: faces that share a chart in the representative share one in each copy.
    charts = uv_charts(topology(V, F), uv).labels
    first = charts[:n]
    for k in range(1, 4):
        other = charts[k * n:(k + 1) * n]
        assert len(np.unique(first)) == len(np.unique(other))
        pairs = np.unique(np.stack([first, other], axis=1), axis=0)
        assert len(pairs) == len(np.unique(first))  # a one-to-one relabelling
    # Without reuse: every part charted on its own, every count its own; as valid.
    alone = unwrap(mesh, "auto", UnwrapOptions(resolution=512, reuse_repeats=False)).report
    assert alone["unwrap"]["repeated_parts"] == 0
    assert alone["injectivity"]["flipped_faces"] == 0 and alone["injectivity"]["overlapping_face_pairs"] == 0
    a = alone["unwrap"]
    assert a["cuts_for_packing"] == 0 and sum(a["chart_methods"].values()) - a["merges"] == a["charts"]
    assert out.report["distortion"]["stretch_l2"] == pytest.approx(alone["distortion"]["stretch_l2"], abs=0.01)


def test_existing_seams_kept_turn_reuse_off():
    V, F = _assembled([_box(), _box(at=(4, 0, 0))])
    mesh = unwrap(Mesh(V, F), "auto").mesh
    again = unwrap(mesh, "auto", UnwrapOptions(respect_seams=True)).report["unwrap"]
    assert again["repeated_parts"] == 0
    assert unwrap(Mesh(V, F), "auto").report["unwrap"]["repeated_parts"] == 1
