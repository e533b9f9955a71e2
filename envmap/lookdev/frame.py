"""Drawing a look-development frame: every sample's nearest surface, shaded, box-filtered.

:func:`prepare` does once per scene what does not depend on the view: it
reads the meshes, textures and map, finds the light, builds the lighting
for the roughness values present. The shadow texture and the mirrored
geometry are built on first need (the first view that shows ground) and
kept, so a turntable pays for them once.

:func:`draw` then, for one camera:

1. intersects every sample's ray with the meshes (one raster pass,
   :func:`envmap.lookdev.geometry.surface_hits`), the billboards and the
   ground plane, keeping the nearest;
2. shades mesh points with their materials
   (:func:`envmap.lookdev.materials.shade`), billboards with their texture
   under the irradiance, the ground with its colour less the light the
   shadow texture says it misses, blended with the mirror pass;
3. averages each pixel's k x k samples.

The mirror pass draws the objects reflected in the ground plane (cut to
the plane's front side) from the same camera, which is the scene seen from
the mirrored viewpoint; it runs only when ground is on screen.
"""

from __future__ import annotations

import math
import time
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..environment import EnvironmentMap
from ..errors import RenderError
from ..render.camera import DEFAULT_ORBIT, Camera
from ..render.options import (
    BACKGROUND_COLOUR,
    BACKGROUND_ENV,
    BACKGROUND_TRANSPARENT,
    check_resolution,
    check_supersample,
)
from ..render.renderer import RenderResult, as_environment, checked_environment, parse_background
from .billboard import ALPHA_CUTOFF, Billboard, billboard_frame, intersect_billboard
from .geometry import (
    Geometry,
    Part,
    Rays,
    SurfaceHits,
    camera_parameters,
    clip_above,
    merge,
    mirrored,
    sample_rays,
    surface_hits,
)
from .ground import Card, ShadowMap, light_disk, shadow_map
from .lighting import Lighting
from .materials import Material, shade
from .scene import Scene, SceneObject
from .texture import Texture, load_texture, sample, transform_uv

__all__ = ["Prepared", "prepare", "prepared_scene", "draw", "render_scene", "scene_camera",
           "SceneLight", "check_frame_memory", "view_resolution", "VIEW_OPTIONS",
           "DEFAULT_SHADOW_STRENGTH", "DEFAULT_LIGHT_RADIUS", "BYTES_PER_SAMPLE"]

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]

DEFAULT_SHADOW_STRENGTH = 0.5
"""The fraction of the ground's light a shadow takes when the map has no dominant light."""

DEFAULT_LIGHT_RADIUS = math.radians(1.0)
"""Angular radius of a light given only by its direction (``--light``) on a map without one."""

MIRROR_MATERIAL = Material.parse("mirror")
"""What an object without a material of its own is."""

BYTES_PER_SAMPLE = 640
"""Peak bytes a frame holds per camera sample (rays, hits, colours and their temporaries),
from above: tracemalloc measured 322 on samples/scene.toml (billboards, a textured ground:
every sample's ray is kept) and 148 on the knot on a shadow and mirror ground; the rest is
room for views where meshes cover every sample."""

VIEW_OPTIONS = ("resolution", "eye", "target", "up", "orbit", "fov", "ortho")
"""Options of :func:`scene_camera` (with ``supersample`` and ``background``, a frame's view)."""

SURFACE_NONE, SURFACE_MESH, SURFACE_BILLBOARD, SURFACE_GROUND = 0, 1, 2, 3
"""What each sample sees."""


@dataclass(frozen=True)
class SceneLight:
    """The light that casts the ground's shadow.

    Attributes
    ----------
    direction : (3,) float64
        Unit vector towards it.
    angular_radius : float
        Radians.
    irradiance : (3,) float64 or None
        What a surface facing it receives from it (None: unknown, the
        shadow takes :data:`DEFAULT_SHADOW_STRENGTH`).
    """

    direction: F64
    angular_radius: float
    irradiance: F64 | None


@dataclass(eq=False)
class Prepared:
    """A scene made ready to draw (see :func:`prepare`)."""

    scene: Scene
    env: EnvironmentMap
    parts: list[Part]
    materials: list[Material]
    textures: list[dict[str, Texture]]
    geometry: Geometry | None
    lighting: Lighting
    ground_height: float
    ground_texture: Texture | None
    boards: list[tuple[Billboard, Texture]]
    light: SceneLight | None
    centre: F64
    radius: float
    timings: dict[str, float] = field(default_factory=dict)
    _shadow: ShadowMap | None = None
    _shadow_done: bool = False
    _mirror: Geometry | None = None
    _mirror_done: bool = False

    def shadow(self) -> ShadowMap | None:
        """The ground's shadow texture, built on first use."""
        if not self._shadow_done:
            tick = time.perf_counter()
            casters = [c for c in (clip_above(p, self.ground_height) for p in self.parts)
                       if c is not None]
            if self.light is not None and (casters or self.boards):
                directions = light_disk(self.light.direction, self.light.angular_radius)
                far = self.light.direction * (1e6 * max(self.radius, 1.0))
                cards = []
                for board, texture in self.boards:
                    # the billboard as the light sees it: turned about its axis to face the light
                    origin, across, along, normal = billboard_frame(
                        board, np.asarray(board.position) + far, texture.width / texture.height,
                        self.light.direction)
                    cards.append(Card(origin, across, along, normal, _opaque(texture)))
                self._shadow = shadow_map(casters, self.ground_height, directions, cards=cards)
            self._shadow_done = True
            self.timings["shadow"] = time.perf_counter() - tick
        return self._shadow

    def mirror_geometry(self) -> Geometry | None:
        """The objects reflected in the ground (cut to its front side), built on first use."""
        if not self._mirror_done:
            tick = time.perf_counter()
            reflected = []
            for index, part in enumerate(self.parts):
                cut = clip_above(part, self.ground_height)
                reflected.append(mirrored(cut, self.ground_height) if cut is not None
                                 else _empty_part())
                del index
            if any(len(p.faces) for p in reflected):
                needs_tangents = any("normal" in t for t in self.textures)
                self._mirror = _merge_nonempty(reflected, needs_tangents, "mirror pass")
            self._mirror_done = True
            self.timings["mirror"] = time.perf_counter() - tick
        return self._mirror


