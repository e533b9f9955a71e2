"""The ground: a horizontal plane that catches the objects' shadow or mirrors them.

Shadows take the classic two passes. First the objects above the plane are
drawn *from the light* into a texture lying on the plane: every vertex is
carried along the light's direction onto the plane (the oblique projection
of a light at infinity), triangles below the plane having been cut away (the
plane is that pass's far clipping plane, so nothing below it casts), and the
flattened triangles are rasterized by an orthographic camera looking straight
down. A light of angular size is a disk of directions: the texture averages
:data:`SHADOW_SAMPLES` such passes over the disk, so the penumbra widens with
the distance between the occluder and the ground, as a real sun's does. Then
the plane is drawn with that texture taking the light's share out of the
ground's irradiance.

The mirror (see :mod:`envmap.lookdev.frame`) renders the objects reflected
in the plane (clipped to its front side) and blends them with the ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..errors import RenderError
from ..render.camera import Camera
from ..render.mesh import Mesh
from ..render.raster import triangle_ids
from .geometry import Part

__all__ = ["GROUND_MODES", "Ground", "ShadowMap", "Card", "shadow_map", "light_disk",
           "SHADOW_SAMPLES", "SHADOW_SIZE"]

F64 = NDArray[np.float64]

GROUND_MODES: dict[str, tuple[bool, bool]] = {
    "none": (False, False),
    "shadow": (True, False),
    "mirror": (False, True),
    "shadow+mirror": (True, True),
}
"""``--ground`` modes: (catches the shadow, mirrors the objects)."""

SHADOW_SAMPLES = 16
"""Directions over the light's disk averaged into the shadow texture."""

SHADOW_SIZE = 512
"""Edge of the shadow texture in texels."""

SHADOW_SUPERSAMPLE = 2
"""k x k raster samples per shadow texel (the texel keeps their mean)."""

LOWEST_LIGHT = math.radians(2.0)
"""Lights lower than this elevation cast no shadow (it would reach past the ground's horizon)."""


@dataclass(frozen=True)
class Ground:
    """A horizontal ground plane.

    Attributes
    ----------
    mode : str
        A key of :data:`GROUND_MODES`.
    height : float or None
        Its height (world y); None puts it at the objects' lowest point.
    colour : (3,) float
        Linear albedo (multiplies ``texture``).
    texture : str or None
        Colour texture, mapped by world position: u = x, v = -z (one repeat
        per world unit before ``texture_matrix``).
    texture_matrix : (4, 4) float64 or None
    wrap : str
        ``repeat``, ``clamp`` or ``mirror``.
    reflectance : float
        How much of the mirror image the ground shows (0..1); the rest is its
        own diffuse colour.
    shadow_strength : float or None
        The fraction of the ground's light the shadow takes away; None
        derives it from the light (its share of the irradiance on the ground).
    """

    mode: str = "none"
    height: float | None = None
    colour: tuple[float, float, float] = (0.5, 0.5, 0.5)
    texture: str | None = None
    texture_matrix: F64 | None = None
    wrap: str = "repeat"
    reflectance: float = 0.5
    shadow_strength: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in GROUND_MODES:
            raise RenderError(f"`ground` must be one of {', '.join(GROUND_MODES)}; got {self.mode!r}")
        if not 0.0 <= float(self.reflectance) <= 1.0:
            raise RenderError(f"the ground's reflectance must be between 0 and 1; "
                              f"got {self.reflectance!r}")
        if self.shadow_strength is not None and not 0.0 <= float(self.shadow_strength) <= 1.0:
            raise RenderError(f"the shadow strength must be between 0 and 1; "
                              f"got {self.shadow_strength!r}")
        if self.height is not None and not math.isfinite(float(self.height)):
            raise RenderError(f"the ground height must be a finite number; got {self.height!r}")

    @property
    def shadow(self) -> bool:
        """Whether the ground catches the objects' shadow."""
        return GROUND_MODES[self.mode][0]

    @property
    def mirror(self) -> bool:
        """Whether the ground mirrors the objects."""
        return GROUND_MODES[self.mode][1]

    @property
    def visible(self) -> bool:
        """Whether there is a ground at all."""
        return self.mode != "none"


def light_disk(direction: F64, angular_radius: float, count: int = SHADOW_SAMPLES) -> F64:
    """``count`` unit directions spread evenly over a light's disk (a Vogel spiral).

    Parameters
    ----------
    direction : (3,) float64
        Unit vector towards the light's centre.
    angular_radius : float
        Radians; 0 gives ``count`` copies of ``direction``.
    count : int

    Returns
    -------
    (count, 3) float64
    """
    direction = np.asarray(direction, np.float64)
    direction = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = np.cross(direction, helper)
    a /= np.linalg.norm(a)
    b = np.cross(direction, a)
    i = np.arange(count) + 0.5
    # equal areas of the cap: 1 - cos(theta) uniform in [0, 1 - cos(radius)]
    theta = np.arccos(1.0 - (i / count) * (1.0 - math.cos(angular_radius)))
    phi = np.arange(count) * math.pi * (3.0 - math.sqrt(5.0))
    dirs = (np.cos(theta)[:, None] * direction
            + (np.sin(theta) * np.cos(phi))[:, None] * a
            + (np.sin(theta) * np.sin(phi))[:, None] * b)
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


