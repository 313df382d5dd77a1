"""Procedural solid textures, evaluated at surface points (continuous across seams).

All take points ``P`` (n, 3) float64 and return colours (n, 3) float64 in
[0, 1] (sRGB-encoded display values), except :func:`noise` and
:func:`turbulence`, which return scalars.

* ``noise``: Perlin's improved gradient noise (2002): a seeded permutation of
  0..255, 12 gradients (the cube's edge midpoints), quintic fade
  ``6t^5 - 15t^4 + 10t^3`` (or Hermite ``3t^2 - 2t^3``); 0 at lattice points.
* ``turbulence``: ``sum_k |noise(2^k p)| / 2^k`` over ``octaves``.
  :func:`noise_gradient` and :func:`turbulence_gradient` also give their
  exact gradients (what a bump map's normals need), in one pass.
* ``stripes``: colour c1 where ``sin(2 pi f (p . d)) >= cos(pi w)``, which is a
  fraction ``w`` of every period, c0 elsewhere, with a smooth step of ``t``.
* ``marble``: stripes whose phase is shifted by ``amount * turbulence``.
* ``checker``: 3D checker of cell size ``1 / frequency``; ``uvgrid`` is drawn
  in UV space instead (see :func:`uvgrid`).
"""

from __future__ import annotations

import numba
import numpy as np

from ..threads import over_rows

__all__ = ["permutation", "noise", "noise_gradient", "turbulence", "turbulence_gradient", "stripes", "marble",
           "checker", "uvgrid"]

# The 12 gradient directions of improved noise (cube edge midpoints).
_GRAD = np.array([[1, 1, 0], [-1, 1, 0], [1, -1, 0], [-1, -1, 0], [1, 0, 1], [-1, 0, 1], [1, 0, -1], [-1, 0, -1],
                  [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1]], dtype=np.float64)


def permutation(seed: int = 0) -> np.ndarray:
    """The permutation table: a seeded shuffle of 0..255, repeated to 512 entries."""
    p = np.random.default_rng(seed).permutation(256)
    return np.concatenate([p, p]).astype(np.int64)


def gradient_table(perm: np.ndarray) -> np.ndarray:
    """(512, 3): the gradient direction a final corner hash ``h`` picks, ``_GRAD[perm[h] % 12]``."""
    return _GRAD[perm % 12]


@numba.njit(cache=True, nogil=True, inline="always")
def noise_at(x, y, z, perm, grad12, quintic, with_grad):  # pragma: no cover - numba
    """Noise at one point and (``with_grad``) its exact gradient, from the same
    eight corners: ``(value, gx, gy, gz)`` (the gradient 0 without ``with_grad``).

    The corners' hashes share their first lookups as in Perlin's reference code
    (14 table reads, not 24); ``grad12`` is :func:`gradient_table`. The eight corners
    are written out (:func:`_corner`, corner ``ox + 2 oy + 4 oz`` in order), not looped
    over with their offsets as bits: 60 -> 39 ns a point with the gradient, the same bits."""
    X, Y, Z = np.floor(x), np.floor(y), np.floor(z)
    fx, fy, fz = x - X, y - Y, z - Z
    ix, iy, iz = int(X) & 255, int(Y) & 255, int(Z) & 255
    if quintic:
        u = fx * fx * fx * (fx * (fx * 6 - 15) + 10)
        v = fy * fy * fy * (fy * (fy * 6 - 15) + 10)
        w = fz * fz * fz * (fz * (fz * 6 - 15) + 10)
        du, dv, dw = 30 * fx * fx * (fx - 1) ** 2, 30 * fy * fy * (fy - 1) ** 2, 30 * fz * fz * (fz - 1) ** 2
    else:
        u, v, w = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy), fz * fz * (3 - 2 * fz)
        du, dv, dw = 6 * fx * (1 - fx), 6 * fy * (1 - fy), 6 * fz * (1 - fz)
    a, b = perm[ix] + iy, perm[ix + 1] + iy  # corner hash: perm[perm[perm[ix + ox] + iy + oy] + iz + oz]
    h0, h1, h2, h3 = perm[a] + iz, perm[b] + iz, perm[a + 1] + iz, perm[b + 1] + iz  # by ox + 2 oy
    u0, v0, w0, gx, gy = 1 - u, 1 - v, 1 - w, fx - 1, fy - 1
    acc = (0.0, 0.0, 0.0, 0.0)
    acc = _corner(acc, h0, grad12, fx, fy, fz, u0, v0, w0, -du, -dv, -dw, with_grad)
    acc = _corner(acc, h1, grad12, gx, fy, fz, u, v0, w0, du, -dv, -dw, with_grad)
    acc = _corner(acc, h2, grad12, fx, gy, fz, u0, v, w0, -du, dv, -dw, with_grad)
    acc = _corner(acc, h3, grad12, gx, gy, fz, u, v, w0, du, dv, -dw, with_grad)
    gz = fz - 1
    acc = _corner(acc, h0 + 1, grad12, fx, fy, gz, u0, v0, w, -du, -dv, dw, with_grad)
    acc = _corner(acc, h1 + 1, grad12, gx, fy, gz, u, v0, w, du, -dv, dw, with_grad)
    acc = _corner(acc, h2 + 1, grad12, fx, gy, gz, u0, v, w, -du, dv, dw, with_grad)
    return _corner(acc, h3 + 1, grad12, gx, gy, gz, u, v, w, du, dv, dw, with_grad)


