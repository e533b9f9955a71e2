"""An independent ray trace of a perfect mirror sphere.

This module is ground truth for the mirror-ball projection, so it shares no
code and no closed-form formula with ``envmap.projections``: it shoots camera
rays, intersects them with a sphere by solving the quadratic, and reflects
them about the surface normal. Tests compare the projection code with it.

Geometry (envmap frame, +Y up)::

              +Y (image up)
               |
        +------+------+   image plane z = +10, the square [-1, 1] x [-1, 1]
        |    .-'-.    |   row 0 at the top, pixel centres at (i + 0.5) / size
        |   /     \\   |
        |  |   o---|--+-> +X (image right)
        |   \\     /   |   unit sphere at the origin, inscribed in the square
        |    '-.-'    |
        +-------------+   rays travel along -Z, towards the sphere

The camera is orthographic, on the +Z axis, looking towards -Z. A ray through
image-plane point (x, y) starts at (x, y, +10) with direction w = (0, 0, -1).

Public names
------------
:func:`render_mirror_sphere`
    Trace an image of a mirror sphere reflecting a scene.
:func:`trace_orthographic_rays`
    The per-ray geometry (hit point, normal, reflected direction).
:func:`intersect_unit_sphere`, :func:`reflect`
    The two geometric steps.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CAMERA_DISTANCE",
    "VIEW_DIRECTION",
    "Scene",
    "SphereHits",
    "MirrorSphereImage",
    "intersect_unit_sphere",
    "reflect",
    "trace_orthographic_rays",
    "render_mirror_sphere",
]

CAMERA_DISTANCE = 10.0
"""z of the image plane the orthographic rays start from."""

VIEW_DIRECTION = (0.0, 0.0, -1.0)
"""Direction w of every camera ray."""

Scene = Callable[[NDArray[np.float64]], ArrayLike]
"""A scene: unit directions (N, 3) float64 in, radiance (N, 3) out."""


class SphereHits(NamedTuple):
    """Where orthographic camera rays meet the unit sphere, and where they go next.

    Every field has the shape of the image-plane coordinates it came from,
    plus a trailing axis of 3 for vectors. Entries for rays that miss are 0.

    Attributes
    ----------
    hit : (...) bool ndarray
        The ray meets the sphere (a ray that grazes it counts).
    point : (..., 3) float64 ndarray
        First intersection with the sphere.
    normal : (..., 3) float64 ndarray
        Outward unit normal there (the point, renormalised).
    reflected : (..., 3) float64 ndarray
        Reflected ray direction ``w - 2 (w . n) n``: the direction the mirror
        shows at that pixel.
    """

    hit: NDArray[np.bool_]
    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    reflected: NDArray[np.float64]


class MirrorSphereImage(NamedTuple):
    """A traced image of a mirror sphere.

    Attributes
    ----------
    image : (size, size, 3) float32 ndarray
        Radiance averaged over all k x k sub-pixel rays, misses counting as
        0: the colour premultiplied by `coverage`. Zero outside the disk.
    coverage : (size, size) float32 ndarray
        Fraction of the pixel's sub-pixel rays that hit the sphere (0 or 1
        without supersampling). Use it as the alpha channel.
    """

    image: NDArray[np.float32]
    coverage: NDArray[np.float32]

    @property
    def valid(self) -> NDArray[np.bool_]:
        """(size, size) bool: at least one sub-pixel ray hit the sphere."""
        return self.coverage > 0


def intersect_unit_sphere(
    origins: NDArray[np.float64], direction: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Distance along each ray to its first hit with the unit sphere at the origin.

    Solves ``|o + t w|^2 = 1`` for t, i.e. ``t^2 + 2 b t + c = 0`` with
    ``b = o . w`` and ``c = |o|^2 - 1`` (w is unit length), and keeps the
    smaller root. Two standard precision measures keep grazing rays exact:
    the discriminant ``b^2 - c`` is computed as ``1 - |o - b w|^2`` (one minus
    the squared distance of the ray from the centre) rather than as a
    difference of two large numbers, and the near root is ``c / q`` with
    ``q = -b + sqrt(b^2 - c)``, which avoids cancellation.

    Parameters
    ----------
    origins : (..., 3) float64 ndarray
        Ray origins, outside the sphere.
    direction : (3,) float64 ndarray
        The unit direction shared by all rays.

    Returns
    -------
    t : (...) float64 ndarray
        Distance to the hit; 0 where the ray misses.
    hit : (...) bool ndarray
        The discriminant is non-negative, the origin is outside the sphere and
        the sphere lies ahead of it.
    """
    b = origins @ direction                                                # (...)
    c = np.einsum("...i,...i->...", origins, origins) - 1.0                # (...)
    offset = origins - b[..., None] * direction                   # (..., 3), closest approach
    discriminant = 1.0 - np.einsum("...i,...i->...", offset, offset)  # (...), equals b^2 - c
    # The line meets the sphere, the sphere is ahead, and the origin is outside it.
    hit = (discriminant >= 0.0) & (b < 0.0) & (c > 0.0)
    q = np.where(hit, -b + np.sqrt(np.maximum(discriminant, 0.0)), 1.0)
    t = np.where(hit, c / q, 0.0)
    return t, hit


