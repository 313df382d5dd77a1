"""Orientation of UV faces judged per chart, as TexMetro counts folds.

A chart mirrored as a whole is not flipped: within each chart the majority
orientation (by number of faces; ties go to the larger UV area, then to
counter-clockwise) is taken as right, and the faces of the other orientation
are flipped.
"""

from __future__ import annotations

import numpy as np

__all__ = ["flipped_per_chart"]


def flipped_per_chart(area_uv: np.ndarray, labels: np.ndarray, measured: np.ndarray) -> np.ndarray:
    """(m,) bool: faces whose signed UV area opposes their chart's majority.

    Parameters
    ----------
    area_uv : (m,) float64 signed UV areas
    labels : (m,) int64 chart of each face
    measured : (m,) bool faces with a defined orientation (positive 3D and UV area)
    """
    n = int(labels.max()) + 1 if len(labels) else 0
    pos = measured & (area_uv > 0)
    neg = measured & (area_uv < 0)
    n_pos = np.bincount(labels[pos], minlength=n)
    n_neg = np.bincount(labels[neg], minlength=n)
    a_pos = np.bincount(labels[pos], weights=area_uv[pos], minlength=n)
    a_neg = np.bincount(labels[neg], weights=-area_uv[neg], minlength=n)
    chart_negative = (n_neg > n_pos) | ((n_neg == n_pos) & (a_neg > a_pos))
    return np.where(chart_negative[labels], pos, neg)
