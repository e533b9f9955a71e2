"""The interface every projection and cube layout shares."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..errors import LayoutError
from .layouts import EMPTY_TABLES, CubeTables

__all__ = ["Projection"]


class Projection(ABC):
    """Maps directions to image points and back for one kind of environment image.

    Image points are ``(u, v)`` in [0, 1]: u to the right, v down, texel
    (i, j) of a W x H image centred at ((i + 0.5) / W, (j + 0.5) / H).
    Directions are unit vectors in envmap's frame (right-handed, +Y up).
    """

    name: str
    """Layout name used by the CLI and the API."""
    kind: int
    """Projection code passed to the kernels."""
    aspect: tuple[int, int]
    """(width, height) ratio of a valid image."""

    # --- sizes ---------------------------------------------------------------

    @abstractmethod
    def image_shape(self, size: int) -> tuple[int, int]:
        """(height, width) of the image for ``size`` (see ``convert``'s ``size``)."""

    @abstractmethod
    def size_of(self, shape: tuple[int, int]) -> int:
        """The ``size`` that gives an image of ``shape`` (height, width)."""

    def check_shape(self, shape: tuple[int, ...], source: str = "image") -> None:
        """Raise :class:`LayoutError` unless (height, width, ...) fits this projection."""
        height, width = int(shape[0]), int(shape[1])
        ratio_w, ratio_h = self.aspect
        if height <= 0 or width * ratio_h != height * ratio_w or width % ratio_w:
            raise LayoutError(
                f"{source}: expected a {ratio_w}:{ratio_h} image for layout {self.name!r}; "
                f"found {width}x{height}"
            )

    def tables(self, shape: tuple[int, int]) -> CubeTables:
        """Kernel tables for an image of ``shape`` (cube layouts override this)."""
        return EMPTY_TABLES

    # --- geometry ----------------------------------------------------------

    def to_uv(self, dirs: np.ndarray, shape: tuple[int, int] | None = None):
        """Image points of directions.

        Parameters
        ----------
        dirs : (..., 3) array_like
            Directions; they are normalised, and zero or non-finite ones are
            reported invalid.
        shape : (height, width), optional
            Image shape; needed only by cube layouts (the face size).

        Returns
        -------
        uv : (..., 2) float64
            (u, v) of each direction.
        valid : (...) bool
        """
        from ..kernels.layout import layout_of
        from ..kernels.projection import points_of_directions

        dirs = np.asarray(dirs, dtype=np.float64)
        if dirs.shape[-1:] != (3,):
            raise ValueError(f"`dirs` must have shape (..., 3); got {dirs.shape}")
        height, width = shape if shape is not None else self.image_shape(self.default_size())
        tables = self.tables((height, width))
        flat = np.ascontiguousarray(dirs.reshape(-1, 3))
        points = np.zeros((flat.shape[0], 2))
        valid = np.zeros(flat.shape[0], dtype=bool)
        points_of_directions(layout_of(self.kind, (height, width), tables), flat, points, valid)
        points /= (width, height)
        return points.reshape(dirs.shape[:-1] + (2,)), valid.reshape(dirs.shape[:-1])

    def to_direction(self, uv: np.ndarray, shape: tuple[int, int] | None = None):
        """Directions at image points.

        Parameters
        ----------
        uv : (..., 2) array_like
            Image points (u, v).
        shape : (height, width), optional
            Image shape; needed only by cube layouts.

        Returns
        -------
        dirs : (..., 3) float64
            Unit directions (zeros where invalid).
        valid : (...) bool
            False off the disk of a mirror ball or angular map, and in the
            empty cells of a cross.
        """
        from ..kernels.layout import layout_of
        from ..kernels.projection import directions_of_points

        uv = np.asarray(uv, dtype=np.float64)
        if uv.shape[-1:] != (2,):
            raise ValueError(f"`uv` must have shape (..., 2); got {uv.shape}")
        height, width = shape if shape is not None else self.image_shape(self.default_size())
        tables = self.tables((height, width))
        points = np.ascontiguousarray(uv.reshape(-1, 2) * (width, height))
        dirs = np.zeros((points.shape[0], 3))
        valid = np.zeros(points.shape[0], dtype=bool)
        directions_of_points(layout_of(self.kind, (height, width), tables), points, dirs, valid)
        return dirs.reshape(uv.shape[:-1] + (3,)), valid.reshape(uv.shape[:-1])

    def texel_directions(self, shape: tuple[int, int]):
        """Direction of every texel centre of an image.

        Returns
        -------
        dirs : (H, W, 3) float32
        valid : (H, W) bool
        """
        from ..kernels.layout import layout_of
        from ..kernels.projection import directions_of_texels

        height, width = shape
        self.check_shape((height, width))
        tables = self.tables((height, width))
        dirs = np.zeros((height, width, 3), dtype=np.float32)
        valid = np.zeros((height, width), dtype=bool)
        directions_of_texels(layout_of(self.kind, (height, width), tables), dirs, valid)
        return dirs, valid

    @abstractmethod
    def solid_angles(self, shape: tuple[int, int]) -> np.ndarray:
        """(H, W) float64 solid angle of every texel, in steradians (0 where invalid)."""

    def support_mask(self, shape: tuple[int, int]) -> np.ndarray:
        """(H, W) bool: texels that hold part of the sphere (solid angle > 0)."""
        return self.solid_angles(shape) > 0

    def default_size(self) -> int:
        """A size used when a caller needs (u, v) without naming an image."""
        return 512

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
