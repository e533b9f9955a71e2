"""From photographs of a mirror ball to environment maps.

* :func:`find_ball`: the ball's :class:`Circle` in a photograph, to a fraction of a pixel.
* :class:`Camera`, :func:`camera_from_fov`, :func:`camera_from_focal`,
  :func:`camera_from_metadata`: the pinhole camera that took it.
* :func:`unwrap`: the photograph traced through that camera onto the sphere, in the
  ``mirrorball`` layout's frame, with alpha 0 where the ball shows nothing.
* :func:`merge_exposures`: a bracket merged into linear radiance (linear inputs, or 8-bit
  ones through a recovered camera response or the sRGB curve).
* :func:`merge_views`: two or more unwrapped balls shot from different sides, aligned and
  blended without the photographer or the smeared rim.

This layer sits above the container and conversion; nothing in the core imports it.
"""

from __future__ import annotations

from .ball import Circle, find_ball
from .camera import Camera, camera_from_focal, camera_from_fov, camera_from_metadata
from .exposure import RESPONSES, MergedExposures, merge_exposures, recover_response, srgb_response
from .unwrap import Unwrapped, ball_distance, unwrap
from .views import MergedViews, merge_views, view_weights

__all__ = [
    "Circle",
    "find_ball",
    "Camera",
    "camera_from_fov",
    "camera_from_focal",
    "camera_from_metadata",
    "Unwrapped",
    "unwrap",
    "ball_distance",
    "MergedExposures",
    "merge_exposures",
    "recover_response",
    "srgb_response",
    "RESPONSES",
    "MergedViews",
    "merge_views",
    "view_weights",
]
