"""Bench photos to numbers: the repose angle of a pile from a side photograph (``photo``),
and a simulated pile rendered as the camera sees it (``render``) so that it is measured by
the same method."""

from demcal.imaging.photo import PhotoAngle, PhotoError, diagnostic_figure, measure_repose_photo
from demcal.imaging.render import render_silhouette

__all__ = ["PhotoAngle", "PhotoError", "diagnostic_figure", "measure_repose_photo",
           "render_silhouette"]
