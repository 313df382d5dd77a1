"""Small charts through auto's chain in one compiled call (uvtool.unwrapping.small_charts):
the very maps and choices of the Python chain, and only where its every step is compiled."""

import numpy as np
import pytest
import trimesh

from uvtool import Mesh
from uvtool.unwrapping import pipeline, unwrap
from uvtool.unwrapping.small_charts import AUTO_METHODS, METHOD_NAMES, SMALL_VERTICES, small_maps

COMMON = (AUTO_METHODS, "slim", 1.05, 1e-12)


def _python(jobs):
    return [pipeline.parametrise_chart(*job) for job in jobs]


def _same(a, b):
    return a[1] == b[1] and ((a[0] is None and b[0] is None) or
                             (a[0] is not None and b[0] is not None and np.array_equal(a[0], b[0])))


@pytest.fixture(scope="module")
def kitbash():
    """Boxes (flat sides), coarse spheres and cylinders (curved: SLIM or LSCM), and a rippled
    strip, apart from each other: hundreds of small charts."""
    rng = np.random.default_rng(7)
    parts = []
    for i in range(12):
        box = trimesh.creation.box(extents=rng.uniform(0.2, 1.0, 3))
        ball = trimesh.creation.icosphere(subdivisions=1, radius=rng.uniform(0.2, 0.5))
        can = trimesh.creation.cylinder(radius=0.2, height=rng.uniform(0.3, 1.0), sections=10)
        for k, part in enumerate((box, ball, can)):
            part.apply_translation([3.0 * i, 3.0 * k, 0.0])
            parts.append(part)
    u, v = np.meshgrid(np.linspace(0, 4, 25), np.linspace(0, 0.5, 4))
    strip = np.column_stack([u.ravel(), v.ravel(), 0.05 * np.sin(3 * u.ravel())]) + [0, -3, 0]
    faces = [[r * 25 + c, r * 25 + c + 1, (r + 1) * 25 + c + 1] for r in range(3) for c in range(24)]
    faces += [[r * 25 + c, (r + 1) * 25 + c + 1, (r + 1) * 25 + c] for r in range(3) for c in range(24)]
    parts.append(trimesh.Trimesh(strip, faces, process=False))
    whole = trimesh.util.concatenate(parts)
    return Mesh(np.asarray(whole.vertices), np.asarray(whole.faces, dtype=np.int64), name="kitbash")


def test_the_same_maps_and_choices_as_the_python_chain(kitbash, monkeypatch):
    calls = []
    original = pipeline.packed_jobs
    monkeypatch.setattr(pipeline, "packed_jobs", lambda jobs: calls.append(jobs) or original(jobs))
    unwrap(kitbash, "auto", measure=False)
    jobs = [job for batch in calls for job in batch]
    assert len(jobs) > 100
    batched = pipeline.parametrise_charts(jobs)
    python = _python(jobs)
    assert all(_same(a, b) for a, b in zip(batched, python, strict=True))
    packed = pipeline.packed_jobs(jobs)
    _, status = small_maps(*packed[:4], packed[5], packed[6], 1e-12, 1.05)
    chosen = {METHOD_NAMES[s] for s in status.tolist() if s}
    assert {"planar", "slim"} <= chosen
    assert np.count_nonzero(status) >= 0.9 * len(jobs)  # the rest: charts the Python chain splits or maps by libigl


def _job(V, F, normal=(0.0, 0.0, 1.0), common=COMMON):
    F = np.asarray(F, dtype=np.int64)
    return (np.asarray(V, dtype=np.float64), F, np.asarray(normal, dtype=np.float64), np.full(len(F), 0.5), None,
            *common)


def _status(jobs, max_stretch=1.05):
    V, F, normals, area, _, p_off, f_off, _ = pipeline.packed_jobs(jobs)
    return small_maps(V, F, normals, area, p_off, f_off, 1e-12, max_stretch)[1].tolist()


SQUARE = ([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])


def test_a_flat_chart_is_its_projection():
    [(UV, method)] = pipeline.parametrise_charts([_job(*SQUARE)])
    assert method == "planar" and _status([_job(*SQUARE)]) == [1]
    assert np.array_equal(UV, _python([_job(*SQUARE)])[0][0])


def test_what_needs_more_than_the_kernels_is_left_to_python():
    tet = ([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])  # no boundary
    fin = ([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -0.5, 0.87], [0.5, -0.5, -0.87]],  # three faces on one edge
           [[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    n = SMALL_VERTICES + 1  # a strip of n vertices: past the dense solves
    strip = ([[i // 2, i % 2, 0.3 * np.sin(i)] for i in range(n)], [[i, i + 1, i + 2] if i % 2 == 0 else
                                                                    [i + 1, i, i + 2] for i in range(n - 2)])
    jobs = [_job(*tet), _job(*fin), _job(*strip)]
    assert _status(jobs) == [0, 0, 0]
    assert all(_same(a, b) for a, b in zip(pipeline.parametrise_charts(jobs), _python(jobs), strict=True))
    assert pipeline.parametrise_charts(jobs)[0] == (None, None)  # the closed one: split by the caller


def test_a_fallback_stretched_past_the_bound_is_left_to_be_split():
    """parametrise_chart splits a chart rather than keep a fallback beyond max_stretch: the
    kernel leaves it undecided, and the Python chain gives no map."""
    common = (AUTO_METHODS, "slim", 0.5, 1e-12)  # below any map's L2: the projection breaks the bound
    job = _job(*SQUARE, common=common)
    assert _status([job], max_stretch=0.5) == [0]
    assert pipeline.parametrise_charts([job]) == _python([job]) == [(None, None)]


def test_other_chains_and_smoothed_starts_take_the_python_way(monkeypatch):
    used = []
    monkeypatch.setattr(pipeline, "small_maps", lambda *a: used.append(1))
    lscm_only = _job(*SQUARE, common=(("lscm", "planar"), "lscm", None, 1e-12))
    smoothed = _job(*SQUARE)[:4] + (np.asarray(SQUARE[0], float) * 1.01,) + COMMON
    pipeline.parametrise_charts([lscm_only])
    pipeline.parametrise_charts([smoothed])
    assert not used
