"""Unwrapping: our chart segmentation with libigl's LSCM, harmonic, ARAP and
SLIM per chart, xatlas in an isolated worker, packing, and ``auto``."""
