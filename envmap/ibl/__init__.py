"""Image-based lighting: irradiance, spherical harmonics, GGX-prefiltered specular chains
and the DFG table, each in a fast mode and an exact float64 reference mode.

* :func:`irradiance` -- the diffuse cube E(n)/pi;
* :func:`specular` -- the split-sum specular mip chain, one cube per level,
  each level's roughness recorded;
* :func:`sh_coefficients`, :func:`sh_irradiance`, :func:`export_sh` --
  spherical harmonics, in each engine's convention;
* :func:`dfg_table` -- the scale and bias of F0;
* :func:`find_lights`, :func:`dominant_light` -- the map's bright compact
  regions (:class:`Light`: direction, solid angle, radiance, share).

``quality`` is ``fast``, ``balanced`` (default), ``best`` or ``exact``
(:data:`IBL_QUALITY`); the roughness of each level comes from a mapping
(:data:`MAPPINGS`; :data:`PRESET_MAPPINGS` gives each preset's).  See
docs/ibl.md.
"""

from __future__ import annotations

from .dfg import dfg_table
from .irradiance import irradiance
from .lights import Light, dominant_light, find_lights
from .mapping import MAPPINGS, PRESET_MAPPINGS, get_mapping, level_roughness, mapping_for_preset
from .quality import IBL_QUALITY
from .sh import SH_CONVENTIONS, export_sh, sh_basis, sh_coefficients, sh_irradiance
from .specular import ROUGHNESS_ATTRIBUTE, default_levels, specular

__all__ = [
    "irradiance",
    "specular",
    "sh_coefficients",
    "sh_irradiance",
    "sh_basis",
    "export_sh",
    "dfg_table",
    "Light",
    "find_lights",
    "dominant_light",
    "default_levels",
    "level_roughness",
    "get_mapping",
    "mapping_for_preset",
    "MAPPINGS",
    "PRESET_MAPPINGS",
    "IBL_QUALITY",
    "SH_CONVENTIONS",
    "ROUGHNESS_ATTRIBUTE",
]