def _opaque(texture: Texture) -> Any:
    """``opaque(uv)``: where a cut-out texture is solid (alpha at least :data:`ALPHA_CUTOFF`)."""
    def opaque(uv: F64) -> NDArray[np.bool_]:
        if texture.channels < 4:
            return np.ones(len(uv), bool)
        zero = np.zeros_like(uv)
        return sample(texture, uv, zero, zero, "clamp")[:, 3] >= ALPHA_CUTOFF
    return opaque


def _empty_part() -> Part:
    return Part(np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 3)), None)


def _merge_nonempty(parts: list[Part], tangents: bool, source: str) -> Geometry:
    """:func:`merge` that keeps object indices when some parts are empty."""
    keep = [i for i, p in enumerate(parts) if len(p.faces)]
    geometry = merge([parts[i] for i in keep], tangents=tangents, source=source)
    remap = np.asarray(keep, np.int32)
    return Geometry(geometry.mesh, geometry.texcoords, remap[geometry.face_object], geometry.tangents)


# --- preparing a scene ------------------------------------------------------------------


def _load_object(item: SceneObject, cache: dict[tuple[str, bool], Texture]
                 ) -> tuple[Part, Material, dict[str, Texture]]:
    from .assets import load_asset

    asset = load_asset(item.mesh)
    matrix = np.asarray(item.transform, np.float64)
    linear = matrix[:3, :3]
    vertices = asset.vertices @ linear.T + matrix[:3, 3]
    normals = asset.normals @ np.linalg.inv(linear)          # inverse transpose, as rows
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    faces = asset.faces if np.linalg.det(linear) > 0 else asset.faces[:, [0, 2, 1]]
    material = item.material or asset.material or MIRROR_MATERIAL
    textures = dict(asset.textures) if item.material is None else {}
    for slot, path in material.textures.items():
        textures[slot] = _cached_texture(cache, path, slot == "base")
    if textures and asset.texcoords is None:
        raise RenderError(f"{asset.source}: the mesh has no texture coordinates, so it cannot "
                          f"take the texture(s) {', '.join(sorted(textures))}")
    return Part(vertices, faces, normals, asset.texcoords), material, textures


def _cached_texture(cache: dict[tuple[str, bool], Texture], path: str, colour: bool) -> Texture:
    """A texture read once per scene, however many objects use it."""
    key = (str(path), colour)
    if key not in cache:
        cache[key] = load_texture(path, colour=colour)
    return cache[key]


def _scene_light(scene: Scene, env: EnvironmentMap) -> SceneLight | None:
    from ..ibl.lights import dominant_light

    found = dominant_light(env)
    if scene.light is not None:
        direction = np.asarray(scene.light, np.float64)
        direction = direction / np.linalg.norm(direction)
        if found is None:
            return SceneLight(direction, DEFAULT_LIGHT_RADIUS, None)
        return SceneLight(direction, float(found.angular_radius), np.asarray(found.irradiance))
    if found is None:
        return None
    return SceneLight(np.asarray(found.direction, np.float64), float(found.angular_radius),
                      np.asarray(found.irradiance, np.float64))


def prepare(scene: Scene) -> Prepared:
    """Make a scene ready to draw: meshes, textures, map, light and lighting.

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Prepared

    Raises
    ------
    EnvmapError
        (subclasses) for files that cannot be read and options that do not fit.
    """
    tick = time.perf_counter()
    if not scene.objects and not scene.billboards:
        raise RenderError(f"{scene.source or 'the scene'}: the scene has nothing to show; add "
                          "a mesh (SceneObject) or a billboard")
    env = checked_environment(as_environment(scene.environment, scene.layout))
    cache: dict[tuple[str, bool], Texture] = {}
    loaded = [_load_object(item, cache) for item in scene.objects]
    parts = [p for p, _, _ in loaded]
    materials = [m for _, m, _ in loaded]
    textures = [t for _, _, t in loaded]
    geometry = None
    if parts:
        geometry = merge(parts, tangents=any("normal" in t for t in textures))
    boards = [(b, _cached_texture(cache, b.image, True)) for b in scene.billboards]
    points = [p.vertices for p in parts]
    for board, texture in boards:
        aspect = texture.width / texture.height
        width = board.width if board.width is not None else board.height * aspect
        axis = np.asarray(board.axis, np.float64) / np.linalg.norm(board.axis)
        base = np.asarray(board.position, np.float64)
        points.append(np.array([base - 0.5 * width * np.array([1.0, 0, 0]),
                                base + 0.5 * width * np.array([1.0, 0, 0]),
                                base - 0.5 * width * np.array([0, 0, 1.0]),
                                base + 0.5 * width * np.array([0, 0, 1.0]),
                                base + board.height * axis]))
    cloud = np.concatenate(points)
    low, high = cloud.min(axis=0), cloud.max(axis=0)
    centre = 0.5 * (low + high)
    radius = max(float(np.max(np.linalg.norm(cloud - centre, axis=1))), 1e-9)
    ground = scene.ground
    height = float(low[1]) if ground.height is None else float(ground.height)
    ground_texture = _cached_texture(cache, ground.texture, True) if ground.texture else None
    light = _scene_light(scene, env) if ground.shadow else None
    ggx = [i for i, m in enumerate(materials) if m.entry.specular == "ggx"]
    textured = [i for i in ggx if "roughness" in textures[i]]
    roughness = sorted({float(materials[i].roughness or 0.0) for i in ggx if i not in textured})
    needs_irradiance = (any(m.needs_irradiance for m in materials) or ground.visible
                        or bool(boards))
    lighting = Lighting.prepare(env, roughness, textured_roughness=bool(textured),
                                needs_irradiance=needs_irradiance)
    prepared = Prepared(scene, env, parts, materials, textures, geometry, lighting, height,
                        ground_texture, boards, light, centre, radius)
    prepared.timings["prepare"] = time.perf_counter() - tick
    return prepared


