"""Generated meshes for the benchmarks: shapes no corpus file has (issue 13's hard cases).

* ``torus_knot``: a (2, 3) torus knot tube, 400 x 48 quads (38,400 faces), frame
  carried by parallel transport (no twist along the tube);
* ``strip_5000``: a flat strip of 5000 unit quads (10,000 faces), 5000:1;
* ``tube_1000``: an open tube of radius 0.5 and length 1000, 2000 x 32 quads
  (127,936 faces), 1000:1;
* ``noisy_icosphere``: an icosphere subdivided 6 times (81,920 faces) with 2%
  radial noise (seed 0), as ``bench_scale.py`` makes it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GENERATED", "generated"]


def _tube(curve: np.ndarray, radius: float, sides: int, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    n = len(curve)
    T = np.gradient(curve, axis=0)
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    N = np.zeros_like(T)
    a = np.array([1.0, 0.0, 0.0]) if abs(T[0, 0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    N[0] = np.cross(T[0], a) / np.linalg.norm(np.cross(T[0], a))
    for k in range(1, n):  # parallel transport
        v = N[k - 1] - np.dot(N[k - 1], T[k]) * T[k]
        N[k] = v / np.linalg.norm(v)
    B = np.cross(T, N)
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(ang)[None, :, None] * N[:, None] + np.sin(ang)[None, :, None] * B[:, None]
    V = (curve[:, None] + radius * ring).reshape(-1, 3)
    rows = n if closed else n - 1
    i, j = np.meshgrid(np.arange(rows), np.arange(sides), indexing="ij")
    a0, a1 = i * sides + j, ((i + 1) % n) * sides + j
    a2, a3 = ((i + 1) % n) * sides + (j + 1) % sides, i * sides + (j + 1) % sides
    F = np.concatenate([np.stack([a0, a1, a2], -1).reshape(-1, 3), np.stack([a0, a2, a3], -1).reshape(-1, 3)])
    return V, F


def _torus_knot() -> tuple[np.ndarray, np.ndarray]:
    t = 2 * np.pi * np.arange(400) / 400
    r = np.cos(3 * t) + 2
    return _tube(np.stack([r * np.cos(2 * t), r * np.sin(2 * t), -np.sin(3 * t)], 1), 0.4, 48, closed=True)


def _strip() -> tuple[np.ndarray, np.ndarray]:
    n = 5000
    x = np.arange(n + 1, dtype=float)
    V = np.concatenate([np.stack([x, np.zeros_like(x), np.zeros_like(x)], 1),
                        np.stack([x, np.ones_like(x), np.zeros_like(x)], 1)])
    i = np.arange(n)
    return V, np.concatenate([np.stack([i, i + 1, n + 2 + i], 1), np.stack([i, n + 2 + i, n + 1 + i], 1)])


def _long_tube() -> tuple[np.ndarray, np.ndarray]:
    z = np.linspace(0, 1000, 2000)
    return _tube(np.stack([np.zeros_like(z), np.zeros_like(z), z], 1), 0.5, 32, closed=False)


def _noisy_icosphere() -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=6)
    V = np.asarray(s.vertices)
    return V * (1 + 0.02 * np.random.default_rng(0).standard_normal((len(V), 1))), np.asarray(s.faces)


GENERATED = {"torus_knot": _torus_knot, "strip_5000": _strip, "tube_1000": _long_tube,
             "noisy_icosphere": _noisy_icosphere}


def generated(name: str):
    """The generated mesh ``name`` (a key of :data:`GENERATED`) as a uvtool Mesh."""
    from uvtool import Mesh

    V, F = GENERATED[name]()
    return Mesh(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64), name=name)