def reflect(incident: NDArray[np.float64], normal: NDArray[np.float64]) -> NDArray[np.float64]:
    """Mirror reflection ``r = w - 2 (w . n) n`` of directions about unit normals.

    Parameters
    ----------
    incident : (..., 3) or (3,) float64 ndarray
        Incoming direction(s) w, travelling towards the surface.
    normal : (..., 3) float64 ndarray
        Unit surface normal(s) n.

    Returns
    -------
    (..., 3) float64 ndarray
        Reflected direction(s), of the same length as `incident`.
    """
    w_dot_n = np.einsum("...i,...i->...", np.broadcast_to(incident, normal.shape), normal)
    return incident - 2.0 * w_dot_n[..., None] * normal


def trace_orthographic_rays(x: ArrayLike, y: ArrayLike) -> SphereHits:
    """Trace camera rays through image-plane points to the mirror sphere.

    Parameters
    ----------
    x, y : (...) array_like of float
        Image-plane coordinates; the sphere's silhouette is the unit disk.
        x grows to the image right (+X), y to the image top (+Y).

    Returns
    -------
    SphereHits
        Hit mask, hit points, normals and reflected directions.

    Examples
    --------
    >>> trace_orthographic_rays(0.0, 0.0).reflected  # the centre looks back at the camera
    array([0., 0., 1.])
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    origins = np.stack([x, y, np.full_like(x, CAMERA_DISTANCE)], axis=-1)  # (..., 3)
    view = np.asarray(VIEW_DIRECTION, dtype=np.float64)
    t, hit = intersect_unit_sphere(origins, view)

    point = origins + t[..., None] * view                                  # (..., 3)
    length = np.sqrt(np.einsum("...i,...i->...", point, point))[..., None]
    normal = np.divide(point, length, out=np.zeros_like(point), where=hit[..., None])
    reflected = np.where(hit[..., None], reflect(view, normal), 0.0)
    point = np.where(hit[..., None], point, 0.0)
    return SphereHits(hit=hit, point=point, normal=normal, reflected=reflected)


def render_mirror_sphere(scene: Scene, size: int, *, supersample: int = 1) -> MirrorSphereImage:
    """Ray-trace a perfect mirror sphere reflecting `scene`, as a mirror-ball image.

    Orthographic camera on +Z looking towards -Z; image right is +X, image up
    is +Y, row 0 is the top. The square image frames the unit sphere exactly:
    pixel (column i, row j) covers ``x in 2 [i, i + 1] / size - 1`` and
    ``y in 1 - 2 [j, j + 1] / size``. Each pixel is sampled by a k x k grid of
    rays at the centres of its k x k sub-squares (k = `supersample`; k = 1 is
    the pixel centre ``(i + 0.5) / size``). A ray that hits takes
    ``scene(r)`` at its reflected direction r; a miss contributes 0.

    Parameters
    ----------
    scene : callable
        Maps unit directions (N, 3) float64 to radiance (N, 3); called once
        per sub-pixel offset, with the hitting rays only.
    size : int
        Width and height of the image, in pixels.
    supersample : int, optional
        k, the number of rays per pixel along each axis.

    Returns
    -------
    MirrorSphereImage
        ``image`` (size, size, 3) float32, the mean over all k x k rays (so
        premultiplied by coverage, 0 outside the disk), and ``coverage``
        (size, size) float32, the fraction of rays that hit.

    Raises
    ------
    ValueError
        If `size` or `supersample` is not a positive integer, or `scene`
        returns an array of the wrong shape.

    Examples
    --------
    >>> import numpy as np
    >>> white = lambda dirs: np.ones_like(dirs)
    >>> traced = render_mirror_sphere(white, 4)
    >>> traced.coverage
    array([[0., 1., 1., 0.],
           [1., 1., 1., 1.],
           [1., 1., 1., 1.],
           [0., 1., 1., 0.]], dtype=float32)
    """
    for name, value in (("size", size), ("supersample", supersample)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"`{name}` must be a positive integer; got {value!r}")

    image = np.zeros((size, size, 3), dtype=np.float64)
    hits = np.zeros((size, size), dtype=np.int64)
    pixel = np.arange(size, dtype=np.float64)
    for sub_row in range(supersample):
        for sub_col in range(supersample):
            # Image-plane coordinates of this sub-pixel ray in every pixel.
            x = 2.0 * (pixel + (sub_col + 0.5) / supersample) / size - 1.0          # (size,)
            y = 1.0 - 2.0 * (pixel + (sub_row + 0.5) / supersample) / size          # (size,)
            rays = trace_orthographic_rays(x[None, :], y[:, None])                  # (size, size)
            radiance = np.asarray(scene(rays.reflected[rays.hit]), dtype=np.float64)
            if radiance.shape != (int(rays.hit.sum()), 3):
                raise ValueError(
                    f"`scene` must return radiance of shape (N, 3) for N directions; "
                    f"got {radiance.shape} for N = {int(rays.hit.sum())}"
                )
            image[rays.hit] += radiance
            hits += rays.hit

    samples = supersample * supersample
    return MirrorSphereImage(
        image=(image / samples).astype(np.float32),
        coverage=(hits / samples).astype(np.float32),
    )