# --- cameras -------------------------------------------------------------------------------


def scene_camera(prepared: Prepared, *, resolution: Sequence[int] | None = None,
                 eye: ArrayLike | None = None, target: ArrayLike | None = None,
                 up: ArrayLike | None = None, orbit: Sequence[float] | None = None,
                 fov: float | None = None, ortho: float | None = None) -> tuple[Camera, F64]:
    """The view of a scene, and the point a turntable turns about.

    Options default to the scene's ``[camera]`` table; with no position at
    all the camera frames the scene's bounding sphere from
    :data:`envmap.render.camera.DEFAULT_ORBIT`.

    Parameters
    ----------
    prepared : Prepared
    resolution, eye, target, up, orbit, fov, ortho
        As for :func:`envmap.render.render` (world units).

    Returns
    -------
    camera : Camera
    centre : (3,) float64
    """
    defaults = prepared.scene.camera
    given_position = eye is not None or orbit is not None
    if not given_position:
        eye = defaults.get("eye") if eye is None else eye
        orbit = defaults.get("orbit") if orbit is None else orbit
        target = defaults.get("target") if target is None else target
        up = defaults.get("up") if up is None else up
    resolution = check_resolution(resolution or defaults.get("resolution") or (512, 512))
    fov = fov if fov is not None else defaults.get("fov")
    ortho = ortho if ortho is not None else defaults.get("ortho")
    if eye is not None and orbit is not None:
        raise RenderError("give either an eye position (eye, target, up) or an orbit, not both")
    if eye is not None:
        if target is None:
            raise RenderError("an eye position needs a target to look at (target=X,Y,Z)")
        camera = Camera.look_at(eye, target, (0.0, 1.0, 0.0) if up is None else up,
                                resolution=resolution, fov=fov, ortho=ortho)
        return camera, np.asarray(target, np.float64)
    centre = prepared.centre if target is None else np.asarray(target, np.float64)
    radius = prepared.radius if target is None else max(
        prepared.radius + float(np.linalg.norm(centre - prepared.centre)), 1e-9)
    azimuth, elevation = DEFAULT_ORBIT
    distance = None
    if orbit is not None:
        values = [float(v) for v in orbit]
        if len(values) not in (2, 3):
            raise RenderError(f"`orbit` must be (azimuth, elevation[, distance]); got {orbit!r}")
        azimuth, elevation = values[0], values[1]
        distance = values[2] if len(values) == 3 else None
    camera = Camera.frame(centre, radius, azimuth=azimuth, elevation=elevation, distance=distance,
                          resolution=resolution, fov=fov, ortho=ortho)
    return camera, centre


# --- drawing -------------------------------------------------------------------------------


@dataclass
class _Samples:
    """Per-sample state of one frame."""

    origins: F64
    directions: F64
    t: F64
    surface: NDArray[np.int8]
    colour: F32
    alpha: F32


def _reflect_y(vectors: F64, height: float | None = None) -> F64:
    """Vectors (or, with ``height``, points) reflected in the horizontal plane."""
    out = np.array(vectors, np.float64, copy=True)
    out[..., 1] = -out[..., 1] if height is None else 2.0 * height - out[..., 1]
    return out


def _texture(texture: Texture, uv: F64, dx: F64, dy: F64, matrix: ArrayLike | None,
             wrap: str) -> F32:
    if matrix is not None:
        moved = transform_uv(matrix, uv)
        dx = transform_uv(matrix, uv + dx) - moved
        dy = transform_uv(matrix, uv + dy) - moved
        uv = moved
    return sample(texture, uv, dx, dy, wrap)


