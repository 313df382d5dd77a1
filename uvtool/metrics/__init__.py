"""Measures of a UV layout: distortion, injectivity, texel use, and the report.

See README.md ("uvtool analyze") for every metric's definition and ideal value.
"""

from .distortion import FaceDistortion, face_distortion, weighted_quantile
from .report import REPORT_SCHEMA_VERSION, Analysis, analyze

__all__ = ["FaceDistortion", "face_distortion", "weighted_quantile", "Analysis", "analyze", "REPORT_SCHEMA_VERSION"]