@dataclass(frozen=True, eq=False)
class ShadowMap:
    """The fraction of the light each point of the ground does not see.

    Attributes
    ----------
    occlusion : (S, S) float32
        Row i, column j covers x = x0 + (j + 0.5) texel, z = z0 + (i + 0.5) texel.
    x0, z0 : float
        The texture's corner with the smallest x and z.
    texel : float
        World units per texel.
    """

    occlusion: NDArray[np.float32]
    x0: float
    z0: float
    texel: float

    @cached_property
    def padded(self) -> NDArray[np.float32]:
        """The occlusion with a border of zeros (no shadow outside the texture)."""
        return np.pad(self.occlusion, 1)

    def lookup(self, x: F64, z: F64) -> NDArray[np.float32]:
        """Bilinear occlusion at ground points (0 outside the texture).

        Parameters
        ----------
        x, z : (N,) float64

        Returns
        -------
        (N,) float32
        """
        size = self.occlusion.shape[0]
        fx = (np.asarray(x) - self.x0) / self.texel + 0.5      # in the padded texture
        fz = (np.asarray(z) - self.z0) / self.texel + 0.5
        fx = np.clip(fx, 0.0, size + 1.0)
        fz = np.clip(fz, 0.0, size + 1.0)
        j0 = np.minimum(fx.astype(np.int64), size)
        i0 = np.minimum(fz.astype(np.int64), size)
        wx = (fx - j0).astype(np.float32)
        wz = (fz - i0).astype(np.float32)
        padded = self.padded
        top = padded[i0, j0] * (1 - wx) + padded[i0, j0 + 1] * wx
        bottom = padded[i0 + 1, j0] * (1 - wx) + padded[i0 + 1, j0 + 1] * wx
        return (top * (1 - wz) + bottom * wz).astype(np.float32)


def _flatten(vertices: F64, direction: F64, height: float) -> F64:
    """Vertices carried along ``-direction`` (away from the light) onto y = ``height``."""
    flat = vertices - direction * ((vertices[:, 1] - height) / direction[1])[:, None]
    flat[:, 1] = height
    return flat


@dataclass(frozen=True, eq=False)
class Card:
    """A cut-out rectangle casting a shadow (a billboard, turned to face the light).

    Attributes
    ----------
    origin, across, along, normal : (3,) float64
        Bottom-left corner, the edges along texture u and v, the unit normal.
    opaque : callable
        ``opaque(uv)``: (N, 2) texture coordinates -> (N,) bool, where the
        picture is solid.
    """

    origin: F64
    across: F64
    along: F64
    normal: F64
    opaque: Callable[[F64], NDArray[np.bool_]]

    @property
    def corners(self) -> F64:
        """(4, 3) corners."""
        return np.array([self.origin, self.origin + self.across, self.origin + self.along,
                         self.origin + self.across + self.along])


