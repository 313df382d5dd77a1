"""Wavefront MTL: the ``Kd``, ``d`` and ``map_Kd`` of every ``newmtl`` an OBJ's
``mtllib`` lines name (texture options before the file name are skipped)."""

from __future__ import annotations

import os
import warnings

from ..errors import MeshReadError, UVToolWarning
from ..files import read_bytes, resolve_reference
from ..mesh import Material
from .images import read_image

__all__ = ["parse_mtl", "read_mtllibs"]


def read_mtllibs(libs: list[str], base_dir: str | None, name: str, allow_dirs=()) -> dict[str, Material]:
    """Materials of every ``mtllib`` that can be read; a missing library is a warning, one
    outside the asset's folder an error (:func:`uvtool.files.resolve_reference`)."""
    out: dict[str, Material] = {}
    if base_dir is None:
        warnings.warn(f"{name}: materials are not read from standard input", UVToolWarning, stacklevel=3)
        return out
    for lib in libs:
        path = resolve_reference(base_dir, lib, "material library", name, allow_dirs)
        if not os.path.exists(path):
            warnings.warn(f"{name}: material library {lib} not found; materials skipped", UVToolWarning, stacklevel=3)
            continue
        text = read_bytes(path, "material library").decode("utf-8", errors="replace")
        out.update(parse_mtl(text, os.path.dirname(path), path, allow_dirs))
    return out


_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
                "-mm": 2, "-o": 3, "-s": 3, "-t": 3, "-texres": 1, "-type": 1}


def parse_mtl(text: str, base_dir: str, where: str, allow_dirs=()) -> dict[str, Material]:
    mats: dict[str, dict] = {}
    cur = None
    for line in text.splitlines():
        head, _, rest = line.strip().partition(" ")
        rest = rest.strip()
        if head == "newmtl":
            cur = mats.setdefault(rest, {"name": rest, "kd": (1.0, 1.0, 1.0), "d": 1.0, "map": None})
        elif cur is None:
            continue
        elif head == "Kd":
            try:
                kd = [float(t) for t in rest.split()[:3]]
                cur["kd"] = tuple(kd + kd[-1:] * (3 - len(kd)))
            except (ValueError, IndexError):
                pass
        elif head == "d":
            try:
                cur["d"] = float(rest.split()[0])
            except (ValueError, IndexError):
                pass
        elif head == "map_Kd":
            cur["map"] = _strip_map_options(rest)
    out = {}
    for key, m in mats.items():
        texture = None
        if m["map"]:
            path = resolve_reference(base_dir, m["map"].replace("\\", "/"), "texture", where, allow_dirs)
            try:
                texture = read_image(path)
            except MeshReadError as exc:
                warnings.warn(f"{where}: {exc}; material {key} left untextured", UVToolWarning, stacklevel=4)
        # A texture replaces Kd (as Blender's importer does): exporters write Kd 0.8 by habit.
        rgb = (1.0, 1.0, 1.0) if texture is not None else m["kd"]
        out[key] = Material(name=key, base_color=(*rgb, m["d"]), texture=texture)
    return out


def _strip_map_options(rest: str) -> str:
    toks = rest.split()
    i = 0
    while i < len(toks) and toks[i] in _MAP_OPTIONS:
        i += 1 + _MAP_OPTIONS[toks[i]]
    return " ".join(toks[i:])
