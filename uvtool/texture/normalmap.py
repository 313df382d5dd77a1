"""Normal maps from bump (height) fields.

A height field ``h`` on the surface displaces it along the normal by
``H * h``; to first order the displaced surface's normal is

    n' = normalize(n - H * grad_s h),

with ``grad_s h`` the surface gradient of ``h`` (its 3D gradient projected
onto the tangent plane). For a solid (3D) height the gradient is exact for
noise and turbulence (:func:`~uvtool.texture.procedural.noise_gradient`)
and taken by central differences for the others; for a height image it is
``h_u grad_s u + h_v grad_s v`` with the per-face gradients of the UV
coordinates.

Tangent space (MikkTSpace's baker convention): at each sample the
interpolated, unnormalised vertex tangent ``T``, normal ``N`` and
``B = w cross(N, T)`` give the coefficients ``x`` of ``n'`` in that basis,
``n' ~ x_0 T + x_1 B + x_2 N``; a viewer that decodes with the same
interpolated vectors gets ``n'`` back exactly. Stored as ``(x / |x| + 1) / 2``
(glTF: +X right, +Y up in the image, +Z out of the surface).
"""

from __future__ import annotations

import numba
import numpy as np

from ..geometry import unit
from ..threads import over_rows
from . import procedural

__all__ = ["FLAT", "bumped_normals", "solid_gradient", "uv_gradients", "to_tangent_space", "tangent_colours",
           "noise_bump_colours", "encode",
           "decode", "renormalise"]

FLAT = (0.5, 0.5, 1.0)  # the encoded unperturbed normal


