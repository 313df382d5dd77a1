"""Unwrapping: our chart segmentation with libigl's LSCM, harmonic, ARAP and
SLIM per chart, xatlas in an isolated worker, packing, and ``auto``;
``unwrap(mesh, method)`` and ``repack(mesh)`` are the stage's entry points."""

from .options import METHODS, ChartOptions, PackOptions, UnwrapOptions
from .stage import Unwrapped, repack, unwrap
from .xatlas_adapter import UnwrapFailed

__all__ = ["METHODS", "UnwrapOptions", "ChartOptions", "PackOptions", "Unwrapped", "UnwrapFailed", "unwrap", "repack",
           "valid_layout"]


def __getattr__(name):
    if name == "valid_layout":  # with the method chain (numba, libigl): imported on first use
        from .auto import valid_layout

        return valid_layout
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
