"""The packer's search for the largest density that fits (uvtool.unwrapping.density_search.largest_fitting):
bisection to a known threshold, and trying the next scale ahead on a second thread changes nothing."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from uvtool.unwrapping.density_search import largest_fitting

THRESHOLD = 0.6123


def fits(scale):
    return np.array([scale]) if scale <= THRESHOLD else None


@pytest.mark.parametrize("lo,hi", [(0.5, 0.9), (0.7, 0.9), (0.1, 0.3)])  # bracket holding, too high, too low
def test_the_search_ends_just_below_the_threshold(lo, hi):
    scale, placed = largest_fitting(fits, lo, hi, 1.0, 14, 5e-3)
    assert scale <= THRESHOLD and placed[0] == scale
    assert THRESHOLD - scale < 5e-3 * 1.0 or scale == hi  # within the tolerance of the bracket's top


@pytest.mark.parametrize("lo,hi", [(0.5, 0.9), (0.7, 0.9), (0.1, 0.3), (0.55, 0.92)])
def test_trying_ahead_on_a_thread_gives_the_same_result(lo, hi):
    alone = largest_fitting(fits, lo, hi, 1.0, 14, 5e-3)
    with ThreadPoolExecutor(2) as pool:
        ahead = largest_fitting(fits, lo, hi, 1.0, 14, 5e-3, pool)
    assert alone[0] == ahead[0] and np.array_equal(alone[1], ahead[1])


def test_nothing_fits():
    assert largest_fitting(lambda s: None, 0.5, 0.9, 1.0, 14, 5e-3) is None


def test_giving_up_when_the_free_area_runs_short_gives_the_same_answer():
    """_pack's area bound (the charts left need more texels than the bin has free) only
    ends failing packs early: at every scale, the same answer and placement as without it."""
    from uvtool.unwrapping import tetris

    rng = np.random.default_rng(4)
    shapes = []
    for _ in range(400):  # small triangles and quads, some long
        w, h = rng.uniform(0.2, 1.0), rng.uniform(0.05, 1.0)
        P = np.array([[0, 0], [w, 0], [w, h], [0, h]], dtype=float)
        shapes.append((P, np.array([[0, 1, 2], [0, 2, 3]]) if rng.random() < 0.7 else np.array([[0, 1, 2]])))
    P_all = np.vstack([P for P, _ in shapes])
    F_all = np.vstack([F for _, F in shapes]).astype(np.int64)
    p_off = np.concatenate([[0], np.cumsum([len(P) for P, _ in shapes])]).astype(np.int64)
    f_off = np.concatenate([[0], np.cumsum([len(F) for _, F in shapes])]).astype(np.int64)
    sizes = np.array([P.max(axis=0) for P, _ in shapes])
    order = np.argsort(-sizes.sum(axis=1), kind="stable").astype(np.int64)
    answers = []
    for scale in np.linspace(3, 9, 13):
        runs = []
        for bound in (False, True):
            out = np.zeros((len(shapes), 4), dtype=np.int64)
            ok = tetris._pack(P_all, F_all, p_off, f_off, sizes, order, scale, 1, 126, 126, tetris.HOLES, 4, 1, 1,
                              bound, out) >= 0
            runs.append((ok, out))
        assert runs[0][0] == runs[1][0]
        if runs[0][0]:
            np.testing.assert_array_equal(runs[0][1], runs[1][1])
        answers.append(runs[0][0])
    assert answers[0] and not answers[-1]  # the scales span fitting and not fitting


def _filling(power, threshold=THRESHOLD, calls=None):
    """fits() whose placements fill (scale / t)^power of the height below the threshold t."""
    def f(scale):
        if calls is not None:
            calls.append(scale)
        return (np.array([scale]), (scale / threshold) ** power) if scale <= threshold else None
    return f


@pytest.mark.parametrize("power", [1.0, 1.3, 2.0, 0.3, 5.0])  # smooth fills, and misleading ones
@pytest.mark.parametrize("lo,hi", [(0.5, 0.9), (0.7, 0.9), (0.1, 0.3), (0.2, 0.95)])
def test_the_fill_guided_search_ends_just_below_the_threshold(power, lo, hi):
    calls = []
    scale, (placed, _) = largest_fitting(_filling(power, calls=calls), lo, hi, 1.0, 14, 5e-3,
                                          fill=lambda p: p[1])
    assert scale <= THRESHOLD and placed[0] == scale
    assert THRESHOLD - scale < 5e-3 * 1.0 or scale == hi
    with ThreadPoolExecutor(2) as pool:
        ahead = largest_fitting(_filling(power), lo, hi, 1.0, 14, 5e-3, pool, fill=lambda p: p[1])
    assert ahead[0] == scale
    if power == 1.3 and lo < THRESHOLD < hi:  # a fill that follows the guess's model: two rounds after the bracket
        assert len(calls) <= 2 + 4


def test_the_fill_guided_search_takes_fewer_rounds_than_bisection():
    plain, guided = [], []
    largest_fitting(lambda s: _filling(1.5, calls=plain)(s), 0.55, 0.92, 1.0, 14, 5e-3)
    largest_fitting(_filling(1.5, calls=guided), 0.55, 0.92, 1.0, 14, 5e-3, fill=lambda p: p[1])
    assert len(guided) <= len(plain) - 3


def test_a_model_of_the_padded_area_guesses_where_a_power_of_the_scale_misses():
    """Charts of ~10 texels with 2-texel gaps: the used height grows as (s w + 4)^2, nearly
    flat near the top, far from s^1.3. Given that model, the guess lands at once."""
    def area(s):
        return (10 * s + 4.0) ** 2

    def filling(calls):
        def f(scale):
            calls.append(scale)
            return (np.array([scale]), area(scale) / area(THRESHOLD)) if scale <= THRESHOLD else None
        return f

    plain, modelled = [], []
    guess = largest_fitting(filling(plain), 0.55, 0.92, 1.0, 14, 5e-3, fill=lambda p: p[1])
    with_model = largest_fitting(filling(modelled), 0.55, 0.92, 1.0, 14, 5e-3, fill=lambda p: p[1], model=area)
    assert THRESHOLD - with_model[0] < 5e-3 and THRESHOLD - guess[0] < 5e-3
    assert len(modelled) == 2 + 2  # the bracket, then one guess pair around the threshold
    assert len(plain) > len(modelled)


def test_few_charts_also_try_the_scales_just_past_the_searchs_answer(monkeypatch):
    """Whether a packing fits is not monotone in the scale (10 charts of a rough sphere: 0.8158
    of the bound fails, 0.8163 fits): with few charts (cheap trials) the four scales 0.25-1%
    above the search's answer are tried too and the largest that fits is kept."""
    from uvtool.unwrapping import tetris
    from uvtool.unwrapping.bin_columns import HOLES
    from uvtool.unwrapping.pack import _shapes

    rng = np.random.default_rng(0)  # 12 rectangles where a scale past the search's answer fits
    charts = []
    for _ in range(12):
        w, h = rng.uniform(0.3, 1.0, 2)
        charts.append((np.array([[0, 0], [w, 0], [w, h], [0, h]]), np.array([[0, 1, 2], [0, 2, 3]]), float(w * h)))
    P, F, p_off, f_off, sizes = _shapes(charts, True, True)
    found = []
    real = tetris.largest_fitting

    def spy(*args, **kwargs):
        best = real(*args, **kwargs)
        found.append(best[0])
        return best

    monkeypatch.setattr(tetris, "largest_fitting", spy)
    _, scale = tetris.tetris_pack(P, F, p_off, f_off, sizes, 64, 2, scale_hi=64 / np.sqrt(sum(c[2] for c in charts)))
    order = np.argsort(-sizes.sum(axis=1), kind="stable").astype(np.int64)
    p = tetris.inset(2)

    def fits(s):
        return tetris._pack(P, F, p_off, f_off, sizes, order, s, p, 64 - 2 * p, 64 - 2 * p, HOLES, tetris.STRIDE_DIV,
                            tetris.REFINE, 1, False, np.zeros((len(charts), 4), np.int64)) >= 0

    beyond = [s for s in found[0] * (1 + tetris.TOL / 2 * np.arange(1, tetris.BEYOND + 1)) if fits(s)]
    assert beyond and scale == max(beyond) > found[0]
