"""Pictures people would rather look at than read: UV layouts with heat maps."""

from .layout import COLOURINGS, Layout, plot_layout

__all__ = ["COLOURINGS", "Layout", "plot_layout"]
