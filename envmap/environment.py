"""The :class:`EnvironmentMap` container: pixels, layout, preset and what was read with them.

Reading and writing whole maps is :mod:`envmap.io` (``envmap.read``,
``envmap.write``); conversion is :mod:`envmap.convert`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .conventions import FACE_TOKEN
from .errors import LayoutError
from .projections import Projection, get_projection
from .projections.presets import get_preset

__all__ = ["EnvironmentMap", "FACE_TOKEN"]


@dataclass(frozen=True, eq=False)
class EnvironmentMap:
    """An environment map held in memory.

    Attributes
    ----------
    pixels : ndarray
        float32, linear, associated alpha.  (6, N, N, C) for the ``faces``
        layout (faces in the order +X -X +Y -Y +Z -Z of the preset), otherwise
        (H, W, C).
    layout : str
        One of ``latlong``, ``mirrorball``, ``angular``, ``faces``, ``hcross``,
        ``vcross``, ``hstrip``, ``vstrip``.
    preset : str
        Cube-face convention of ``faces``, ``hstrip`` and ``vstrip``.
    channel_names : tuple of str
    alpha_channel : int or None
    metadata : dict
        Attributes read from the file (carried over when written).
    source : str or None
        Where the map was read from.
    file_dtype : str or None
        Sample type stored in the file(s) read (``half``, ``float``,
        ``uint8``, ``uint16``; ``half/float`` when face files differ).
    face_subset : tuple of int or None
        For ``faces`` converted with ``faces=...``: the faces that were
        computed (the others are 0 and are not written).
    """

    pixels: np.ndarray
    layout: str
    preset: str = "openexr"
    channel_names: tuple[str, ...] = ()
    alpha_channel: int | None = None
    metadata: dict[str, Any] = field(default_factory=dict)
    source: str | None = None
    file_dtype: str | None = None
    face_subset: tuple[int, ...] | None = None

    @classmethod
    def from_array(
        cls,
        array: np.ndarray,
        layout: str,
        *,
        preset: str = "openexr",
        channel_names: tuple[str, ...] | None = None,
        alpha_channel: int | None = None,
        metadata: dict[str, Any] | None = None,
    ) -> EnvironmentMap:
        """Wrap an array as an environment map, checking its shape.

        Parameters
        ----------
        array : (H, W, C), (H, W) or, for ``faces``, (6, N, N, C) array_like
            Linear pixel values; converted to float32.
        layout : str
            The array's layout.
        preset : str
            Face convention for ``faces`` and strips.
        channel_names : tuple of str, optional
            Defaults to R, G, B, A (or Y for one channel).
        alpha_channel : int, optional
            Index of the alpha channel; defaults to the channel named ``A``.
        """
        get_preset(preset)
        projection = get_projection(layout, preset)
        pixels = np.ascontiguousarray(array, dtype=np.float32)
        if layout == "faces":
            if pixels.ndim == 3:
                pixels = pixels[..., None]
            if pixels.ndim != 4 or pixels.shape[0] != 6 or pixels.shape[1] != pixels.shape[2]:
                raise LayoutError(
                    f"`array` for layout 'faces' must have shape (6, N, N, C); got {array.shape}"
                )
        else:
            if pixels.ndim == 2:
                pixels = pixels[..., None]
            if pixels.ndim != 3:
                raise LayoutError(
                    f"`array` for layout {layout!r} must have shape (H, W, C); got {array.shape}"
                )
            projection.check_shape(pixels.shape, "array")
        channels = pixels.shape[-1]
        if channel_names is None:
            channel_names = _default_channel_names(channels)
        if len(channel_names) != channels:
            raise LayoutError(
                f"`channel_names` names {len(channel_names)} channels; the array has {channels}"
            )
        if alpha_channel is None and "A" in channel_names:
            alpha_channel = channel_names.index("A")
        return cls(pixels, layout, preset, tuple(channel_names), alpha_channel,
                   dict(metadata or {}))

    # --- views ---------------------------------------------------------------

    @property
    def projection(self) -> Projection:
        """The projection object of this map's layout."""
        return get_projection(self.layout, self.preset)

    @property
    def image(self) -> np.ndarray:
        """(H, W, C) float32 view of the pixels (``faces`` as a 6N x N strip)."""
        if self.layout == "faces":
            six, n, _, channels = self.pixels.shape
            return self.pixels.reshape(six * n, n, channels)
        return self.pixels

    @property
    def size(self) -> int:
        """The ``size`` of this map: lat-long width, face edge, or image edge."""
        return self.projection.size_of(self.image.shape)

    @property
    def channels(self) -> int:
        """Number of channels."""
        return int(self.pixels.shape[-1])

    def directions(self) -> tuple[np.ndarray, np.ndarray]:
        """Direction of every texel: ((H, W, 3) float32, (H, W) bool valid).

        For ``faces`` the shapes are (6, N, N, 3) and (6, N, N).
        """
        dirs, valid = self.projection.texel_directions(self.image.shape[:2])
        if self.layout == "faces":
            n = self.pixels.shape[1]
            return dirs.reshape(6, n, n, 3), valid.reshape(6, n, n)
        return dirs, valid

    def solid_angles(self) -> np.ndarray:
        """Solid angle of every texel in steradians, shaped like the pixels without C."""
        omega = self.projection.solid_angles(self.image.shape[:2])
        return omega.reshape(self.pixels.shape[:-1])

    def valid_mask(self) -> np.ndarray:
        """Texels that hold part of the sphere, shaped like the pixels without C.

        False only in the empty cells of a cross and for disk texels wholly
        outside the disk; rim texels that overlap the disk count.
        """
        mask = self.projection.support_mask(self.image.shape[:2])
        return mask.reshape(self.pixels.shape[:-1])

    @cached_property
    def pyramid(self):
        """The mip pyramid of this map (built once, on first use)."""
        from .sampling.mipmap import build_pyramid

        return build_pyramid(self.projection, self.image)

    @cached_property
    def isotropic_pyramid(self):
        """The pyramid with a lat-long's rows filtered along their length (built once).

        For conversions of a lat-long to layouts whose texels are square on
        the sphere; see :func:`envmap.sampling.mipmap.latlong_isotropic`.
        """
        from .sampling.mipmap import build_pyramid

        return build_pyramid(self.projection, self.image, isotropic=True)

    def flux(self) -> np.ndarray:
        """(C,) float64 total flux per channel: the sum of value x solid angle.

        Non-finite values are left out.
        """
        omega = self.solid_angles()
        values = self.pixels.astype(np.float64)
        finite = np.isfinite(values)
        weighted = np.where(finite, values, 0.0) * omega[..., None]
        return weighted.reshape(-1, values.shape[-1]).sum(axis=0)

    # --- conversion and output -----------------------------------------------

    def convert(self, to: str, **options: Any) -> EnvironmentMap:
        """Shorthand for :func:`envmap.convert` (same options)."""
        from .convert import convert

        return convert(self, to, **options)

    def with_pixels(self, pixels: np.ndarray, layout: str, preset: str) -> EnvironmentMap:
        """A copy carrying this map's channels and metadata with new pixels."""
        return replace(self, pixels=pixels, layout=layout, preset=preset, source=None,
                       file_dtype=None, face_subset=None)

    def write(
        self,
        path: str | Path,
        *,
        overwrite: bool = False,
        dtype: str | None = None,
        compression: str | None = None,
        linear: bool | None = None,
        drop_alpha: bool = False,
        mips: bool = False,
    ) -> list[Path]:
        """Write the map; :func:`envmap.write` with the same options, and ``mips``.

        Parameters
        ----------
        mips : bool
            Also write the box-filtered, solid-angle-weighted mip chain (each
            level keeps the flux of the one above): into a cube container
            (``.dds``, ``.ktx2``; faces of a power-of-two edge, down to 1
            texel), or a tiled OpenEXR (``.exr``; a lat-long or one cube
            image, OpenEXR's own chain; :mod:`envmap.io.mipmaps`).
        """
        from .io.mipmaps import mip_levels
        from .io.write_map import write

        levels = mip_levels(self, path) if mips else None
        return write(self, path, overwrite=overwrite, dtype=dtype, compression=compression,
                     linear=linear, drop_alpha=drop_alpha, mip_levels=levels)

    def __repr__(self) -> str:
        shape = "x".join(map(str, self.pixels.shape))
        return (f"EnvironmentMap(layout={self.layout!r}, preset={self.preset!r}, "
                f"shape={shape}, channels={self.channel_names})")


def _default_channel_names(channels: int) -> tuple[str, ...]:
    if channels == 1:
        return ("Y",)
    if channels == 2:
        return ("Y", "A")
    names = ("R", "G", "B", "A")
    return names[:channels] if channels <= 4 else names + tuple(
        f"C{k}" for k in range(4, channels))
