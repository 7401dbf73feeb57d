"""The envelope audit (issue 15), built on a classified cloud: for now the planar surfaces of
each building (:func:`segment_surfaces`); temperatures, anomalies and exports follow."""

from .surfaces import Surface, SurfaceOptions, Surfaces, segment_surfaces

__all__ = ["Surface", "SurfaceOptions", "Surfaces", "segment_surfaces"]
