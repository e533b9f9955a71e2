"""The :class:`EnvironmentMap` container and reading/writing whole maps."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ImageIOError, LayoutError
from .projections import LAYOUT_NAMES, Projection, get_projection
from .projections.presets import get_preset

__all__ = ["EnvironmentMap", "read", "detect_layout", "FACE_TOKEN"]

FACE_TOKEN = "{face}"
"""The token a ``faces`` file-name pattern must contain."""

LAYOUT_ATTRIBUTE = "envmap:layout"
"""Metadata key under which envmap records the layout of files it writes."""
PRESET_ATTRIBUTE = "envmap:preset"
"""Metadata key under which envmap records the face preset of files it writes."""

_ASPECT_LAYOUTS = {(2, 1): "latlong", (4, 3): "hcross", (3, 4): "vcross", (6, 1): "hstrip",
                   (1, 6): "vstrip"}


def detect_layout(shape: tuple[int, ...], source: str = "image") -> str:
    """Layout implied by an image's aspect ratio (2:1, 4:3, 3:4, 6:1 or 1:6).

    Raises
    ------
    LayoutError
        For a square image (mirror ball or angular map: ambiguous) or any
        other aspect ratio.
    """
    height, width = int(shape[0]), int(shape[1])
    if height == width:
        raise LayoutError(
            f"{source}: a square {width}x{height} image may be a mirror ball or an angular map; "
            "name it with --from mirrorball|angular (layout=...)"
        )
    for (ratio_w, ratio_h), name in _ASPECT_LAYOUTS.items():
        if width * ratio_h == height * ratio_w and width % ratio_w == 0:
            return name
    raise LayoutError(
        f"{source}: cannot tell the layout of a {width}x{height} image; expected an aspect "
        "ratio of 2:1 (latlong), 4:3 (hcross), 3:4 (vcross), 6:1 (hstrip), 1:6 (vstrip) or "
        "1:1 with --from"
    )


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
    ) -> list[Path]:
        """Write the map; the format follows the extension.

        ``faces`` needs a path with a ``{face}`` token; the six files are
        written all or nothing.  EXR lat-longs and ``openexr`` vstrips carry
        the standard OpenEXR ``envmap`` attribute.  Every file records the
        layout and preset as ``envmap:layout`` / ``envmap:preset``.

        Parameters
        ----------
        path : str or Path
            Output file, or a pattern with ``{face}`` for ``faces``.
        overwrite : bool
            Replace existing files.
        dtype : str, optional
            Sample type (``half``/``float`` for EXR, ``uint8``/``uint16``...).
        compression : str, optional
            EXR compression (``zip``, ``piz``, ``dwaa``, ``none``...).
        linear : bool, optional
            Write integer formats without sRGB encoding.

        Returns
        -------
        list of Path
            The files written.
        """
        from . import io

        path_text = str(path)
        metadata = {**self.metadata, LAYOUT_ATTRIBUTE: self.layout, PRESET_ATTRIBUTE: self.preset}
        common = dict(channel_names=self.channel_names, alpha_channel=self.alpha_channel,
                      metadata=metadata, dtype=dtype, compression=compression, linear=linear)
        if self.layout == "faces":
            if FACE_TOKEN not in path_text:
                raise ImageIOError(
                    f"{path_text}: a 'faces' output needs a file-name pattern with a {FACE_TOKEN} "
                    "token, e.g. sky_{face}.exr"
                )
            names = get_preset(self.preset).face_names
            chosen = range(6) if self.face_subset is None else self.face_subset
            paths = [Path(path_text.replace(FACE_TOKEN, names[k])) for k in chosen]
            io.write_images([(path, self.pixels[k]) for path, k in zip(paths, chosen)],
                            overwrite=overwrite, **common)
            return paths
        if FACE_TOKEN in path_text:
            raise ImageIOError(
                f"{path_text}: a {FACE_TOKEN} pattern is for the 'faces' layout; this map is "
                f"{self.layout!r} (convert it with to='faces')"
            )
        attribute = None
        if self.layout == "latlong":
            attribute = "latlong"
        elif self.layout == "vstrip" and self.preset == "openexr":
            attribute = "cube"
        io.write_image(Path(path_text), self.pixels, envmap_attribute=attribute,
                       overwrite=overwrite, **common)
        return [Path(path_text)]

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


def read(
    path: str | Path,
    layout: str | None = None,
    *,
    preset: str | None = None,
    linear: bool | None = None,
) -> EnvironmentMap:
    """Read an environment map.

    Parameters
    ----------
    path : str or Path
        An image file, or for six face files a pattern with ``{face}``
        (``sky_{face}.exr`` reads ``sky_px.exr`` ... ``sky_nz.exr``).
    layout : str, optional
        The file's layout.  By default: the layout envmap recorded when it
        wrote the file, else the OpenEXR ``envmap`` attribute (latlong, or
        cube = ``vstrip``), else the aspect ratio.  Square images need it.
    preset : str, optional
        Face convention of strips and faces; default: recorded, else ``openexr``.
    linear : bool, optional
        Treat 8/16-bit files as linear instead of sRGB.

    Returns
    -------
    EnvironmentMap
        float32 linear pixels with associated alpha.

    Raises
    ------
    ImageIOError
        The file is missing, unreadable or not an image.
    LayoutError
        The image does not fit the layout, or its layout cannot be told.
    """
    from . import io

    path_text = str(path)
    if layout is not None and layout not in LAYOUT_NAMES:
        get_projection(layout)
    if FACE_TOKEN in path_text and layout not in (None, "faces"):
        raise LayoutError(
            f"{path_text}: a {FACE_TOKEN} pattern names six face files (layout 'faces'); "
            f"got layout {layout!r}"
        )
    if FACE_TOKEN in path_text or layout == "faces":
        return _read_faces(path_text, preset, linear)
    data = io.read_image(Path(path_text), linear=linear)
    recorded = data.metadata.get(LAYOUT_ATTRIBUTE)
    if layout is None:
        if recorded in LAYOUT_NAMES and recorded != "faces":
            layout = recorded
        elif data.envmap_attribute == "latlong":
            layout = "latlong"
        elif data.envmap_attribute == "cube":
            layout, preset = "vstrip", preset or "openexr"
        else:
            layout = detect_layout(data.pixels.shape, path_text)
    if preset is None:
        recorded_preset = data.metadata.get(PRESET_ATTRIBUTE)
        preset = recorded_preset if recorded_preset in _known_presets() else "openexr"
    get_projection(layout, preset).check_shape(data.pixels.shape, path_text)
    metadata = {k: v for k, v in data.metadata.items()
                if k not in (LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE)}
    return EnvironmentMap(data.pixels, layout, preset, tuple(data.channel_names),
                          data.alpha_channel, metadata, path_text, data.source_dtype)


def _known_presets() -> tuple[str, ...]:
    from .projections.presets import PRESETS

    return tuple(PRESETS)


def _read_faces(pattern: str, preset: str | None, linear: bool | None) -> EnvironmentMap:
    from . import io

    if FACE_TOKEN not in pattern:
        raise LayoutError(
            f"{pattern}: layout 'faces' needs a file-name pattern with a {FACE_TOKEN} token, "
            "e.g. sky_{face}.exr"
        )
    names = get_preset(preset or "openexr").face_names
    faces = []
    first = None
    dtypes: dict[str, None] = {}
    for name in names:
        face_path = pattern.replace(FACE_TOKEN, name)
        data = io.read_image(Path(face_path), linear=linear)
        height, width = data.pixels.shape[:2]
        if height != width:
            raise LayoutError(f"{face_path}: expected a square cube face; found {width}x{height}")
        if first is None:
            first = data
        elif data.pixels.shape != first.pixels.shape:
            raise LayoutError(
                f"{face_path}: expected {first.pixels.shape[1]}x{first.pixels.shape[0]} with "
                f"{first.pixels.shape[2]} channels like the other faces; found "
                f"{width}x{height} with {data.pixels.shape[2]}"
            )
        faces.append(data.pixels)
        dtypes[data.source_dtype] = None
    if preset is None:
        recorded = first.metadata.get(PRESET_ATTRIBUTE)
        preset = recorded if recorded in _known_presets() else "openexr"
    metadata = {k: v for k, v in first.metadata.items()
                if k not in (LAYOUT_ATTRIBUTE, PRESET_ATTRIBUTE)}
    return EnvironmentMap(np.stack(faces), "faces", preset, tuple(first.channel_names),
                          first.alpha_channel, metadata, pattern, "/".join(dtypes))