def _shade_objects(prepared: Prepared, hits: SurfaceHits, select: NDArray[np.bool_],
                   view: F64, *, reflect: bool = False) -> F32:
    """Colours of the mesh points ``hits[select]`` seen along ``-view``.

    With ``reflect``, the hits are of the mirrored geometry and are shaded as
    the real points they mirror (positions, normals and views reflected back).
    """
    everything = bool(select.all())
    count = len(select) if everything else int(select.sum())
    single = len(prepared.materials) == 1
    out = np.zeros((0 if single else count, 3), np.float32)
    objects = hits.obj if everything else hits.obj[select]
    normal = hits.normal if everything else hits.normal[select]
    if reflect:
        normal = _reflect_y(normal)
        view = _reflect_y(view)
    selected = np.flatnonzero(select)
    for index, material in enumerate(prepared.materials):
        mine = slice(None) if single else objects == index
        where = selected if single else selected[mine]
        if not len(where):
            continue
        textures = prepared.textures[index]
        if textures:
            uv, dx, dy = hits.uv[where], hits.duv_dx[where], hits.duv_dy[where]
        n = normal[mine]
        base: Any = np.asarray(material.base_colour, np.float32)
        roughness: Any = np.float32(material.roughness or 0.0)
        metalness: Any = np.float32(material.metalness or 0.0)
        matrix, wrap = material.texture_matrix, material.wrap
        if "base" in textures:
            texels = _texture(textures["base"], uv, dx, dy, matrix, wrap)
            base = base * texels[:, :3] if texels.shape[1] >= 3 else base * texels[:, :1]
        if "roughness" in textures:
            texels = _texture(textures["roughness"], uv, dx, dy, matrix, wrap)
            roughness = roughness * texels[:, 1 if texels.shape[1] >= 3 else 0]
            if texels.shape[1] >= 3:             # glTF: roughness in G, metalness in B
                metalness = metalness * texels[:, 2]
        count_here = len(where)
        base = np.broadcast_to(base, (count_here, 3))
        roughness = np.broadcast_to(roughness, (count_here,))
        metalness = np.broadcast_to(metalness, (count_here,))
        if "normal" in textures and hits.tangent is not None:
            texels = _texture(textures["normal"], uv, dx, dy, matrix, wrap)[:, :3] * 2.0 - 1.0
            tangent = hits.tangent[where]
            sign = hits.sign[where] if hits.sign is not None else np.ones(len(where))
            if reflect:
                tangent = _reflect_y(tangent)
                sign = -sign
            bitangent = np.cross(n, tangent) * sign[:, None]
            bumped = tangent * texels[:, 0:1] + bitangent * texels[:, 1:2] + n * texels[:, 2:3]
            n = bumped / np.maximum(np.linalg.norm(bumped, axis=1, keepdims=True), 1e-12)
        colour = shade(material, prepared.lighting, n, view[mine], base, roughness, metalness)
        if single:
            return colour
        out[mine] = colour
    return out if len(out) == count else np.zeros((count, 3), np.float32)


class _MirroredRays:
    """The reflected rays of ground samples, and their neighbours' (for texture derivatives).

    A neighbour's reflected ray leaves the point where the neighbouring
    camera ray meets the ground, along that ray reflected in the plane.
    """

    def __init__(self, rays: Rays, ground_index: NDArray[np.int64], height: float) -> None:
        self.rays = rays
        self.ground_index = ground_index
        self.height = height

    def neighbour(self, index: NDArray[np.int64], axis: int) -> tuple[F64, F64]:
        o2, d2 = self.rays.neighbour(self.ground_index[index], axis)
        with np.errstate(divide="ignore", invalid="ignore"):
            points = o2 + ((self.height - o2[:, 1]) / d2[:, 1])[:, None] * d2
        return points, _reflect_y(d2)


def _billboard_pass(prepared: Prepared, origins: F64, directions: F64, eye: F64, backward: F64,
                    t_limit: F64, rays: Rays | _MirroredRays | None) -> tuple[F64, F32]:
    """Nearest cut-out billboard along each ray closer than ``t_limit``: (t, colour)."""
    t_best = np.array(t_limit, np.float64, copy=True)
    colour = np.zeros((len(origins), 3), np.float32)
    hit = np.zeros(len(origins), bool)
    for board, texture in prepared.boards:
        origin, across, along, normal = billboard_frame(board, eye, texture.width / texture.height,
                                                        backward)
        t, uv = intersect_billboard(origin, across, along, normal, origins, directions)
        near = np.flatnonzero(t < t_best)
        if not len(near):
            continue
        if rays is not None:
            derivatives = []
            for axis in (0, 1):
                o2, d2 = rays.neighbour(near, axis)
                with np.errstate(divide="ignore", invalid="ignore"):
                    t2 = ((origin - o2) @ normal) / (d2 @ normal)
                p2 = o2 + t2[:, None] * d2 - origin
                uv2 = np.stack([p2 @ across / float(across @ across),
                                p2 @ along / float(along @ along)], axis=1)
                derivatives.append(np.nan_to_num(uv2 - uv[near]))
        else:
            derivatives = [np.zeros((len(near), 2))] * 2
        texels = sample(texture, uv[near], derivatives[0], derivatives[1], "clamp")
        opaque = texels[:, 3] >= ALPHA_CUTOFF if texels.shape[1] >= 4 else np.ones(len(near), bool)
        near, texels = near[opaque], texels[opaque]
        lit = prepared.lighting.irradiance(np.broadcast_to(normal, (len(near), 3)))
        t_best[near] = t[near]
        # texels are premultiplied by alpha (what filtering a cut-out needs): the picture's
        # own colour is the texel over its alpha, at least ALPHA_CUTOFF here
        colour[near] = texels[:, :3] / (texels[:, 3:4] if texels.shape[1] >= 4 else 1.0) * lit
        hit[near] = True
    return np.where(hit, t_best, np.inf), colour


def _ground_colour(prepared: Prepared, rays: Rays, ground_index: NDArray[np.int64], points: F64,
                   transparent: bool) -> tuple[F32, F32]:
    """(colour, alpha) of the ground's own diffuse surface at ``points`` (shadow included)."""
    ground = prepared.scene.ground
    count = len(points)
    base: Any = np.asarray(ground.colour, np.float32)
    if prepared.ground_texture is not None:
        base = _ground_albedo(prepared, rays, ground_index, points)
    up = np.array([[0.0, 1.0, 0.0]])
    irradiance = prepared.lighting.irradiance(up)[0].astype(np.float64)     # E/pi, (3,)
    occlusion = np.zeros(count, np.float32)
    strength = np.zeros(3)
    if ground.shadow:
        shadow = prepared.shadow()
        if shadow is not None and prepared.light is not None:
            occlusion = shadow.lookup(points[:, 0], points[:, 2])
            strength = _ground_strength(prepared, irradiance)
    lit = irradiance[None, :] * (1.0 - occlusion[:, None] * strength[None, :])
    if transparent:
        return np.zeros((count, 3), np.float32), (occlusion * float(strength.mean())).astype(np.float32)
    return (base * lit).astype(np.float32), np.ones(count, np.float32)


