"""The diffuse irradiance cube, stored as E(n)/pi (a constant map of 1 gives 1).

``E(n)/pi = (1/pi) int L(l) max(0, n.l) dl``, summed exactly over the texels
of a small prefiltered cube: the map as a power-of-two cube, its values
above a threshold taken off (those texels are summed at full resolution),
box-filtered with solid-angle weights (flux kept level to level) down to
the quality level's face edge.  The clamped cosine is smooth, so a cube of 16 x 16
faces already holds what it sees; bright suns cannot make fireflies (every
texel is summed, none sampled).  For order-2 spherical harmonics, which are
cheaper but lose up to a few per cent next to a sun, see :mod:`envmap.ibl.sh`.
"""

from __future__ import annotations

import numpy as np

from ..environment import EnvironmentMap
from ..projections.cube import cube_texel_solid_angles
from ._source import check_size, cube_directions, output_preset
from .quality import get_ibl_quality
from .specular import prepared_split

__all__ = ["irradiance", "IRRADIANCE_ATTRIBUTE"]

IRRADIANCE_ATTRIBUTE = "envmap:ibl"
"""Metadata key saying what an IBL output holds (``irradiance E/pi``)."""

NS_PER_PAIR = 3.0
"""Serial cost of one (output, source) texel pair of the cosine sums."""


def irradiance(env: EnvironmentMap, size: int = 32, quality: str = "balanced", *,
               preset: str | None = None) -> EnvironmentMap:
    """The irradiance cube E(n)/pi of a map.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout.
    size : int
        Face edge of the output.
    quality : {"fast", "balanced", "best", "exact"}
        The face edge of the prefiltered cube summed over
        (:data:`envmap.ibl.IBL_QUALITY`); ``exact`` sums every texel of ``env``.
    preset : str, optional
        Face convention of the output (default: the input cube's, or ``openexr``).

    Returns
    -------
    EnvironmentMap
        Layout ``faces``, (6, size, size, C) float32.
    """
    from ..kernels.ibl import COSINE_LOBE, lobe_sums
    from ..kernels.jit import threads_for

    size = check_size("size", size)
    level = get_ibl_quality(quality)
    preset = output_preset(env, preset)
    metadata = {**env.metadata, IRRADIANCE_ATTRIBUTE: "irradiance E/pi"}
    if level.name == "exact":
        from .exact import exact_irradiance

        pixels = exact_irradiance(env, size, preset)
    else:
        split = prepared_split(env, level.convert)
        cube = split.cube
        face = min(level.irradiance_face, cube.size)
        small = split.chain[cube.size.bit_length() - face.bit_length()]
        src_dirs = cube_directions(face, "openexr")
        omega = np.broadcast_to(cube_texel_solid_angles(face), (6, face, face)).reshape(-1)
        values = np.ascontiguousarray(small.reshape(-1, small.shape[-1]), dtype=np.float64)
        dirs = cube_directions(size, preset)
        out = np.zeros((dirs.shape[0], values.shape[1]), dtype=np.float64)
        bright = np.zeros_like(out)
        pairs = float(dirs.shape[0]) * (src_dirs.shape[0] + split.dirs.shape[0])
        with threads_for(pairs * NS_PER_PAIR):
            lobe_sums(dirs, src_dirs, values, np.ascontiguousarray(omega, dtype=np.float64), 1.0,
                      COSINE_LOBE, out)
            if split.dirs.shape[0]:
                lobe_sums(dirs, split.dirs, split.values, split.omega, 1.0, COSINE_LOBE, bright)
        out += bright
        pixels = out.reshape(6, size, size, -1)
    return EnvironmentMap(np.ascontiguousarray(pixels, dtype=np.float32), "faces", preset,
                          env.channel_names, env.alpha_channel, metadata)