def encode(n: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) to colours in [0, 1]."""
    return 0.5 * unit(n) + 0.5


def decode(c: np.ndarray) -> np.ndarray:
    """Colours in [0, 1] (..., 3) to unit vectors (zero stays zero)."""
    return unit(2.0 * np.asarray(c, dtype=np.float64) - 1.0)


def renormalise(c: np.ndarray) -> np.ndarray:
    """Colours (..., 3) of averaged or interpolated normals back to encoded unit
    normals, as a new float64 array; a (near) zero or NaN average becomes the flat normal.

    ``(v / |v| + 1) / 2`` for ``v = 2 c - 1`` with ``|v|`` summed ``(x x + y y) + z z``,
    texel by texel in one pass over the rows (numpy's five whole-image temporaries
    took 0.30 s for a 2048^2 level; the same bits)."""
    c = np.asarray(c, dtype=np.float64)
    flat = np.ascontiguousarray(c).reshape(-1, 3)
    out = np.empty_like(flat)
    over_rows(len(flat), lambda lo, hi: _renormalise(flat, out, lo, hi), least=1 << 16)
    return out.reshape(c.shape)


@numba.njit(cache=True, nogil=True)
def _renormalise(c, out, lo, hi):  # pragma: no cover - numba
    for t in range(lo, hi):
        x, y, z = 2.0 * c[t, 0] - 1.0, 2.0 * c[t, 1] - 1.0, 2.0 * c[t, 2] - 1.0
        length = np.sqrt((x * x + y * y) + z * z)
        if length > 1e-12:
            out[t, 0], out[t, 1], out[t, 2] = x / length * 0.5 + 0.5, y / length * 0.5 + 0.5, z / length * 0.5 + 0.5
        else:
            out[t, 0], out[t, 1], out[t, 2] = FLAT[0], FLAT[1], FLAT[2]


def solid_gradient(height, P: np.ndarray, step: float = 1e-4) -> np.ndarray:
    """(n, 3) gradient of a solid height ``height(P) -> (n,)`` by central differences."""
    g = np.empty_like(P)
    for k in range(3):
        d = np.zeros(3)
        d[k] = step
        g[:, k] = (height(P + d) - height(P - d)) / (2 * step)
    return g


def uv_gradients(V: np.ndarray, F: np.ndarray, UV: np.ndarray, FUV: np.ndarray) -> np.ndarray:
    """(m, 2, 3) per-face surface gradients of u and v (zero on faces degenerate
    in 3D or in UV).

    With edges ``E = [P1 - P0, P2 - P0]`` (3 x 2) and UV edges ``D`` (2 x 2,
    columns du, dv), the gradient ``g`` of a linear function in the face plane
    with ``E^T g = d`` is ``g = E (E^T E)^-1 d``.
    """
    P, W = V[F], UV[FUV]
    E = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)  # (m, 3, 2)
    D = np.stack([W[:, 1] - W[:, 0], W[:, 2] - W[:, 0]], axis=1)  # (m, 2, 2): rows edges, cols (u, v)
    G = np.einsum("mki,mkj->mij", E, E)
    det = G[:, 0, 0] * G[:, 1, 1] - G[:, 0, 1] * G[:, 1, 0]
    ok = np.abs(det) > 1e-300
    inv = np.zeros_like(G)
    inv[ok, 0, 0], inv[ok, 1, 1] = G[ok, 1, 1] / det[ok], G[ok, 0, 0] / det[ok]
    inv[ok, 0, 1], inv[ok, 1, 0] = -G[ok, 0, 1] / det[ok], -G[ok, 1, 0] / det[ok]
    grad = np.einsum("mki,mij,mjc->mck", E, inv, D)  # (m, 2, 3)
    uv_ok = np.abs(D[:, 0, 0] * D[:, 1, 1] - D[:, 0, 1] * D[:, 1, 0]) > 0
    grad[~(ok & uv_ok)] = 0.0
    return grad


def bumped_normals(N: np.ndarray, grad: np.ndarray, height: float) -> np.ndarray:
    """(n, 3) unit ``normalize(n - height * grad_s)`` for interpolated normals ``N``
    (n, 3) and 3D height gradients ``grad`` (n, 3), projected on the tangent plane."""
    out = np.empty((len(N), 3))
    N, grad = np.ascontiguousarray(N, dtype=np.float64), np.ascontiguousarray(grad, dtype=np.float64)
    over_rows(len(N), lambda lo, hi: _bumped(N, grad, float(height), out, lo, hi))
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _unit(x, y, z):  # pragma: no cover - numba
    """As :func:`uvtool.geometry.unit`, summed in its order: the same bits."""
    r = np.sqrt((x * x + y * y) + z * z)
    if r > 1e-300:
        return x / r, y / r, z / r
    return 0.0, 0.0, 0.0


@numba.njit(cache=True, nogil=True, inline="always")
def _bump(nx, ny, nz, g0, g1, g2, height):  # pragma: no cover - numba
    """One sample of :func:`bumped_normals`."""
    x, y, z = _unit(nx, ny, nz)
    d = (g0 * x + g1 * y) + g2 * z
    return _unit(x - height * (g0 - d * x), y - height * (g1 - d * y), z - height * (g2 - d * z))


@numba.njit(cache=True, nogil=True)
def _bumped(N, grad, height, out, lo, hi):  # pragma: no cover - numba
    """:func:`bumped_normals` of samples ``lo..hi``, one at a time (numpy's five (n, 3) passes
    took 0.5 s per 2M samples)."""
    for k in range(lo, hi):
        out[k, 0], out[k, 1], out[k, 2] = _bump(N[k, 0], N[k, 1], N[k, 2], grad[k, 0], grad[k, 1], grad[k, 2], height)


def to_tangent_space(n: np.ndarray, T: np.ndarray, w: np.ndarray, N: np.ndarray) -> np.ndarray:
    """(k, 3) unit coefficients of ``n`` (k, 3) in the basis ``T, w cross(N, T), N``
    of interpolated tangents ``T`` (k, 3), signs ``w`` (k,) and normals ``N`` (k, 3).
    A singular basis (zero tangent) gives the flat normal (0, 0, 1).

    By Cramer's rule, one sample at a time (numpy's batched 3x3 solves took
    2 s of a 2048^2 normal-map bake): with ``d = T . (B x N)``, the
    coefficients are ``(n . (B x N), n . (N x T), n . (T x B)) / d``.
    """
    out = np.empty((len(n), 3))
    args = [np.ascontiguousarray(a, dtype=np.float64) for a in (n, T, w, N)]
    over_rows(len(n), lambda lo, hi: _tangent_space(*args, out, lo, hi))
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _in_basis(p0, p1, p2, t0, t1, t2, w, m0, m1, m2):  # pragma: no cover - numba
    """One sample of :func:`to_tangent_space`."""
    b0, b1, b2 = w * (m1 * t2 - m2 * t1), w * (m2 * t0 - m0 * t2), w * (m0 * t1 - m1 * t0)
    c0, c1, c2 = b1 * m2 - b2 * m1, b2 * m0 - b0 * m2, b0 * m1 - b1 * m0  # B x N
    det = t0 * c0 + t1 * c1 + t2 * c2
    tn = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    if not abs(det) > 1e-12 * tn * (m0 * m0 + m1 * m1 + m2 * m2):
        return 0.0, 0.0, 1.0
    x = (p0 * c0 + p1 * c1 + p2 * c2) / det
    y = (p0 * (m1 * t2 - m2 * t1) + p1 * (m2 * t0 - m0 * t2) + p2 * (m0 * t1 - m1 * t0)) / det  # n . (N x T)
    z = (p0 * (t1 * b2 - t2 * b1) + p1 * (t2 * b0 - t0 * b2) + p2 * (t0 * b1 - t1 * b0)) / det  # n . (T x B)
    r = np.sqrt(x * x + y * y + z * z)
    if r > 1e-300:  # as geometry.unit: a zero vector stays zero
        return x / r, y / r, z / r
    return x, y, z


@numba.njit(cache=True, nogil=True)
def _tangent_space(n, T, w, N, out, lo, hi):  # pragma: no cover - numba
    for k in range(lo, hi):
        out[k, 0], out[k, 1], out[k, 2] = _in_basis(n[k, 0], n[k, 1], n[k, 2], T[k, 0], T[k, 1], T[k, 2], w[k],
                                                    N[k, 0], N[k, 1], N[k, 2])


def tangent_colours(S, N: np.ndarray, FN: np.ndarray, T: np.ndarray, FT: np.ndarray, grad: np.ndarray,
                    height: float) -> np.ndarray:
    """Encoded tangent-space normals (k, 3) of the bump ``grad`` (k, 3) at the covered
    samples of ``S`` (:class:`~uvtool.texture.raster.Samples`): ``encode(to_tangent_space(
    bumped_normals(N_i, grad, height), T_i, w, N_i))`` with ``N_i``, ``T_i`` the
    interpolated normals and tangents, in one pass (equal to rounding; six passes over
    the samples took 2.5 s of a 2048^2 four-sample bake at 1.3M faces).

    Parameters
    ----------
    N, FN : (p, 3) float64 unit normals and (m, 3) int64 corner indices
    T, FT : (t, 4) float64 tangents with sign ``w`` and (m, 3) int64 corner indices
    """
    face, idx = S.face.ravel(), S.covered
    out = np.empty((len(idx), 3))
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    args = (idx, face, S.bary.reshape(-1, 3), f64(N), i64(FN), f64(T), i64(FT), f64(grad), float(height), out)
    over_rows(len(idx), lambda lo, hi: _tangent_colours(*args, lo, hi))
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _tangent_colour(f, b0, b1, b2, N, FN, T, FT, g0, g1, g2, height):  # pragma: no cover - numba
    """One sample of :func:`tangent_colours`: face ``f``, barycentrics ``b``, bump gradient ``g``.

    Only the direction of the coefficients is stored, so the bumped normal is not
    normalised and Cramer's rule keeps only the sign of its determinant: two square
    roots and one division, not five and thirteen (0.114 -> 0.065 s per 2M samples),
    equal to the composition to rounding (tests: 1e-15)."""
    a, b, c = FN[f, 0], FN[f, 1], FN[f, 2]  # interpolated as raster.Samples.interpolate does
    m0 = b0 * N[a, 0] + b1 * N[b, 0] + b2 * N[c, 0]
    m1 = b0 * N[a, 1] + b1 * N[b, 1] + b2 * N[c, 1]
    m2 = b0 * N[a, 2] + b1 * N[b, 2] + b2 * N[c, 2]
    a, b, c = FT[f, 0], FT[f, 1], FT[f, 2]
    t0 = b0 * T[a, 0] + b1 * T[b, 0] + b2 * T[c, 0]
    t1 = b0 * T[a, 1] + b1 * T[b, 1] + b2 * T[c, 1]
    t2 = b0 * T[a, 2] + b1 * T[b, 2] + b2 * T[c, 2]
    x, y, z = _unit(m0, m1, m2)
    d = (g0 * x + g1 * y) + g2 * z
    p0, p1, p2 = x - height * (g0 - d * x), y - height * (g1 - d * y), z - height * (g2 - d * z)  # bumped, unnormalised
    n0, n1, n2 = m1 * t2 - m2 * t1, m2 * t0 - m0 * t2, m0 * t1 - m1 * t0  # N x T
    w = T[a, 3]
    e0, e1, e2 = w * n0, w * n1, w * n2  # the bitangent B = w N x T
    c0, c1, c2 = e1 * m2 - e2 * m1, e2 * m0 - e0 * m2, e0 * m1 - e1 * m0  # B x N
    det = t0 * c0 + t1 * c1 + t2 * c2
    mm = m0 * m0 + m1 * m1 + m2 * m2
    if not det * det > 1e-24 * (t0 * t0 + t1 * t1 + t2 * t2) * mm * mm:  # _in_basis's test, squared
        return FLAT[0], FLAT[1], FLAT[2]
    q0 = p0 * c0 + p1 * c1 + p2 * c2
    q1 = p0 * n0 + p1 * n1 + p2 * n2
    q2 = p0 * (t1 * e2 - t2 * e1) + p1 * (t2 * e0 - t0 * e2) + p2 * (t0 * e1 - t1 * e0)  # T x B
    r = np.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    if not r > 1e-300:  # as geometry.unit: a zero vector stays zero
        return 0.5, 0.5, 0.5
    k = 0.5 / r if det > 0 else -0.5 / r
    return k * q0 + 0.5, k * q1 + 0.5, k * q2 + 0.5  # encode


@numba.njit(cache=True, nogil=True)
def _tangent_colours(idx, face, bary, N, FN, T, FT, grad, height, out, lo, hi):  # pragma: no cover - numba
    for n in range(lo, hi):
        k = idx[n]
        out[n, 0], out[n, 1], out[n, 2] = _tangent_colour(face[k], bary[k, 0], bary[k, 1], bary[k, 2], N, FN, T, FT,
                                                          grad[n, 0], grad[n, 1], grad[n, 2], height)


def noise_bump_colours(S, Vn: np.ndarray, F: np.ndarray, frequency: float, octaves: int | None, seed: int,
                       N: np.ndarray, FN: np.ndarray, T: np.ndarray, FT: np.ndarray, height: float) -> np.ndarray:
    """:func:`tangent_colours` of a noise (``octaves`` None: height ``0.5 + 0.5 noise(f p)``)
    or turbulence (``clip(turbulence(f p, octaves), 0, 1)``) bump at the covered
    samples of ``S``, the points ``p`` interpolated from ``Vn[F]``: one pass from
    barycentrics to colours, the same bits as interpolating, taking
    :func:`~uvtool.texture.procedural.noise_gradient` or
    :func:`~uvtool.texture.procedural.turbulence_gradient` and then
    :func:`tangent_colours` (which wrote and read five (k, 3) arrays)."""
    face, idx = S.face.ravel(), S.covered
    out = np.empty((len(idx), 3))
    f64 = lambda a: np.ascontiguousarray(a, dtype=np.float64)  # noqa: E731
    i64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    perm = procedural.permutation(seed)
    args = (idx, face, S.bary.reshape(-1, 3), f64(Vn), i64(F), float(frequency), -1 if octaves is None else int(octaves),
            perm, procedural.gradient_table(perm), f64(N), i64(FN), f64(T), i64(FT), float(height), out)
    over_rows(len(idx), lambda lo, hi: _noise_bump_colours(*args, lo, hi))
    return out


@numba.njit(cache=True, nogil=True)
def _noise_bump_colours(idx, face, bary, Vn, F, freq, octaves, perm, grad12, N, FN, T, FT, height,
                        out, lo, hi):  # pragma: no cover - numba
    half = 0.5 * freq
    for n in range(lo, hi):
        k = idx[n]
        f = face[k]
        b0, b1, b2 = bary[k, 0], bary[k, 1], bary[k, 2]
        a, b, c = F[f, 0], F[f, 1], F[f, 2]
        x = (b0 * Vn[a, 0] + b1 * Vn[b, 0] + b2 * Vn[c, 0]) * freq
        y = (b0 * Vn[a, 1] + b1 * Vn[b, 1] + b2 * Vn[c, 1]) * freq
        z = (b0 * Vn[a, 2] + b1 * Vn[b, 2] + b2 * Vn[c, 2]) * freq
        if octaves < 0:  # noise: d(0.5 + 0.5 noise(f p)) / dp
            _, g0, g1, g2 = procedural.noise_at(x, y, z, perm, grad12, True, True)
            g0, g1, g2 = half * g0, half * g1, half * g2
        else:  # sum of sign(noise) grad noise over octaves, as turbulence_gradient; flat where the height clips
            t, g0, g1, g2 = 0.0, 0.0, 0.0, 0.0
            for o in range(octaves):
                scale = 2.0 ** o
                v, h0, h1, h2 = procedural.noise_at(x * scale, y * scale, z * scale, perm, grad12, True, True)
                t += abs(v) / scale
                sign = np.sign(v)
                g0, g1, g2 = g0 + sign * h0, g1 + sign * h1, g2 + sign * h2
            if t > 0 and t < 1:
                g0, g1, g2 = freq * g0, freq * g1, freq * g2
            else:
                g0, g1, g2 = 0.0, 0.0, 0.0
        out[n, 0], out[n, 1], out[n, 2] = _tangent_colour(f, b0, b1, b2, N, FN, T, FT, g0, g1, g2, height)
