"""The search for the largest texel density at which a packing fits, in rounds of two
trial packings (:func:`largest_fitting`); :func:`uvtool.unwrapping.tetris.tetris_pack`
runs it with its packer as ``fits``."""

from __future__ import annotations

import numpy as np

__all__ = ["largest_fitting", "FILL_POWER"]

FILL_POWER = 1.3  # the search's first guess: a packing's used height ~ scale^1.3 (benchmark meshes: 1.2-1.5)


def largest_fitting(fits, lo: float, hi: float, top: float, iterations: int, tol: float, pool=None, fill=None,
                    model=None):
    """(scale, placement) for the largest scale ``fits`` accepts (``fits(scale)``: the
    placement, or None), searched from the bracket [lo, hi] (widened to [0, lo] or
    [hi, top] when it does not hold) to a relative width ``tol``; None if nothing
    tried fits.

    Each round tries two scales ``a < b``. Without ``fill``, bisection: ``a`` the
    midpoint and ``b`` the midpoint above it (the next one should ``a`` fit). With
    ``fill`` (``fill(placement)``: the fraction of the bin's height a placement
    uses), a guess: ``a`` and ``b = a (1 + 0.9 tol)`` around the scale where the used
    height would reach the bin's (``a`` at least ``tol / 2`` above the largest fitting
    scale), so that if ``a`` fits and ``b`` does not, the search is done. The used height is
    taken to grow as ``model(s)`` (default ``s^``:data:`FILL_POWER`; the packer gives the
    area its charts' padded rectangles take, gaps included) times ``s^e``, ``e`` fitted to
    the two largest fitting scales (0 with one; within [-0.3, 0.7], so the default's power
    stays in [1, 2]). A guess at or past the bracket's top, or the round after a guess that
    did not fit, bisects instead. A packing's height follows its scale smoothly, so this
    mostly ends in two to five rounds where bisection took seven (with the padded area as
    the model, 101 trial packings for 14 layouts that took 147 with ``s^1.3``, and the
    density reached the same on average: the 17,101 charts of a kitbashed mesh 5 rounds ->
    3, 5.1 -> 3.1 s).

    With a thread ``pool`` (``fits`` must release the GIL) ``a`` and ``b`` are tried
    side by side; without, ``b`` only if ``a`` fits. The same result either way."""
    tried: dict = {}

    def ask(scale):
        if scale not in tried:
            tried[scale] = pool.submit(fits, scale) if pool is not None else None
        return scale

    def answer(scale):
        future = tried.get(scale)
        return future.result() if future is not None else fits(scale)

    fitting: list = []  # (scale, fill) of the scales that fit, ascending

    def take(scale, placed):
        if fill is not None:
            fitting.append((scale, max(float(fill(placed)), 1e-12)))
            fitting.sort()
        return scale, placed

    best = None
    ask(lo), ask(hi)
    if (placed := answer(lo)) is not None:
        best = take(lo, placed)
        if (placed := answer(hi)) is not None:
            lo, hi, best = hi, top, take(hi, placed)
    else:
        lo, hi = 0.0, lo
    overshot = False  # the last guess did not fit: bisect once before guessing again
    for _ in range(iterations):
        if best is not None and hi - lo < tol * hi:
            break
        a = b = None
        if fitting and lo > 0 and not overshot:
            a = max(_reaching_the_top(fitting, model or _power, hi) * (1 - 0.45 * tol), lo * (1 + tol / 2))
            b = a * (1 + 0.9 * tol)
            if b >= hi:
                a = None
        guessed = a is not None
        if a is None:
            a = (lo + hi) / 2
            b = (a + hi) / 2
        ask(a), ask(b)
        overshot = False
        if (placed := answer(a)) is None:
            hi, overshot = a, guessed
            continue
        lo, best = a, take(a, placed)
        if (placed := answer(b)) is not None:
            lo, best = b, take(b, placed)
        else:
            hi = b
    return best


def _power(scale: float) -> float:
    """The default model of the used height: ``scale^FILL_POWER``."""
    return scale**FILL_POWER


def _reaching_the_top(fitting: list, model, hi: float) -> float:
    """The scale at which the used height ``f1 model(s) / model(s1) (s / s1)^e`` reaches the
    bin's (1), from the largest fitting scale ``(s1, f1)`` of ``fitting`` (ascending ``(scale,
    fill)``), ``e`` fitted to the two largest; ``hi`` or more if not below ``hi``."""
    s1, f1 = fitting[-1]
    e = 0.0
    if len(fitting) > 1:
        s0, f0 = fitting[-2]
        if s0 > 0 and f1 > f0 and s1 > s0:
            e = min(max((np.log(f1 / f0) - np.log(model(s1) / model(s0))) / np.log(s1 / s0), -0.3), 0.7)
    m1 = model(s1)

    def height(s):
        return f1 * model(s) / m1 * (s / s1) ** e

    if height(hi) < 1.0:
        return hi
    a, b = s1, hi  # height(a) < 1 <= height(b)
    for _ in range(50):
        mid = (a + b) / 2
        a, b = (mid, b) if height(mid) < 1.0 else (a, mid)
    return b