def _card_occlusion(card: Card, direction: F64, height: float, x0: float, z0: float,
                    texel: float, size: int, occlusion: F64) -> None:
    """Mark in ``occlusion`` (S, S) the texels whose way to the light ``card`` blocks."""
    corners = card.corners
    if np.all(corners[:, 1] <= height):
        return
    flat = _flatten(np.maximum(corners, [[-np.inf, height, -np.inf]]), direction, height)
    j0, i0 = (np.floor((flat[:, [0, 2]].min(axis=0) - (x0, z0)) / texel)).astype(int)
    j1, i1 = (np.ceil((flat[:, [0, 2]].max(axis=0) - (x0, z0)) / texel)).astype(int)
    j0, i0, j1, i1 = max(j0, 0), max(i0, 0), min(j1 + 1, size), min(i1 + 1, size)
    if j0 >= j1 or i0 >= i1:
        return
    cols, rows = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
    points = np.stack([x0 + (cols.ravel() + 0.5) * texel, np.full(cols.size, height),
                       z0 + (rows.ravel() + 0.5) * texel], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((card.origin - points) @ card.normal) / float(direction @ card.normal)
    hit = points + t[:, None] * direction - card.origin
    uv = np.stack([hit @ card.across / float(card.across @ card.across),
                   hit @ card.along / float(card.along @ card.along)], axis=1)
    inside = (t > 0) & np.all((uv >= 0) & (uv <= 1), axis=1)
    blocked = np.zeros(len(points), bool)
    if inside.any():
        blocked[inside] = card.opaque(uv[inside])
    block = occlusion[i0:i1, j0:j1]
    np.maximum(block, blocked.reshape(block.shape), out=block)


def _flat_mesh(vertices: F64, faces: NDArray[np.int64], normals: F64,
               used: NDArray[np.int64]) -> Mesh:
    """The flattened casters as a Mesh for the raster pass, without :meth:`Mesh.from_arrays`.

    Its cleaning (degenerate faces, windings, normals) is not needed here:
    faces edge-on to the light were left out, both windings are drawn, and
    normals are not read; only the unit frame is made (box centre, sphere
    radius) from the vertices ``used`` by the casters' faces, which the
    rasterizer works in.
    """
    points = vertices[used]
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    radius = max(float(np.max(np.linalg.norm(points - centre, axis=1))), 1e-300)
    return Mesh(vertices, faces, normals, (vertices - centre) / radius, 1.0, centre, radius,
                True, "shadow pass")


def _coverage(ids: NDArray[np.int32], size: int, k: int) -> F64:
    """(size, size) fraction of each texel's k x k raster samples that a triangle covers.

    The k rows of a texel are added first (whole rows at once), then the k
    columns by strided slices: NumPy's reduction over a short innermost axis
    costs ten times as much.
    """
    rows = (ids >= 0).view(np.uint8).reshape(size, k, size * k).sum(axis=1, dtype=np.uint16)
    counts = rows[:, 0::k].copy()
    for j in range(1, k):
        counts += rows[:, j::k]
    return counts / float(k * k)


def shadow_map(parts: Sequence[Part], height: float, directions: F64, *,
               size: int = SHADOW_SIZE, cards: Sequence[Card] = ()) -> ShadowMap | None:
    """The shadow texture of ``parts`` (already cut to y >= ``height``) and ``cards`` on the ground.

    Parameters
    ----------
    parts : sequence of Part
        The casters, above the plane.
    height : float
        The ground's y.
    directions : (M, 3) float64
        Unit directions towards the light (:func:`light_disk`).
    size : int
        Texture edge in texels.
    cards : sequence of Card
        Cut-out casters (billboards facing the light), tested texel by texel.

    Returns
    -------
    ShadowMap or None
        None when nothing casts (no parts, or the light is at or below the horizon).
    """
    directions = np.asarray(directions, np.float64)
    if (not parts and not cards) or np.any(directions[:, 1] <= math.sin(LOWEST_LIGHT)):
        return None
    clouds = [p.vertices[np.unique(p.faces)] for p in parts]
    clouds += [np.maximum(c.corners, [[-np.inf, height, -np.inf]]) for c in cards]
    points = np.concatenate(clouds)
    flats = [_flatten(points, d, height) for d in directions]
    low = np.min([f.min(axis=0) for f in flats], axis=0)
    high = np.max([f.max(axis=0) for f in flats], axis=0)
    extent = max(float(high[0] - low[0]), float(high[2] - low[2]), 1e-9)
    texel = extent * (1.0 + 4.0 / size) / size           # two texels of margin each side
    centre_x, centre_z = 0.5 * (low[0] + high[0]), 0.5 * (low[2] + high[2])
    half = 0.5 * texel * size
    x0, z0 = centre_x - half, centre_z - half
    # looking straight down with image up = -z: column j -> +x, row i -> +z
    camera = Camera(np.array([centre_x, height + extent + 1.0, centre_z]),
                    np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0]),
                    np.array([0.0, 0.0, -1.0]), size, size, None, half)
    k = SHADOW_SUPERSAMPLE
    vertices = faces = up = None
    if parts:
        vertices = np.concatenate([p.vertices for p in parts])
        offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
        faces = np.concatenate([p.faces + offsets[i] for i, p in enumerate(parts)])
        up = np.zeros_like(vertices)
        up[:, 1] = 1.0
        used = np.unique(faces)
    occlusion = np.zeros((size, size), np.float64)
    for direction in directions:
        this = np.zeros((size, size), np.float64)
        if vertices is not None and faces is not None and up is not None:
            flat = _flatten(vertices, direction, height)
            area = np.cross(flat[faces[:, 1]] - flat[faces[:, 0]],
                            flat[faces[:, 2]] - flat[faces[:, 0]])
            keep = np.abs(area[:, 1]) > 1e-18 * extent * extent    # edge-on to the light: nothing
            if keep.any():
                ids = triangle_ids(_flat_mesh(flat, faces[keep], up, used), camera, k)
                this += _coverage(ids, size, k)
        for card in cards:
            _card_occlusion(card, direction, height, x0, z0, texel, size, this)
        occlusion += this
    occlusion /= len(directions)
    return ShadowMap(occlusion.astype(np.float32), x0, z0, texel)