def check_frame_memory(camera: Camera | Sequence[int], supersample: int) -> int:
    """Refuse, before any work, a frame whose samples would not fit in memory.

    Parameters
    ----------
    camera : Camera or (width, height)
        The view, or just its resolution (checked before a scene is prepared).
    supersample : int

    Returns
    -------
    int
        Bytes needed.

    Raises
    ------
    ResourceError
    """
    from .. import limits

    k = check_supersample(supersample)
    width, height = (camera.width, camera.height) if isinstance(camera, Camera) \
        else check_resolution(camera)
    needed = width * height * k * k * BYTES_PER_SAMPLE
    limits.check_memory(needed, f"a {width}x{height} scene render at supersample {k}")
    return needed


def view_resolution(scene: Scene, resolution: Sequence[int] | None = None,
                    camera: Camera | None = None) -> tuple[int, int]:
    """The (width, height) a view of ``scene`` will have (known before it is prepared)."""
    if camera is not None:
        return camera.resolution
    return check_resolution(resolution or scene.camera.get("resolution") or (512, 512))


def _threads() -> int:
    """numba's thread count (the compose kernel's workers)."""
    from numba import get_num_threads

    return int(get_num_threads())


def _sees_plane(camera: Camera, height: float) -> bool:
    """Whether some ray of the view meets the plane y = ``height`` from above.

    The rays' y components (and an orthographic camera's origins) are
    linear over the image, so the image's corners decide.
    """
    corners_x = np.array([0.0, camera.width, 0.0, camera.width])
    corners_y = np.array([0.0, 0.0, camera.height, camera.height])
    origins, directions = camera.rays(corners_x, corners_y)
    return bool(np.any((origins[:, 1] > height) & (directions[:, 1] < 0.0)))


def _ground_strength(prepared: Prepared, irradiance: F64) -> F64:
    """(3,) fraction of the ground's irradiance its shadow takes."""
    ground = prepared.scene.ground
    light = prepared.light
    if ground.shadow_strength is not None:
        return np.full(3, float(ground.shadow_strength))
    if light is None:
        return np.zeros(3)
    if light.irradiance is None:
        return np.full(3, DEFAULT_SHADOW_STRENGTH)
    received = light.irradiance * max(0.0, float(light.direction[1])) / math.pi
    return np.clip(received / np.maximum(irradiance, 1e-30), 0.0, 1.0)


