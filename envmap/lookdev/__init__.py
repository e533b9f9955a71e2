"""Look-development previews: assets with their materials and textures, lit by a map,
on a ground that catches their shadow or mirrors them, with billboards around them.

This package sits above the renderer (:mod:`envmap.render`: rasterizer,
camera, meshes) and image-based lighting (:mod:`envmap.ibl`: irradiance,
prefiltered chains, the DFG table, the dominant light); nothing below
imports it.
"""

from __future__ import annotations
