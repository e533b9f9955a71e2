"""Cameras of the preview renderer: look-at, orbit and automatic framing.

A camera is an eye point and an orthonormal frame. ``forward`` is the
viewing direction, image right is ``normalize(forward x up)`` and the image's
up is ``right x forward``; row 0 of the image is the top. A perspective
camera has a vertical field of view ``fov`` in degrees; an orthographic
camera shows ``ortho`` world units from the image centre to its top edge.

Pixel (column i, row j) of a W x H image covers ``[i, i + 1) x [j, j + 1)``
in pixel coordinates, with its centre at ``(i + 0.5, j + 0.5)``. Pixel
coordinates map to the image plane as::

    a = (x - W / 2) / f        (right)
    b = (H / 2 - y) / f        (up)

with ``f = (H / 2) / tan(fov / 2)`` (perspective) or ``f = (H / 2) / ortho``
(orthographic). A perspective ray goes from the eye along
``forward + a right + b up``; an orthographic ray starts at
``eye + a right + b up`` and goes along ``forward``.

Public names
------------
:class:`Camera`
    The camera, with :meth:`Camera.look_at`, :meth:`Camera.orbit` and
    :meth:`Camera.frame` constructors.
:func:`orbit_direction`
    Unit vector from the target towards an orbiting eye.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ArgumentError, CameraError
from .options import DEFAULT_RESOLUTION, check_resolution

__all__ = ["Camera", "CameraError", "orbit_direction", "DEFAULT_FOV", "DEFAULT_ORBIT",
           "FRAMING_MARGIN"]

DEFAULT_FOV = 40.0
"""Vertical field of view of a perspective camera when none is given, in degrees."""

DEFAULT_ORBIT = (30.0, 20.0)
"""(azimuth, elevation) in degrees of the automatic camera: a three-quarter view."""

FRAMING_MARGIN = 1.25
"""The automatic camera fits the mesh's bounding sphere enlarged by this factor."""


def _vector(value: ArrayLike, name: str) -> NDArray[np.float64]:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (3,) or not np.all(np.isfinite(array)):
        raise CameraError(f"`{name}` must be three finite numbers X,Y,Z; got {value!r}")
    return array


def _unit(vector: NDArray[np.float64], name: str) -> NDArray[np.float64]:
    scale = float(np.max(np.abs(vector)))
    if scale == 0.0:
        raise CameraError(f"`{name}` must not be the zero vector")
    vector = vector / scale
    return vector / float(np.linalg.norm(vector))