def draw(prepared: Prepared, camera: Camera, supersample: int = 1, background: Any = "env"
         ) -> RenderResult:
    """Render one view of a prepared scene.

    Meshes are found by the raster pass and shaded by their materials, billboards
    and the mirror's objects likewise; the ground, the map behind and each
    pixel's box filter are put together by
    :func:`envmap.kernels.compose.compose_frame` (:func:`draw_reference` does the
    same in NumPy).

    Parameters
    ----------
    prepared : Prepared
    camera : Camera
        World coordinates.
    supersample : int
        k: k x k samples per pixel, box-filtered.
    background : "env", "transparent" or (R, G, B)

    Returns
    -------
    RenderResult
        ``image`` (H, W, 3), or (H, W, 4) premultiplied with ``transparent``;
        ``coverage`` the fraction of each pixel's samples on an object or billboard.
    """
    from ..kernels import compose
    from ..kernels.layout import layout_of

    start = time.perf_counter()
    k = check_supersample(supersample)
    check_frame_memory(camera, k)
    code, background_colour = parse_background(background)
    transparent = code == BACKGROUND_TRANSPARENT
    count = camera.height * k * camera.width * k
    timings: dict[str, float] = {}
    ground = prepared.scene.ground
    height = prepared.ground_height
    plane_seen = ground.visible and _sees_plane(camera, height)
    textured_ground = plane_seen and prepared.ground_texture is not None
    rays = sample_rays(camera, k) if prepared.boards or textured_ground else None

    tick = time.perf_counter()
    t = np.full(count, np.inf)
    surface = np.zeros(count, np.int8)
    textured = any(prepared.textures)
    hits = (surface_hits(prepared.geometry, camera, k, derivatives=textured)
            if prepared.geometry is not None else None)
    in_front = None
    if hits is not None:
        in_front = hits.t > 0
        t[hits.index[in_front]] = hits.t[in_front]
        surface[hits.index[in_front]] = SURFACE_MESH
    timings["raster"] = time.perf_counter() - tick
    hit_colour = np.empty((count, 3), np.float32)         # read only where a hit is
    if prepared.boards and rays is not None:
        t_board, board_colour = _billboard_pass(prepared, rays.origins, rays.directions,
                                                camera.eye, -camera.forward, t, rays)
        on_board = np.isfinite(t_board)
        t[on_board] = t_board[on_board]
        surface[on_board] = SURFACE_BILLBOARD
        hit_colour[on_board] = board_colour[on_board]
    if plane_seen:
        # a hit below the ground plane is hidden by the ground (the ray crosses the plane on
        # its way down to it)
        if rays is not None:
            found = np.flatnonzero(surface != SURFACE_NONE)
            origins = rays.origins[found]
            points = origins + t[found, None] * rays.directions[found]
            hidden = found[(origins[:, 1] > height) & (points[:, 1] < height)]
        elif hits is not None:                    # meshes only: their points are known
            hidden = hits.index[(hits.origin_y > height) & (hits.position[:, 1] < height)]
        else:
            hidden = np.zeros(0, np.int64)
        t[hidden] = np.inf
        surface[hidden] = SURFACE_NONE

    tick = time.perf_counter()
    if hits is not None:
        visible = surface[hits.index] == SURFACE_MESH
        everything = bool(visible.all())
        view = hits.view if everything else hits.view[visible]
        hit_colour[hits.index if everything else hits.index[visible]] = _shade_objects(
            prepared, hits, visible, view)
    timings["shade"] = time.perf_counter() - tick

    tick = time.perf_counter()
    mirror_hit = np.zeros(count, bool)
    mirror_colour = np.empty((count, 3), np.float32)      # read only where mirror_hit
    albedo = np.zeros((1, 3), np.float32)
    flags = 0
    shadow_texture = np.zeros((3, 3), np.float32)
    shadow_frame = np.array([0.0, 0.0, 1.0])
    irradiance = np.zeros(3)
    strength = np.zeros(3)
    if plane_seen:
        flags |= compose.GROUND_SHOWN
        irradiance = prepared.lighting.irradiance(np.array([[0.0, 1.0, 0.0]]))[0].astype(np.float64)
        ground_index = None
        if rays is not None:
            o, d = rays.origins, rays.directions
            ground_index = np.flatnonzero((surface == SURFACE_NONE) & (o[:, 1] > height)
                                          & (d[:, 1] < 0.0))
        if ground.shadow:
            shadow = prepared.shadow()
            if shadow is not None and prepared.light is not None:
                flags |= compose.GROUND_SHADOW
                shadow_texture = shadow.padded
                shadow_frame = np.array([shadow.x0, shadow.z0, shadow.texel])
                strength = _ground_strength(prepared, irradiance)
        if textured_ground and rays is not None and ground_index is not None:
            flags |= compose.GROUND_TEXTURED
            points = (rays.origins[ground_index]
                      + ((height - rays.origins[ground_index, 1])
                         / rays.directions[ground_index, 1])[:, None] * rays.directions[ground_index])
            albedo = np.zeros((count, 3), np.float32)
            albedo[ground_index] = _ground_albedo(prepared, rays, ground_index, points)
        if ground.mirror and ground.reflectance > 0:
            flags |= compose.GROUND_MIRROR
            mirrored = _mirror_objects(prepared, camera, k, surface, mirror_hit, mirror_colour)
            if prepared.boards and rays is not None and ground_index is not None:
                _mirror_billboards(prepared, camera, rays, ground_index, mirrored, count,
                                   mirror_hit, mirror_colour)
    parameters = np.zeros(compose.GROUND_SIZE)
    parameters[compose.GROUND_HEIGHT] = height
    parameters[compose.GROUND_ALBEDO:compose.GROUND_ALBEDO + 3] = ground.colour
    parameters[compose.GROUND_IRRADIANCE:compose.GROUND_IRRADIANCE + 3] = irradiance
    parameters[compose.GROUND_STRENGTH:compose.GROUND_STRENGTH + 3] = strength
    parameters[compose.GROUND_REFLECTANCE] = ground.reflectance
    parameters[compose.GROUND_FLAGS] = flags
    timings["ground"] = time.perf_counter() - tick

    tick = time.perf_counter()
    env = prepared.env
    image = env.image
    tables = env.projection.tables(image.shape[:2])
    lay = layout_of(env.projection.kind, image.shape, tables)
    channel_map = np.array([0, 1, 2] if env.channels >= 3 else [0, 0, 0], np.int64)
    slots = max(1, min(camera.height, _threads()))
    scratch = np.empty((slots, compose.SCRATCH_ROWS, camera.width * k))     # per worker
    acc = np.zeros((slots, 1, env.channels), np.float32)
    pixels = np.empty((camera.height, camera.width, 4 if transparent else 3), np.float32)
    coverage = np.empty((camera.height, camera.width), np.float32)
    compose.compose_frame(camera_parameters(camera, k), k, t, hit_colour, mirror_hit, mirror_colour,
                          albedo, parameters, shadow_texture, shadow_frame, image, lay.kind,
                          lay.basis, lay.origin, lay.axis_cell, lay.face_size, channel_map, code,
                          background_colour, scratch, acc, pixels, coverage)
    timings["compose"] = time.perf_counter() - tick
    timings["total"] = time.perf_counter() - start
    return RenderResult(pixels, coverage, camera, "lookdev", k, None, timings, 0)


def _ground_albedo(prepared: Prepared, rays: Rays, ground_index: NDArray[np.int64],
                   points: F64) -> F32:
    """(N, 3) the textured ground's albedo at its samples ``ground_index``."""
    ground = prepared.scene.ground
    height = prepared.ground_height
    uv = np.stack([points[:, 0], -points[:, 2]], axis=1)
    steps = []
    for axis in (0, 1):
        o2, d2 = rays.neighbour(ground_index, axis)
        with np.errstate(divide="ignore", invalid="ignore"):
            p2 = o2 + ((height - o2[:, 1]) / d2[:, 1])[:, None] * d2
        steps.append(np.nan_to_num(np.stack([p2[:, 0], -p2[:, 2]], axis=1) - uv))
    assert prepared.ground_texture is not None
    texels = _texture(prepared.ground_texture, uv, steps[0], steps[1], ground.texture_matrix,
                      ground.wrap)
    return (np.asarray(ground.colour, np.float32) * texels[:, :3]).astype(np.float32)