@numba.njit(cache=True, nogil=True, inline="always")
def _corner(acc, h, grad12, px, py, pz, wx, wy, wz, sx, sy, sz, with_grad):  # pragma: no cover - numba
    """``acc`` (value, gx, gy, gz) plus one corner's term: its fade weights ``w`` times the ramp
    ``g . p`` (``p`` the point from the corner, ``g`` the gradient hash ``h`` picks) and, with
    ``with_grad``, its derivative: the fades' slopes ``s`` (signed) times the ramp, plus the
    weight times ``g``."""
    g0, g1, g2 = grad12[h, 0], grad12[h, 1], grad12[h, 2]
    ramp = g0 * px + g1 * py + g2 * pz
    weight = wx * wy * wz
    total, gx, gy, gz = acc
    total += weight * ramp
    if with_grad:
        gx += sx * wy * wz * ramp + weight * g0
        gy += wx * sy * wz * ramp + weight * g1
        gz += wx * wy * sz * ramp + weight * g2
    return total, gx, gy, gz


@numba.njit(cache=True, nogil=True)
def _noise(P, perm, grad12, quintic, out, grad, lo, hi):  # pragma: no cover - numba
    """:func:`noise_at` of points ``lo..hi`` into ``out`` (n,), and with ``grad`` (n, 3)
    (not (0, 3)) its gradient."""
    with_grad = grad.shape[0] > 0
    for n in range(lo, hi):
        total, gx, gy, gz = noise_at(P[n, 0], P[n, 1], P[n, 2], perm, grad12, quintic, with_grad)
        out[n] = total
        if with_grad:
            grad[n, 0], grad[n, 1], grad[n, 2] = gx, gy, gz


def _fade(fade: str) -> bool:
    if fade not in ("quintic", "hermite"):
        raise ValueError("fade must be 'quintic' or 'hermite'")
    return fade == "quintic"


def noise(P: np.ndarray, seed: int = 0, fade: str = "quintic") -> np.ndarray:
    """(n,) Perlin noise in [-1, 1] at points (n, 3); 0 at every lattice point."""
    quintic = _fade(fade)
    P = np.ascontiguousarray(P, dtype=np.float64)
    out = np.empty(len(P))
    perm, none = permutation(seed), np.empty((0, 3))
    table = gradient_table(perm)
    over_rows(len(P), lambda lo, hi: _noise(P, perm, table, quintic, out, none, lo, hi))
    return out


def noise_gradient(P: np.ndarray, seed: int = 0, fade: str = "quintic") -> tuple[np.ndarray, np.ndarray]:
    """:func:`noise` (n,) at points (n, 3) and its exact gradient (n, 3), in one pass."""
    quintic = _fade(fade)
    P = np.ascontiguousarray(P, dtype=np.float64)
    out, grad = np.empty(len(P)), np.empty((len(P), 3))
    perm = permutation(seed)
    table = gradient_table(perm)
    over_rows(len(P), lambda lo, hi: _noise(P, perm, table, quintic, out, grad, lo, hi))
    return out, grad


