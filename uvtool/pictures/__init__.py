"""Pictures people would rather look at than read: UV layouts with heat maps
(:func:`plot_layout`) and renders by uvtool's software renderer (:func:`render`
with a :class:`Camera`, e.g. from :func:`fit_camera`)."""

from .camera import Camera, fit_camera
from .layout import COLOURINGS, Layout, plot_layout
from .render import Rendered, TextureCache, render

__all__ = ["COLOURINGS", "Camera", "Layout", "Rendered", "TextureCache", "fit_camera", "plot_layout", "render"]