def _mirror_objects(prepared: Prepared, camera: Camera, k: int, surface: NDArray[np.int8],
                    mirror_hit: NDArray[np.bool_], mirror_colour: F32) -> SurfaceHits | None:
    """Shade the mirrored objects seen in the ground (samples that see no object directly).

    Returns the mirrored geometry's hits (None without any), for the mirrored billboards.
    """
    geometry = prepared.mirror_geometry()
    if geometry is None:
        return None
    hits = surface_hits(geometry, camera, k, derivatives=any(prepared.textures),
                        keep=surface == SURFACE_NONE)
    # the mirrored points lie below the plane: a ray from above reaches them through the ground
    select = (hits.origin_y > prepared.ground_height) & (hits.t > 0)
    if select.any():
        everything = bool(select.all())
        where = hits.index if everything else hits.index[select]
        view = hits.view if everything else hits.view[select]
        mirror_colour[where] = _shade_objects(prepared, hits, select, view, reflect=True)
        mirror_hit[where] = True
    return hits


def _mirror_billboards(prepared: Prepared, camera: Camera, rays: Rays,
                       ground_index: NDArray[np.int64], hits: SurfaceHits | None, count: int,
                       mirror_hit: NDArray[np.bool_], mirror_colour: F32) -> None:
    """The billboards the ground mirrors, where they are nearer than a mirrored object."""
    height = prepared.ground_height
    o = rays.origins[ground_index]
    d = rays.directions[ground_index]
    t_ground = (height - o[:, 1]) / d[:, 1]
    points = o + t_ground[:, None] * d
    distance = np.full(len(ground_index), np.inf)
    if hits is not None:
        at = np.full(count, -1, np.int64)
        at[ground_index] = np.arange(len(ground_index))
        slots = at[hits.index]
        keep = slots >= 0
        distance[slots[keep]] = hits.t[keep] - t_ground[slots[keep]]
    eye = _reflect_y(camera.eye, height)
    t_board, board_colour = _billboard_pass(prepared, points, _reflect_y(d), eye,
                                            _reflect_y(-camera.forward), distance,
                                            _MirroredRays(rays, ground_index, height))
    on_board = np.isfinite(t_board)
    mirror_colour[ground_index[on_board]] = board_colour[on_board]
    mirror_hit[ground_index[on_board]] = True


def draw_reference(prepared: Prepared, camera: Camera, supersample: int = 1,
                   background: Any = "env") -> RenderResult:
    """:func:`draw` in NumPy throughout (the reference of its kernel).

    Parameters
    ----------
    prepared : Prepared
    camera : Camera
        World coordinates.
    supersample : int
        k: k x k samples per pixel, box-filtered.
    background : "env", "transparent" or (R, G, B)

    Returns
    -------
    RenderResult
        ``image`` (H, W, 3), or (H, W, 4) premultiplied with ``transparent``;
        ``coverage`` the fraction of each pixel's samples on an object or billboard.
    """
    from ..convert import sample as env_sample

    start = time.perf_counter()
    k = check_supersample(supersample)
    check_frame_memory(camera, k)
    code, background_colour = parse_background(background)
    transparent = code == BACKGROUND_TRANSPARENT
    rays = sample_rays(camera, k)
    origins, directions = rays.origins, rays.directions
    count = len(origins)
    t = np.full(count, np.inf)
    surface = np.zeros(count, np.int8)
    colour = np.zeros((count, 3), np.float32)
    alpha = np.zeros(count, np.float32)
    timings: dict[str, float] = {}

    tick = time.perf_counter()
    hits = (surface_hits(prepared.geometry, camera, k, rays) if prepared.geometry is not None
            else None)
    if hits is not None:
        in_front = hits.t > 0
        t[hits.index[in_front]] = hits.t[in_front]
        surface[hits.index[in_front]] = SURFACE_MESH
    timings["raster"] = time.perf_counter() - tick

    if prepared.boards:
        t_board, board_colour = _billboard_pass(prepared, origins, directions, camera.eye,
                                                -camera.forward, t, rays)
        on_board = np.isfinite(t_board)
        t[on_board] = t_board[on_board]
        surface[on_board] = SURFACE_BILLBOARD
        colour[on_board] = board_colour[on_board]
        alpha[on_board] = 1.0

    ground = prepared.scene.ground
    height = prepared.ground_height
    if ground.visible:
        with np.errstate(divide="ignore", invalid="ignore"):
            t_ground = (height - origins[:, 1]) / directions[:, 1]
        from_above = (origins[:, 1] > height) & (directions[:, 1] < 0.0)
        on_ground = from_above & (t_ground < t) & np.isfinite(t_ground)
        t[on_ground] = t_ground[on_ground]
        surface[on_ground] = SURFACE_GROUND

    tick = time.perf_counter()
    if hits is not None:
        visible = surface[hits.index] == SURFACE_MESH
        colour[hits.index[visible]] = _shade_objects(prepared, hits, visible,
                                                     -directions[hits.index[visible]])
        alpha[hits.index[visible]] = 1.0
    timings["shade"] = time.perf_counter() - tick

    ground_index = np.flatnonzero(surface == SURFACE_GROUND)
    if len(ground_index):
        tick = time.perf_counter()
        points = origins[ground_index] + t[ground_index, None] * directions[ground_index]
        own, own_alpha = _ground_colour(prepared, rays, ground_index, points, transparent)
        if ground.mirror and ground.reflectance > 0:
            mirror, mirror_alpha = _mirror_pass(prepared, camera, k, rays, ground_index, points,
                                                directions[ground_index], t, transparent,
                                                env_sample)
            r = np.float32(ground.reflectance)
            if transparent:
                # premultiplied "over": the reflection lies on top of the shadow catcher
                colour[ground_index] = r * mirror
                alpha[ground_index] = r * mirror_alpha + (1 - r * mirror_alpha) * own_alpha
            else:
                colour[ground_index] = (1 - r) * own + r * mirror
                alpha[ground_index] = 1.0
        else:
            colour[ground_index] = own
            alpha[ground_index] = own_alpha
        timings["ground"] = time.perf_counter() - tick

    rest = np.flatnonzero(surface == SURFACE_NONE)
    if len(rest) and code == BACKGROUND_ENV:
        colour[rest] = _rgb(env_sample(prepared.env, directions[rest]), prepared.env)
        alpha[rest] = 1.0
    elif len(rest) and code == BACKGROUND_COLOUR:
        colour[rest] = background_colour.astype(np.float32)
        alpha[rest] = 1.0

    shape = (camera.height, k, camera.width, k)
    pixels = colour.reshape(shape + (3,)).mean(axis=(1, 3), dtype=np.float32)
    covered = np.isin(surface, (SURFACE_MESH, SURFACE_BILLBOARD)).astype(np.float32)
    coverage = covered.reshape(shape).mean(axis=(1, 3), dtype=np.float32)
    if transparent:
        a = alpha.reshape(shape).mean(axis=(1, 3), dtype=np.float32)
        pixels = np.concatenate([pixels, a[..., None]], axis=2)
    timings["total"] = time.perf_counter() - start
    return RenderResult(np.ascontiguousarray(pixels, np.float32), coverage, camera, "lookdev", k,
                        None, timings, 0)