def turbulence(P: np.ndarray, octaves: int = 4, seed: int = 0) -> np.ndarray:
    """(n,) sum over octaves of |noise(2^k p)| / 2^k."""
    total = np.zeros(len(P))
    for k in range(octaves):
        total += np.abs(noise(P * 2.0**k, seed)) / 2.0**k
    return total


def turbulence_gradient(P: np.ndarray, octaves: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`turbulence` (n,) and its gradient (n, 3): the sum over octaves of
    sign(noise(2^k p)) grad noise(2^k p) (the 2^k of the chain rule cancels the
    1/2^k weight; |x| has no slope at 0, taken as 0 there)."""
    total, grad = np.zeros(len(P)), np.zeros((len(P), 3))
    for k in range(octaves):
        n, g = noise_gradient(P * 2.0**k, seed)
        total += np.abs(n) / 2.0**k
        grad += np.sign(n)[:, None] * g
    return total, grad


def _mix(c0, c1, t):
    return np.asarray(c0, dtype=np.float64)[None] * (1 - t[:, None]) + np.asarray(c1, dtype=np.float64)[None] * t[:, None]


def _band(phase, width, smooth):
    """1 on a fraction ``width`` of each period of the phase, 0 elsewhere; ``smooth``
    widens the edges into a smooth step (in units of the sine's amplitude).

    ``sin(2 pi phase) >= cos(pi width)`` holds on exactly a fraction ``width``
    of every period.
    """
    s = np.sin(2 * np.pi * phase)
    threshold = np.cos(np.pi * width)
    if smooth <= 0:
        return (s >= threshold).astype(np.float64)
    x = np.clip((s - threshold) / smooth + 0.5, 0, 1)
    return x * x * (3 - 2 * x)


def stripes(P, direction=(1.0, 0.0, 0.0), frequency=4.0, width=0.5, smooth=0.1, c0=(0.1, 0.1, 0.1), c1=(0.9, 0.9, 0.9)):
    """(n, 3) stripes along ``direction`` (``frequency`` per unit length)."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    return _mix(c0, c1, _band(frequency * (P @ d), width, smooth))


def marble(P, direction=(1.0, 0.0, 0.0), frequency=3.0, amount=2.0, octaves=4, seed=0,
           c0=(0.25, 0.22, 0.2), c1=(0.95, 0.94, 0.92)):
    """(n, 3) stripes distorted by turbulence: ``phase = f (p . d) + amount * turbulence(p)``."""
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    phase = frequency * (P @ d) + amount * turbulence(P * frequency, octaves, seed)
    return _mix(c0, c1, _band(phase, 0.5, 0.6))


def checker(P, frequency=4.0, c0=(0.1, 0.1, 0.1), c1=(0.9, 0.9, 0.9)):
    """(n, 3) 3D checker: cells of size 1/frequency, colour by the parity of the cell index sum."""
    parity = np.floor(P * frequency).astype(np.int64).sum(axis=1) & 1
    return _mix(c0, c1, parity.astype(np.float64))


def uvgrid(UV, cells=8):
    """(n, 3) a UV debug grid: ``cells`` x ``cells`` squares with hue by u, value by v,
    dark lines at cell borders, and the (0, 0) corner cell red so orientation shows."""
    UV = np.asarray(UV, dtype=np.float64)
    g = UV * cells
    cu, cv = np.floor(g[:, 0]), np.floor(g[:, 1])
    fu, fv = g[:, 0] - cu, g[:, 1] - cv
    base = np.column_stack([0.3 + 0.6 * (cu % cells) / cells, 0.3 + 0.6 * (cv % cells) / cells,
                            np.where((cu + cv) % 2 == 0, 0.85, 0.55)])
    line = (np.minimum(fu, 1 - fu) < 0.04) | (np.minimum(fv, 1 - fv) < 0.04)
    out = np.where(line[:, None], 0.05, base)
    origin = (cu == 0) & (cv == 0) & ~line
    out[origin] = (0.9, 0.1, 0.1)
    return out
