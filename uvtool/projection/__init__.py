"""Texture coordinates by geometric projection: planar, projective, spherical,
cylindrical, cubemap (OpenGL face convention) and box; ``project(mesh, method)``
is the stage's entry point."""

from .methods import METHODS, Projection
from .stage import Projected, project, uv_report

__all__ = ["METHODS", "Projection", "Projected", "project", "uv_report"]