def orbit_direction(azimuth: float, elevation: float) -> NDArray[np.float64]:
    """(3,) unit vector from the target towards an eye at (azimuth, elevation) degrees.

    Azimuth 0 puts the eye on the +Z side (looking towards -Z, at the
    lat-long centre's opposite); positive azimuth turns it towards +X, as a
    positive yaw does. Positive elevation raises it towards +Y.

    Parameters
    ----------
    azimuth, elevation : float
        Degrees.

    Returns
    -------
    (3,) float64
    """
    az, el = math.radians(azimuth), math.radians(elevation)
    return np.array([math.cos(el) * math.sin(az), math.sin(el), math.cos(el) * math.cos(az)])


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole or orthographic camera.

    Attributes
    ----------
    eye : (3,) float64
        Position of the eye (perspective) or of the image centre's ray origin
        (orthographic).
    forward, right, up : (3,) float64
        Orthonormal frame: viewing direction, image right, image up.
        ``right = normalize(forward x up_hint)`` and ``up = right x forward``.
    width, height : int
        Image size in pixels.
    fov : float or None
        Vertical field of view in degrees (perspective cameras).
    ortho : float or None
        Half the image height in world units (orthographic cameras).
    """

    eye: NDArray[np.float64]
    forward: NDArray[np.float64]
    right: NDArray[np.float64]
    up: NDArray[np.float64]
    width: int = 512
    height: int = 512
    fov: float | None = DEFAULT_FOV
    ortho: float | None = None

    # --- constructors ----------------------------------------------------------

    @classmethod
    def look_at(
        cls,
        eye: ArrayLike,
        target: ArrayLike,
        up: ArrayLike = (0.0, 1.0, 0.0),
        *,
        resolution: tuple[int, int] | None = None,
        fov: float | None = None,
        ortho: float | None = None,
        size: tuple[int, int] | None = None,
    ) -> Camera:
        """A camera at ``eye`` looking at ``target``.

        Parameters
        ----------
        eye, target : (3,) array_like
            Eye position and the point at the image centre.
        up : (3,) array_like
            Up hint; it must not be parallel to ``target - eye``.
        resolution : (width, height)
            Image size in pixels (default 512 x 512).
        fov : float, optional
            Vertical field of view in degrees (default :data:`DEFAULT_FOV`).
        ortho : float, optional
            Make the camera orthographic, showing ``ortho`` world units above
            the image centre. Mutually exclusive with ``fov``.
        size : (width, height), optional
            Deprecated name of ``resolution``.

        Raises
        ------
        CameraError
            ``eye == target``, ``up`` parallel to the view, a bad
            resolution, or both ``fov`` and ``ortho``.

        Returns
        -------
        Camera
        """
        eye = _vector(eye, "eye")
        target = _vector(target, "target")
        if np.array_equal(eye, target):
            raise CameraError(f"`eye` and `target` must differ; both are {eye.tolist()}")
        forward = _unit(target - eye, "target - eye")
        return cls._from_forward(eye, forward, _vector(up, "up"), _resolution(resolution, size),
                                 fov, ortho)

    @classmethod
    def orbit(
        cls,
        target: ArrayLike,
        azimuth: float,
        elevation: float,
        distance: float,
        *,
        resolution: tuple[int, int] | None = None,
        fov: float | None = None,
        ortho: float | None = None,
        size: tuple[int, int] | None = None,
    ) -> Camera:
        """A camera at ``distance`` from ``target`` in the direction of :func:`orbit_direction`.

        The up hint is the direction of increasing elevation, so the view
        stays upright with +Y up and is defined straight above or below the
        target too.

        Parameters
        ----------
        target : (3,) array_like
            The point looked at.
        azimuth, elevation : float
            Degrees (see :func:`orbit_direction`).
        distance : float
            Of the eye from ``target``, positive.
        resolution, fov, ortho, size
            As for :meth:`look_at`.

        Returns
        -------
        Camera
        """
        resolution = _resolution(resolution, size)
        target = _vector(target, "target")
        distance = float(distance)
        if not (math.isfinite(distance) and distance > 0.0):
            raise CameraError(f"orbit distance must be a positive number; got {distance!r}")
        if not (math.isfinite(azimuth) and math.isfinite(elevation)):
            raise CameraError(f"orbit angles must be finite; got {azimuth!r}, {elevation!r}")
        outward = orbit_direction(azimuth, elevation)
        az, el = math.radians(azimuth), math.radians(elevation)
        up_hint = np.array([-math.sin(el) * math.sin(az), math.cos(el),
                            -math.sin(el) * math.cos(az)])
        return cls._from_forward(target + distance * outward, -outward, up_hint, resolution, fov,
                                 ortho)

    @classmethod
    def frame(
        cls,
        centre: ArrayLike,
        radius: float,
        *,
        azimuth: float = DEFAULT_ORBIT[0],
        elevation: float = DEFAULT_ORBIT[1],
        distance: float | None = None,
        resolution: tuple[int, int] | None = None,
        fov: float | None = None,
        ortho: float | None = None,
        size: tuple[int, int] | None = None,
    ) -> Camera:
        """An orbiting camera that fits a bounding sphere in the image.

        Parameters
        ----------
        centre : (3,) array_like
            Centre of the bounding sphere, looked at.
        radius : float
            Its radius (a positive number).
        azimuth, elevation : float
            Orbit angles in degrees (see :func:`orbit_direction`).
        distance : float, optional
            Distance of the eye from ``centre``. By default, for a perspective
            camera the sphere enlarged by :data:`FRAMING_MARGIN` just fits
            the narrower of the two fields of view; for an orthographic
            camera the eye is placed three radii away.
        resolution, fov, ortho, size
            As for :meth:`look_at`. With ``ortho=None`` and ``fov=None`` the
            camera is perspective with :data:`DEFAULT_FOV`.

        Returns
        -------
        Camera
        """
        radius = float(radius)
        if not (math.isfinite(radius) and radius > 0.0):
            raise CameraError(f"framing radius must be a positive number; got {radius!r}")
        resolution = _resolution(resolution, size)
        width, height = resolution
        if distance is None:
            if ortho is not None:
                distance = 3.0 * radius
            else:
                half_v = math.radians(_fov(fov)) / 2.0
                half_h = math.atan(math.tan(half_v) * width / height)
                distance = FRAMING_MARGIN * radius / math.sin(min(half_v, half_h))
        return cls.orbit(centre, azimuth, elevation, distance, resolution=resolution, fov=fov,
                         ortho=ortho)

    @classmethod
    def _from_forward(cls, eye, forward, up_hint, resolution, fov, ortho) -> Camera:
        width, height = check_resolution(resolution)
        if fov is not None and ortho is not None:
            raise CameraError("give either a field of view (fov) or an orthographic height "
                              "(ortho), not both")
        if ortho is not None:
            ortho = float(ortho)
            if not (math.isfinite(ortho) and ortho > 0.0):
                raise CameraError(f"`ortho` half height must be a positive number; got {ortho!r}")
            fov = None
        else:
            fov = _fov(fov)
        cross = np.cross(forward, _unit(up_hint, "up"))
        if float(np.linalg.norm(cross)) < 1e-9:
            raise CameraError(
                f"`up` {up_hint.tolist()} is parallel to the viewing direction "
                f"{forward.tolist()}; give another up vector")
        right = cross / float(np.linalg.norm(cross))
        up = np.cross(right, forward)
        up /= float(np.linalg.norm(up))
        return cls(eye, forward, right, up, width, height, fov, ortho)

    # --- derived values ----------------------------------------------------------

    @property
    def perspective(self) -> bool:
        """True for a pinhole camera, False for an orthographic one."""
        return self.ortho is None

    @property
    def resolution(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.width, self.height

    @property
    def size(self) -> tuple[int, int]:
        """Deprecated name of :attr:`resolution`."""
        warnings.warn("`Camera.size` is deprecated; use `Camera.resolution`", DeprecationWarning,
                      stacklevel=2)
        return self.resolution

    def focal(self, scale: int = 1) -> float:
        """Pixels per unit of image-plane coordinate, for an image ``scale`` times larger.

        ``(H scale / 2) / tan(fov / 2)`` for a perspective camera and
        ``(H scale / 2) / ortho`` for an orthographic one.

        Parameters
        ----------
        scale : int
            Samples per pixel along each axis (the sample grid's scale).

        Returns
        -------
        float
        """
        half = 0.5 * self.height * scale
        if self.ortho is None:
            return half / math.tan(math.radians(float(self.fov or DEFAULT_FOV)) / 2.0)
        return half / self.ortho

    @property
    def world_to_eye(self) -> NDArray[np.float64]:
        """(3, 3) rotation whose rows are right, up and -forward.

        It takes world vectors to the eye space of OpenGL and of
        :func:`envmap.sphere_map_uv` (x right, y up, looking along -z).
        """
        return np.stack([self.right, self.up, -self.forward])

    def with_resolution(self, resolution: tuple[int, int]) -> Camera:
        """The same view at another image resolution.

        Parameters
        ----------
        resolution : (width, height)

        Returns
        -------
        Camera
        """
        width, height = check_resolution(resolution)
        return replace(self, width=width, height=height)

    def with_size(self, size: tuple[int, int]) -> Camera:
        """Deprecated name of :meth:`with_resolution`.

        Parameters
        ----------
        size : (width, height)

        Returns
        -------
        Camera
        """
        warnings.warn("`Camera.with_size` is deprecated; use `Camera.with_resolution`",
                      DeprecationWarning, stacklevel=2)
        return self.with_resolution(size)

    def rotated(self, angle: float, centre: ArrayLike, axis: ArrayLike = (0.0, 1.0, 0.0)) -> Camera:
        """The camera turned by ``angle`` degrees about a line (right-hand rule).

        Used for turntables: the eye orbits ``centre`` about ``axis`` and the
        frame turns with it.

        Parameters
        ----------
        angle : float
            Degrees.
        centre, axis : (3,) array_like
            A point on the line, and its direction.

        Returns
        -------
        Camera
        """
        centre = _vector(centre, "centre")
        axis = _unit(_vector(axis, "axis"), "axis")
        rotation = _axis_rotation(axis, math.radians(angle))
        return replace(
            self,
            eye=centre + rotation @ (self.eye - centre),
            forward=rotation @ self.forward,
            right=rotation @ self.right,
            up=rotation @ self.up,
        )

    # --- rays and projection (NumPy, for tests and analysis) -------------------

    def rays(self, x: ArrayLike, y: ArrayLike, scale: int = 1):
        """Rays through pixel coordinates of an image ``scale`` times larger.

        Parameters
        ----------
        x, y : (...) array_like
            Pixel coordinates (column, row); pixel centres are at ``i + 0.5``.
        scale : int
            Sub-sample grid factor (coordinates on a ``W scale x H scale`` grid).

        Returns
        -------
        origins : (..., 3) float64
        directions : (..., 3) float64
            Unit directions.
        """
        x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
        f = self.focal(scale)
        a = (x - 0.5 * self.width * scale) / f
        b = (0.5 * self.height * scale - y) / f
        offset = a[..., None] * self.right + b[..., None] * self.up           # (..., 3)
        if self.perspective:
            directions = self.forward + offset
            directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
            origins = np.broadcast_to(self.eye, directions.shape).copy()
        else:
            origins = self.eye + offset
            directions = np.broadcast_to(self.forward, origins.shape).copy()
        return origins, directions

    def project(self, points: ArrayLike, scale: int = 1):
        """Pixel coordinates (column, row) and depth along ``forward`` of points.

        Parameters
        ----------
        points : (..., 3) array_like of float
        scale : int
            Project onto the image ``scale`` times larger (the sample grid).

        Returns
        -------
        xy : (..., 2) float64
            Pixel coordinates; NaN for points not in front of a perspective eye.
        depth : (...) float64
            Distance in front of the eye plane.
        """
        points = np.asarray(points, np.float64)
        rel = points - self.eye
        depth = rel @ self.forward
        a, b = rel @ self.right, rel @ self.up
        f = self.focal(scale)
        if self.perspective:
            with np.errstate(divide="ignore", invalid="ignore"):
                a = np.where(depth > 0, a / depth, np.nan)
                b = np.where(depth > 0, b / depth, np.nan)
        x = 0.5 * self.width * scale + f * a
        y = 0.5 * self.height * scale - f * b
        return np.stack([x, y], axis=-1), depth

    def __repr__(self) -> str:
        kind = f"fov={self.fov:g}" if self.perspective else f"ortho={self.ortho:g}"
        eye = ", ".join(f"{v:.4g}" for v in self.eye)
        fwd = ", ".join(f"{v:.4g}" for v in self.forward)
        return f"Camera(eye=({eye}), forward=({fwd}), {self.width}x{self.height}, {kind})"


def _fov(fov: float | None) -> float:
    fov = DEFAULT_FOV if fov is None else float(fov)
    if not (math.isfinite(fov) and 0.0 < fov < 180.0):
        raise CameraError(f"`fov` must be between 0 and 180 degrees (exclusive); got {fov!r}")
    return fov


def _resolution(resolution: Sequence[int] | None, size: Sequence[int] | None) -> tuple[int, int]:
    """The checked (width, height) of ``resolution`` or the deprecated ``size`` (with a warning)."""
    if size is not None:
        if resolution is not None:
            raise CameraError("give `resolution` or the deprecated `size`, not both")
        warnings.warn("`size` is deprecated and will be removed in the next release; use "
                      "`resolution=(width, height)`", DeprecationWarning, stacklevel=3)
        resolution = size
    if resolution is None:
        return DEFAULT_RESOLUTION
    try:
        return check_resolution(resolution)
    except ArgumentError as error:
        raise CameraError(str(error)) from None


def _axis_rotation(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    """(3, 3) rotation by ``angle`` radians about a unit axis (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