def _rgb(values: F32, env: EnvironmentMap) -> F32:
    """The first three colour channels of environment samples (grey maps repeated)."""
    if values.shape[1] >= 3:
        return values[:, :3]
    return np.repeat(values[:, :1], 3, axis=1)


def _mirror_pass(prepared: Prepared, camera: Camera, k: int, rays: Rays,
                 ground_index: NDArray[np.int64],
                 points: F64, directions: F64, t_ground: F64, transparent: bool,
                 env_sample: Any) -> tuple[F32, F32]:
    """(colour, alpha) the mirror shows at the ground samples ``ground_index``."""
    count = len(ground_index)
    colour = np.zeros((count, 3), np.float32)
    found = np.zeros(count, bool)
    distance = np.full(count, np.inf)             # from the ground point along the reflected ray
    geometry = prepared.mirror_geometry()
    position = np.full(camera.height * k * camera.width * k, -1, np.int64)
    position[ground_index] = np.arange(count)
    if geometry is not None:
        hits = surface_hits(geometry, camera, k, rays)
        where = position[hits.index]
        select = (where >= 0) & (hits.t > t_ground[hits.index])
        if select.any():
            slots = where[select]
            colour[slots] = _shade_objects(prepared, hits, select,
                                           -directions[slots], reflect=True)
            found[slots] = True
            distance[slots] = hits.t[select] - t_ground[hits.index[select]]
    reflected = _reflect_y(directions)
    if prepared.boards:
        eye = _reflect_y(camera.eye, prepared.ground_height)
        t_board, board_colour = _billboard_pass(prepared, points, reflected, eye,
                                                _reflect_y(-camera.forward), distance,
                                                _MirroredRays(rays, ground_index,
                                                              prepared.ground_height))
        on_board = np.isfinite(t_board)
        colour[on_board] = board_colour[on_board]
        found |= on_board
    if transparent:
        return colour, found.astype(np.float32)
    rest = np.flatnonzero(~found)
    if len(rest):
        colour[rest] = _rgb(env_sample(prepared.env, reflected[rest]), prepared.env)
    return colour, np.ones(count, np.float32)


_PREPARED: weakref.WeakKeyDictionary[Scene, Prepared] = weakref.WeakKeyDictionary()
"""Prepared scenes, so repeated renders of one Scene object share their work."""


def prepared_scene(scene: Scene) -> Prepared:
    """:func:`prepare`, once per Scene object (later calls return the same Prepared).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    Prepared
    """
    prepared = _PREPARED.get(scene)
    if prepared is None:
        prepared = _PREPARED[scene] = prepare(scene)
    return prepared


def render_scene(scene: Scene | Any, *, resolution: Sequence[int] | None = None,
                 eye: ArrayLike | None = None, target: ArrayLike | None = None,
                 up: ArrayLike | None = None, orbit: Sequence[float] | None = None,
                 fov: float | None = None, ortho: float | None = None,
                 supersample: int | None = None, background: Any = None,
                 camera: Camera | None = None) -> RenderResult:
    """Render a look-development scene.

    Parameters
    ----------
    scene : Scene or path
        A :class:`Scene` or a scene file (:func:`envmap.lookdev.load_scene`).
    resolution, eye, target, up, orbit, fov, ortho
        The view (see :func:`scene_camera`); default: the scene's ``[camera]``.
    supersample : int, optional
        k (default: the scene's, else 1).
    background : "env", "transparent" or (R, G, B), optional
        Default: the scene's, else ``env``.
    camera : Camera, optional
        A ready camera instead of the view options.

    Returns
    -------
    RenderResult
    """
    from .scene import load_scene

    if not isinstance(scene, Scene):
        scene = load_scene(scene)
    k = supersample if supersample is not None else scene.camera.get("supersample", 1)
    check_frame_memory(view_resolution(scene, resolution, camera), k)   # before preparing
    prepared = prepared_scene(scene)
    if camera is None:
        camera, _ = scene_camera(prepared, resolution=resolution, eye=eye, target=target, up=up,
                                 orbit=orbit, fov=fov, ortho=ortho)
    chosen = background if background is not None else scene.camera.get("background", "env")
    return draw(prepared, camera, k, chosen)
