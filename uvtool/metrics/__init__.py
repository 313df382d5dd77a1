"""Measures of a UV layout: distortion, injectivity, texel use, the report
(``analyze``), the mesh description (``info``) and the quality gates.

See docs/reference.md for every metric's definition and ideal value. Names are
imported on first use (the report's kernels are numba-compiled; ``info``
needs none of them).
"""

_LAZY = {
    "FaceDistortion": "distortion",
    "face_distortion": "distortion",
    "weighted_quantile": "distortion",
    "Analysis": "report",
    "analyze": "report",
    "REPORT_SCHEMA_VERSION": "report",
}

__all__ = list(_LAZY)


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(f".{module}", __name__), name)
