"""Look-development previews (envmap.lookdev) through the whole renderer, against
constructions written here, apart from the code under test.

* the mirror ground against the objects (boxes of three materials, a billboard) rendered
  alone from the camera mirrored in the ground plane, flipped left to right;
* a diffuse sphere (also stretched, turned and mirrored by its transform) against E(n)/pi
  summed in float64 over every texel of the map, and a metal sphere against the split
  sum (the GGX-prefiltered radiance with n = v = r and the DFG scale and bias, both
  integrated here); PSNR after the tone map x / (1 + x);
* billboards seen from several viewpoints against ray-rectangle intersections, and
  their alpha cut-out;
* texture mapping on a quad and on the ground against texture coordinates found by
  ray-plane intersection, wrapped and transformed here;
* the fill rule: no cracks and no double coverage where triangles share edges, also
  after the ground plane cuts them;
* planar shadows against the plate's outline carried along the light, and the shadow
  catcher's alpha.

Rays are made here from the camera's frame and the pixel rule documented in
:mod:`envmap.render.camera`; normals, texture coordinates and visibility come from
analytic intersections. Images are compared on pixels whose rays (the centre and four
offsets) all agree on what they see. No speed is asserted (see benchmarks/render.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import envmap
from envmap.errors import EnvmapError
from envmap.lookdev import (
    Billboard,
    Ground,
    Material,
    Scene,
    SceneObject,
    render_scene,
    transform_matrix,
)
from envmap.lookdev.geometry import Part, clip_above
from envmap.render.camera import Camera
from envmap.render.mesh import Mesh
from envmap.render.raster import coverage_counts

SAMPLES = Path(__file__).resolve().parent.parent / "samples"

DIFFUSE_DB = 40.0
"""The issue's target for the diffuse sphere against the exact irradiance."""

METAL_DB = 35.0
"""The issue's target for the roughness 0.3 metal sphere against the exact split sum."""

METAL_ROUGHNESS = 0.3


# --- references written here ------------------------------------------------------------


def pixel_rays(camera: Camera, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rays through pixel coordinates (x right, y down), from the documented pixel rule:
    a = (x - W/2)/f, b = (H/2 - y)/f, f = (H/2)/tan(fov/2) or (H/2)/ortho."""
    x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    half = 0.5 * camera.height
    f = half / math.tan(math.radians(camera.fov) / 2) if camera.ortho is None else half / camera.ortho
    a = (x - 0.5 * camera.width) / f
    b = (half - y) / f
    offset = a[..., None] * camera.right + b[..., None] * camera.up
    if camera.ortho is None:
        d = camera.forward + offset
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        return np.broadcast_to(camera.eye, d.shape).copy(), d
    o = camera.eye + offset
    return o, np.broadcast_to(camera.forward, o.shape).copy()


def centre_rays(camera: Camera, dx: float = 0.0, dy: float = 0.0):
    """(H, W, 3) rays through every pixel centre, moved by (dx, dy) pixels."""
    rows, cols = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
    return pixel_rays(camera, cols + 0.5 + dx, rows + 0.5 + dy)


NUDGES = [(0.0, 0.0), (-0.3, -0.3), (0.3, -0.3), (-0.3, 0.3), (0.3, 0.3)]
"""Offsets (pixels) of the rays that must all agree for a pixel to be compared."""


def srgb_to_linear(code: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding of 8-bit codes."""
    c = np.asarray(code, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def write_png(path: Path, codes: np.ndarray) -> str:
    """Write uint8 (H, W, C) codes (row 0 at the top) as a PNG."""
    import OpenImageIO as oiio

    codes = np.ascontiguousarray(codes, np.uint8)
    spec = oiio.ImageSpec(codes.shape[1], codes.shape[0], codes.shape[2], "uint8")
    out = oiio.ImageOutput.create(str(path))
    assert out is not None and out.open(str(path), spec)
    assert out.write_image(codes)
    out.close()
    return str(path)


def latlong_texels(width: int, sub: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directions, solid angles and texel index of a width x width/2 lat-long's texels,
    each split into sub x sub cells (docs/conventions.md: lon = pi (1 - 2u),
    lat = pi (1/2 - v); a cell's solid angle is its longitude span times the difference
    of the sines of its latitudes)."""
    height = width // 2
    n_u, n_v = width * sub, height * sub
    u = (np.arange(n_u) + 0.5) / n_u
    lat_edges = np.pi * (0.5 - np.arange(n_v + 1) / n_v)
    lat = 0.5 * (lat_edges[:-1] + lat_edges[1:])
    lon = np.pi * (1.0 - 2.0 * u)
    lat_g, lon_g = np.meshgrid(lat, lon, indexing="ij")
    dirs = np.stack([np.sin(lon_g) * np.cos(lat_g), np.sin(lat_g), np.cos(lon_g) * np.cos(lat_g)],
                    axis=-1).reshape(-1, 3)
    band = (2.0 * np.pi / n_u) * (np.sin(lat_edges[:-1]) - np.sin(lat_edges[1:]))
    omega = np.repeat(band, n_u)
    rows, cols = np.divmod(np.arange(n_u * n_v), n_u)
    texel = (rows // sub) * width + cols // sub
    return dirs, omega, texel


def exact_irradiance(pixels: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """E(n)/pi of a lat-long (H, W, 3), float64, summed over every texel."""
    dirs, omega, _ = latlong_texels(pixels.shape[1])
    radiance = pixels.reshape(-1, pixels.shape[2])[:, :3].astype(np.float64)
    out = np.empty((len(normals), 3))
    for s in range(0, len(normals), 512):
        weight = np.maximum(normals[s:s + 512] @ dirs.T, 0.0) * omega
        out[s:s + 512] = weight @ radiance / np.pi
    return out


def ggx(cos_h: np.ndarray, alpha: float) -> np.ndarray:
    a2 = alpha * alpha
    return a2 / (np.pi * ((a2 - 1.0) * cos_h * cos_h + 1.0) ** 2)


def exact_prefiltered(pixels: np.ndarray, r: np.ndarray, roughness: float, sub: int = 2
                      ) -> np.ndarray:
    """LD(r) = int L(l) D(h) (r.l)+ dl / int D(h) (r.l)+ dl with n = v = r, h the half
    vector of r and l, over every texel of a lat-long split into sub x sub cells (the
    radiance is constant over a texel; D is not, so each cell is weighted by its own)."""
    dirs, omega, texel = latlong_texels(pixels.shape[1], sub)
    radiance = pixels.reshape(-1, pixels.shape[2])[:, :3].astype(np.float64)[texel]
    a2 = roughness ** 4
    # D(h) is a2 / (pi ((a2 - 1) (r.h)^2 + 1)^2) with (r.h)^2 = (1 + r.l) / 2; its
    # constant factor cancels in the ratio
    slope, offset = 0.5 * (a2 - 1.0), 0.5 * (a2 + 1.0)
    out = np.empty((len(r), 3))
    for s in range(0, len(r), 128):
        cos_l = r[s:s + 128] @ dirs.T
        weight = cos_l * slope
        weight += offset
        np.square(weight, out=weight)
        np.divide(np.maximum(cos_l, 0.0, out=cos_l), weight, out=weight)
        weight *= omega
        out[s:s + 128] = weight @ radiance / weight.sum(axis=1, keepdims=True)
    return out


def exact_dfg(n_dot_v: np.ndarray, roughness: float, steps: int = 512, turns: int = 128
              ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) with F0 A + B = int D V F (n.l) dl (GGX D, Smith height-correlated V,
    Schlick F with Fc = (1 - v.h)^5), integrated over the half vector h in polar
    coordinates about n, the polar angle spread by theta = atan(alpha tan(pi s / 2)),
    s midpoint in [0, 1) (the lobe is resolved at any roughness); dl = 4 (v.h) dh."""
    alpha = roughness ** 2
    a2 = alpha * alpha
    s = (np.arange(steps) + 0.5) / steps
    tan_s = np.tan(0.5 * np.pi * s)
    theta = np.arctan(alpha * tan_s)
    dtheta = 0.5 * np.pi * alpha * (1.0 + tan_s ** 2) / (1.0 + (alpha * tan_s) ** 2) / steps
    phi = 2.0 * np.pi * (np.arange(turns) + 0.5) / turns
    dphi = 2.0 * np.pi / turns
    sin_t, cos_t = np.sin(theta)[:, None], np.cos(theta)[:, None]
    hx, hz = sin_t * np.cos(phi), np.broadcast_to(cos_t, (steps, turns))      # v in the x-z plane
    dh = (sin_t * dtheta[:, None]) * dphi
    d = ggx(hz, alpha)
    out_a = np.empty(len(n_dot_v))
    out_b = np.empty(len(n_dot_v))
    for i, nv in enumerate(np.asarray(n_dot_v, np.float64)):
        vx, vz = math.sqrt(max(0.0, 1.0 - nv * nv)), nv
        vh = vx * hx + vz * hz
        nl = 2.0 * vh * hz - vz
        ok = (vh > 0) & (nl > 0)
        nl = np.where(ok, nl, 0.0)
        vis = 0.5 / (nl * math.sqrt(nv * nv * (1 - a2) + a2) + nv * np.sqrt(nl * nl * (1 - a2) + a2))
        base = np.where(ok, d * vis * nl * 4.0 * vh * dh, 0.0)
        fc = (1.0 - np.clip(vh, 0.0, 1.0)) ** 5
        out_a[i] = float(np.sum(base * (1.0 - fc)))
        out_b[i] = float(np.sum(base * fc))
    return out_a, out_b


def tone(x: np.ndarray) -> np.ndarray:
    """The tone map the PSNRs are stated after: x / (1 + x) per channel."""
    x = np.maximum(np.asarray(x, np.float64), 0.0)
    return x / (1.0 + x)


def psnr(test: np.ndarray, reference: np.ndarray) -> float:
    mse = float(np.mean((tone(test) - tone(reference)) ** 2))
    return math.inf if mse == 0.0 else 10.0 * math.log10(1.0 / mse)


def uv_sphere(rings: int, segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A unit sphere: poles as fans, exact normals (the positions), outward windings."""
    polar = np.pi * np.arange(1, rings) / rings
    azimuth = 2.0 * np.pi * np.arange(segments) / segments
    p, a = np.meshgrid(polar, azimuth, indexing="ij")
    ring = np.stack([np.sin(p) * np.sin(a), np.cos(p), np.sin(p) * np.cos(a)], -1).reshape(-1, 3)
    vertices = np.concatenate([[[0.0, 1.0, 0.0]], ring, [[0.0, -1.0, 0.0]]])
    bottom = len(vertices) - 1

    def at(i, j):
        return 1 + i * segments + j % segments

    faces = []
    j = np.arange(segments)
    faces.append(np.stack([np.zeros(segments, int), at(0, j), at(0, j + 1)], 1))
    for i in range(rings - 2):
        faces.append(np.stack([at(i, j), at(i + 1, j), at(i + 1, j + 1)], 1))
        faces.append(np.stack([at(i, j), at(i + 1, j + 1), at(i, j + 1)], 1))
    faces.append(np.stack([at(rings - 2, j), np.full(segments, bottom), at(rings - 2, j + 1)], 1))
    faces = np.concatenate(faces)
    # make every winding outward (counter-clockwise seen from outside)
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    inward = np.einsum("ij,ij->i", np.cross(v1 - v0, v2 - v0), v0 + v1 + v2) < 0
    faces[inward] = faces[inward][:, [0, 2, 1]]
    return vertices, faces, vertices.copy()


def test_references_reproduce_closed_forms():
    """The sums the spheres are checked against: a linear map's E/pi is A + (2/3) B n;
    the specular lobe's albedo F0 A + B tends to 1 for F0 = 1 as roughness goes to 0 and
    stays below 1 (single scattering loses energy); LD of a constant map is constant."""
    env, a, b = linear_env(128)
    normals = np.random.default_rng(3).normal(size=(200, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    np.testing.assert_allclose(exact_irradiance(env.pixels, normals),
                               a + (2.0 / 3.0) * normals @ b.T, atol=2e-3)
    scale, bias = exact_dfg(np.array([0.2, 0.5, 0.9]), 0.05)
    np.testing.assert_allclose(scale + bias, 1.0, atol=2e-3)
    for roughness in (0.3, 0.7, 1.0):
        scale, bias = exact_dfg(np.linspace(0.05, 1.0, 9), roughness)
        assert np.all(scale + bias <= 1.0) and np.all(bias >= 0.0)
    flat = np.full((64, 128, 3), 0.7)
    np.testing.assert_allclose(exact_prefiltered(flat, normals[:20], METAL_ROUGHNESS), 0.7, rtol=1e-12)


# --- 2, 3: spheres under the sample sky against exact shading ----------------------------


@pytest.fixture(scope="module")
def sky_small() -> envmap.EnvironmentMap:
    sky = envmap.read(SAMPLES / "sky_latlong.exr")
    return envmap.convert(sky, "latlong", size=128)


@pytest.fixture(scope="module")
def sphere_mesh():
    vertices, faces, normals = uv_sphere(100, 200)
    assert len(faces) >= 20_000
    return vertices, faces, normals


SPHERE_VIEW = dict(eye=(0.0, 0.0, 4.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))


@pytest.fixture(scope="module")
def sphere_pixels():
    """The ortho camera, and the pixels fully inside the unit sphere's silhouette with
    their centre's analytic normal."""
    camera = Camera.look_at(**SPHERE_VIEW, ortho=1.05, resolution=(60, 60))
    o, _ = centre_rays(camera)
    x, y = o[..., 0], o[..., 1]                           # camera looks along -z
    half = camera.ortho / camera.height                   # half a pixel, world units
    corner = np.hypot(np.abs(x) + half, np.abs(y) + half)
    inside = corner < 0.995
    nz = np.sqrt(np.maximum(1.0 - x * x - y * y, 0.0))
    normals = np.stack([x, y, nz], -1)
    return camera, inside, normals[inside]


def render_sphere(env, mesh, material, camera):
    scene = Scene(env, objects=(SceneObject(mesh, material),), ground=Ground("none"))
    return render_scene(scene, camera=camera, supersample=1, background=(0.0, 0.0, 0.0))


def test_diffuse_sphere_against_exact_irradiance(sky_small, sphere_mesh, sphere_pixels):
    camera, inside, normals = sphere_pixels
    result = render_sphere(sky_small, sphere_mesh, Material("diffuse", base_colour=1.0), camera)
    assert result.coverage[inside].min() == 1.0
    expected = exact_irradiance(sky_small.pixels, normals)
    score = psnr(result.image[inside], expected)
    print(f"diffuse sphere: {score:.2f} dB over {inside.sum()} pixels")
    assert score >= DIFFUSE_DB


def test_metal_sphere_against_exact_split_sum(sky_small, sphere_mesh, sphere_pixels):
    camera, inside, normals = sphere_pixels
    material = Material("metal", roughness=METAL_ROUGHNESS)
    result = render_sphere(sky_small, sphere_mesh, material, camera)
    v = np.array([0.0, 0.0, 1.0])
    n_dot_v = normals @ v
    r = 2.0 * n_dot_v[:, None] * normals - v
    prefiltered = exact_prefiltered(sky_small.pixels, r, METAL_ROUGHNESS)
    assert n_dot_v.min() > 0.05
    nodes = np.linspace(0.05, 1.0, 129)          # A, B smooth in n.v: 1e-4 between nodes
    table_a, table_b = exact_dfg(nodes, METAL_ROUGHNESS)
    scale = np.interp(n_dot_v, nodes, table_a)[:, None]
    bias = np.interp(n_dot_v, nodes, table_b)[:, None]
    f0 = np.asarray(material.base_colour)
    expected = prefiltered * (f0 * scale + bias)
    score = psnr(result.image[inside], expected)
    print(f"metal sphere: {score:.2f} dB over {inside.sum()} pixels")
    assert score >= METAL_DB


@pytest.mark.parametrize("scale", [(1.6, 1.0, 0.7), (-1.3, 0.8, 1.0)],
                         ids=["stretched", "mirrored"])
def test_transformed_sphere_is_the_ellipsoid_under_exact_irradiance(sky_small, sphere_mesh,
                                                                   scale):
    """Object transforms through the whole renderer: the unit sphere scaled (and turned,
    once with a reflection) is the ellipsoid whose normal at p is S^-2 p (rotated), lit by
    the exact irradiance."""
    transform = transform_matrix((0.1, -0.05, 0.0), (0.0, 0.0, 25.0), scale)
    linear = transform[:3, :3]
    camera = Camera.look_at(**SPHERE_VIEW, ortho=1.8, resolution=(64, 64))
    scene = Scene(sky_small, objects=(SceneObject(sphere_mesh, Material("diffuse", base_colour=1.0),
                                                  transform),), ground=Ground("none"))
    result = render_scene(scene, camera=camera, supersample=1, background=(0.0, 0.0, 0.0))
    # the rays in the sphere's own frame: |q|^2 = 1 with q = L^-1 (o + t d - c)
    inverse = np.linalg.inv(linear)
    hit = np.ones((camera.height, camera.width), bool)
    normals = None
    for dx, dy in NUDGES:
        o, d = centre_rays(camera, dx, dy)
        qo = (o - transform[:3, 3]) @ inverse.T
        qd = d @ inverse.T
        a, b, c = (qd * qd).sum(-1), 2 * (qo * qd).sum(-1), (qo * qo).sum(-1) - 1.0
        disc = b * b - 4 * a * c
        # well inside the silhouette (the mesh is a polygon inscribed in the ellipsoid):
        # the ray passes the sphere's centre, in its own frame, closer than 0.97
        hit &= c + 1.0 - 0.25 * b * b / a < 0.97 ** 2
        if normals is None:
            t = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
            q = qo + t[..., None] * qd                       # on the unit sphere
            normals = q @ inverse                             # (L^-T q), as rows
            normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    assert hit.sum() > 800 and result.coverage[hit].min() == 1.0
    expected = exact_irradiance(sky_small.pixels, normals[hit])
    score = psnr(result.image[hit], expected)
    print(f"transformed sphere {scale}: {score:.2f} dB")
    assert score >= DIFFUSE_DB


# --- 1: the mirror ground against the mesh seen from the mirrored camera -----------------


def rotation_y(degrees: float) -> np.ndarray:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def box_mesh(centre, half, degrees):
    """A box turned ``degrees`` about +Y: 24 vertices with flat outward normals, 12
    triangles wound counter-clockwise seen from outside."""
    rotation = rotation_y(degrees)
    vertices, normals, faces = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            a, b = [i for i in range(3) if i != axis]
            ea, eb = np.zeros(3), np.zeros(3)
            ea[a], eb[b] = 1.0, 1.0
            if np.dot(np.cross(ea, eb), n) < 0:
                ea, eb = eb, ea
            base = len(vertices)
            for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                vertices.append((n + sa * ea + sb * eb) * half)
                normals.append(n)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    vertices = np.asarray(vertices) @ rotation.T + np.asarray(centre)
    return vertices, np.asarray(faces), np.asarray(normals) @ rotation.T


def ray_box(origins, directions, centre, half, degrees):
    """Distance to a turned box along each ray (inf where missed), slab by slab."""
    rotation = rotation_y(degrees)
    o = (origins - np.asarray(centre)) @ rotation            # into the box's frame
    d = directions @ rotation
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-np.asarray(half) - o) / d
        t2 = (np.asarray(half) - o) / d
    near = np.nanmax(np.minimum(t1, t2), axis=-1)
    far = np.nanmin(np.maximum(t1, t2), axis=-1)
    return np.where((far >= near) & (far > 0), np.maximum(near, 0.0), np.inf)


def linear_env(width: int = 128) -> tuple[envmap.EnvironmentMap, np.ndarray, np.ndarray]:
    """A lat-long of L(d) = A + B d (smooth, positive, different in every direction)."""
    a = np.array([0.6, 0.5, 0.4])
    b = np.array([[0.3, 0.2, -0.1], [-0.2, 0.3, 0.1], [0.1, -0.1, 0.3]])
    dirs, _, _ = latlong_texels(width)
    pixels = (a + dirs @ b.T).reshape(width // 2, width, 3)
    return envmap.EnvironmentMap.from_array(pixels.astype(np.float32), "latlong"), a, b


BOX = dict(centre=(0.1, 0.9, -0.2), half=(0.5, 0.4, 0.3), degrees=35.0)
GROUND_HEIGHT = 0.0
MIRROR_VIEW = dict(eye=np.array([2.2, 1.6, 3.6]), target=np.array([0.0, 0.1, 0.0]),
                   up=np.array([0.0, 1.0, 0.0]))


def reflect_point(p):
    out = np.array(p, np.float64, copy=True)
    out[..., 1] = 2.0 * GROUND_HEIGHT - out[..., 1]
    return out


def reflect_vector(v):
    out = np.array(v, np.float64, copy=True)
    out[..., 1] = -out[..., 1]
    return out


MIRROR_MATERIALS = {
    "diffuse": Material("diffuse", base_colour=(0.9, 0.7, 0.5)),
    "mirror": Material("mirror", base_colour=(0.9, 0.8, 0.7)),
    "metal": Material("metal", roughness=METAL_ROUGHNESS),
}
"""Materials whose shading is the same at a point seen from the eye in the mirror and from
the mirrored eye: the normal is the point's own and the view the same line."""


@pytest.fixture(scope="module")
def linear_map():
    return linear_env()


@pytest.mark.parametrize("kind, k", [(kind, 1) for kind in sorted(MIRROR_MATERIALS)]
                         + [("diffuse", 2)])
def test_mirror_ground_is_the_view_from_the_mirrored_camera_flipped(linear_map, kind, k):
    """k = 2: each pixel's 2 x 2 samples flip onto the mirrored pixel's (the nudged rays
    that pick the compared pixels reach past them)."""
    env, a, b = linear_map
    box = box_mesh(**BOX)
    material = MIRROR_MATERIALS[kind]
    resolution = (96, 96)
    camera = Camera.look_at(MIRROR_VIEW["eye"], MIRROR_VIEW["target"], MIRROR_VIEW["up"],
                            resolution=resolution, fov=50.0)
    mirrored_camera = Camera.look_at(reflect_point(MIRROR_VIEW["eye"]),
                                     reflect_point(MIRROR_VIEW["target"]),
                                     reflect_vector(MIRROR_VIEW["up"]),
                                     resolution=resolution, fov=50.0)
    # the construction: the mirrored camera's pixel (W - 1 - i, j) looks along the
    # reflection of the camera's pixel (i, j)
    _, d = centre_rays(camera)
    _, d_mirrored = centre_rays(mirrored_camera)
    np.testing.assert_allclose(d_mirrored[:, ::-1], reflect_vector(d), atol=1e-12)

    seen = render_scene(Scene(env, objects=(SceneObject(box, material),),
                              ground=Ground("mirror", height=GROUND_HEIGHT, reflectance=1.0)),
                        camera=camera, supersample=k)
    alone = render_scene(Scene(env, objects=(SceneObject(box, material),), ground=Ground("none")),
                         camera=mirrored_camera, supersample=k)
    construction = alone.image[:, ::-1]
    mirrored_box = alone.coverage[:, ::-1] == 1.0

    # pixels whose rays (centre and four nudged) all meet the ground before the box
    on_ground = np.ones(camera.height * camera.width, bool).reshape(camera.height, camera.width)
    box_again = np.ones_like(on_ground)
    box_missed = np.ones_like(on_ground)
    for dx, dy in NUDGES:
        o, d = centre_rays(camera, dx, dy)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_plane = (GROUND_HEIGHT - o[..., 1]) / d[..., 1]
        t_box = ray_box(o, d, **BOX)
        on_ground &= (d[..., 1] < 0) & (t_plane < t_box)
        # and whose reflected rays all hit the box, or all miss it
        g = o + t_plane[..., None] * d
        t_reflected = ray_box(g, reflect_vector(d), **BOX)
        box_again &= np.isfinite(t_reflected)
        box_missed &= ~np.isfinite(t_reflected)
    compare = on_ground & (box_again | box_missed)
    assert (compare & box_again).sum() > 300, "the reflection should be well in view"
    assert (compare & box_missed).sum() > 300
    # where the analytic reflected ray meets the box, the mirrored render sees it too
    assert np.array_equal(mirrored_box[compare], box_again[compare])
    # several faces of the box show in the mirror (the bottom one among them)
    faces_seen = np.unique(np.round(construction[compare & box_again], 3), axis=0)
    assert len(faces_seen) >= 2
    # the flipped mirrored view, pixel for pixel: the same points, normals and light
    np.testing.assert_allclose(seen.image[compare], construction[compare], rtol=2e-5, atol=2e-6)
    # the unflipped view is not it (the flip is needed)
    assert not np.allclose(seen.image[compare & box_again],
                           alone.image[compare & box_again], rtol=1e-2)
    # and the mirror's background is the map along the reflected ray (bilinear between
    # texels 2.8 degrees apart: the chord of d bends by up to (0.049 rad)^2 / 8 = 3e-4,
    # times at most 0.4 in B's rows)
    _, d = centre_rays(camera)
    background = compare & box_missed
    expected = a + reflect_vector(d[background]) @ b.T
    np.testing.assert_allclose(seen.image[background], expected, rtol=0, atol=2e-4)


# --- 4: billboards face the camera ---------------------------------------------------------


BOARD = dict(position=(0.0, 0.0, 0.0), height=2.0)
BOARD_TEXTURE = (32, 64)
"""(width, height) in texels: the board is half as wide as it is tall (1 x 2 world units)."""

GREY = 0.5


def board_texture(tmp_path: Path, cut_left: bool) -> str:
    """Red inside a 3-texel green border, opaque; with ``cut_left`` the left half is alpha 0."""
    width, height = BOARD_TEXTURE
    codes = np.zeros((height, width, 4), np.uint8)
    codes[..., 1] = 255
    codes[3:-3, 3:-3, :] = (255, 0, 0, 255)
    codes[..., 3] = 255
    if cut_left:
        codes[:, : width // 2, :] = 0
    return write_png(tmp_path / f"board{'_cut' if cut_left else ''}.png", codes)


def board_hits(camera: Camera, dx: float = 0.0, dy: float = 0.0):
    """(H, W) masks of the pixels whose ray meets the upright board facing ``camera``'s
    eye, and of those meeting its half on the viewer's right (constructed here: the
    plane through the axis whose normal is the eye's direction without its vertical part)."""
    position = np.asarray(BOARD["position"], np.float64)
    width = BOARD["height"] * BOARD_TEXTURE[0] / BOARD_TEXTURE[1]
    towards = camera.eye - position
    towards[1] = 0.0
    normal = towards / np.linalg.norm(towards)
    across = np.cross(normal, [0.0, 1.0, 0.0])              # horizontal, in the plane
    if across @ camera.right < 0:
        across = -across                                    # the viewer's right
    o, d = centre_rays(camera, dx, dy)
    t = ((position - o) @ normal) / (d @ normal)
    p = o + t[..., None] * d - position
    s, h = p @ across, p[..., 1]
    inside = (t > 0) & (np.abs(s) <= 0.5 * width) & (h >= 0) & (h <= BOARD["height"])
    return inside, inside & (s > 0)


def agreed_board_pixels(camera: Camera):
    """The board and right-half masks at pixel centres, and where all nudged rays agree."""
    masks = [board_hits(camera, dx, dy) for dx, dy in NUDGES]
    full = np.all([m[0] == masks[0][0] for m in masks], axis=0)
    half = np.all([m[1] == masks[0][1] for m in masks], axis=0)
    return masks[0][0], masks[0][1], full, half


@pytest.fixture(scope="module")
def board_scenes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("boards")
    env = envmap.EnvironmentMap.from_array(np.full((32, 64, 3), GREY, np.float32), "latlong")
    return {cut: Scene(env, billboards=(Billboard(board_texture(folder, cut), **BOARD),),
                       ground=Ground("none"))
            for cut in (False, True)}


def board_camera(azimuth: float, elevation: float) -> Camera:
    return Camera.orbit((0.0, 1.0, 0.0), azimuth, elevation, 5.0, resolution=(80, 80), fov=40.0)


def render_board(scene, camera):
    return render_scene(scene, camera=camera, supersample=1, background=(0.0, 0.0, 0.0)).image


AZIMUTHS = (0.0, 60.0, 150.0, 270.0)


@pytest.mark.parametrize("elevation", [0.0, 60.0])
@pytest.mark.parametrize("azimuth", AZIMUTHS)
def test_billboard_faces_the_camera_and_stays_upright(board_scenes, azimuth, elevation):
    camera = board_camera(azimuth, elevation)
    image = render_board(board_scenes[False], camera)
    shown = image.sum(axis=2) > 0
    expected, _, agreed, _ = agreed_board_pixels(camera)
    assert expected.sum() > 200
    assert np.array_equal(shown[agreed], expected[agreed])
    # the axis projects onto the image's middle column: the outline is symmetric about it
    assert np.array_equal(expected, expected[:, ::-1])
    mirrored_agreed = agreed & agreed[:, ::-1]
    assert np.array_equal(shown[mirrored_agreed], shown[:, ::-1][mirrored_agreed])
    # upright: down the middle column, the top border (green) comes before the inside
    # (red; the two blend where a foreshortened texel is filtered)
    column = image[:, camera.width // 2 - 1]
    rows = np.flatnonzero(shown[:, camera.width // 2 - 1])
    assert column[rows[0], 1] > column[rows[0], 0]
    assert column[rows[len(rows) // 2], 1] == 0
    # lit by the map's irradiance: a constant map of GREY gives E/pi = GREY
    np.testing.assert_allclose(column[rows[len(rows) // 2]], (GREY, 0.0, 0.0), rtol=1e-3, atol=1e-6)


def test_billboard_looks_the_same_from_every_azimuth(board_scenes):
    """Seen horizontally from one distance, the board is one rectangle: the same width in
    pixels (and the same image) from every side."""
    images = [render_board(board_scenes[False], board_camera(a, 0.0)) for a in AZIMUTHS]
    widths = [int((image[40].sum(axis=1) > 0).sum()) for image in images]
    # 1 world unit across at 5 units: 2 atan(0.1) of a 40 degree view, 80 pixels
    expected_width = 80 * math.tan(math.atan(0.5 / 5.0)) / math.tan(math.radians(20.0))
    assert len(set(widths)) == 1 and abs(widths[0] - expected_width) <= 1.0
    # (the irradiance cube of a constant map is constant to about 3e-4 over its texels)
    for image in images[1:]:
        np.testing.assert_allclose(image, images[0], rtol=1e-3, atol=1e-6)


@pytest.mark.parametrize("view", [(0.0, 0.0), (150.0, 0.0), (270.0, 60.0)])
def test_billboard_alpha_cuts_out_the_left_half(board_scenes, view):
    camera = board_camera(*view)
    image = render_board(board_scenes[True], camera)
    shown = image.sum(axis=2) > 0
    _, right_half, _, agreed = agreed_board_pixels(camera)
    assert right_half.sum() > 100
    assert np.array_equal(shown[agreed], right_half[agreed])
    assert not shown[:, : camera.width // 2].any()


# --- 5: texture mapping on a quad ------------------------------------------------------------


QUAD_ORIGIN = np.array([-1.3, -0.2, -1.0])
QUAD_EDGES = (np.array([2.6, 0.0, 0.4]), np.array([-0.4, 0.9, -2.4]))
QUAD_UV = (np.array([-0.7, -0.4]), np.array([2.6, 0.3]), np.array([-0.2, 2.4]))
"""Texture coordinates: uv0 at the origin corner, plus s U1 + t U2 at origin + s E1 + t E2
(beyond [0, 1] on both axes, so every wrap mode shows)."""

BLOCKS = 8
TEXELS = 64
"""An 8 x 8 checker of random colours, each block 8 x 8 texels of a 64 x 64 texture: the
filtered texture equals its block's colour more than a texel or two inside a block."""

BLOCK_MARGIN = 0.3
"""Compared pixels lie at least this many blocks (2.4 texels) from a colour boundary."""


def quad_obj(path: Path) -> str:
    corners = [QUAD_ORIGIN, QUAD_ORIGIN + QUAD_EDGES[0], QUAD_ORIGIN + sum(QUAD_EDGES),
               QUAD_ORIGIN + QUAD_EDGES[1]]
    uv0, u1, u2 = QUAD_UV
    uvs = [uv0, uv0 + u1, uv0 + u1 + u2, uv0 + u2]
    normal = np.cross(*QUAD_EDGES)
    normal /= np.linalg.norm(normal)
    def numbers(values):
        return " ".join(f"{float(x):.17g}" for x in values)

    lines = [f"v {numbers(p)}" for p in corners] + [f"vt {numbers(t)}" for t in uvs]
    lines += [f"vn {numbers(normal)}"]
    lines += ["f 1/1/1 2/2/1 3/3/1", "f 1/1/1 3/3/1 4/4/1"]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.fixture(scope="module")
def checker(tmp_path_factory):
    folder = tmp_path_factory.mktemp("quad")
    codes = np.random.default_rng(17).integers(20, 236, size=(BLOCKS, BLOCKS, 3)).astype(np.uint8)
    texels = np.repeat(np.repeat(codes, TEXELS // BLOCKS, axis=0), TEXELS // BLOCKS, axis=1)
    png = write_png(folder / "checker.png", texels)
    env = envmap.EnvironmentMap.from_array(np.ones((32, 64, 3), np.float32), "latlong")
    return env, quad_obj(folder / "quad.obj"), png, srgb_to_linear(codes)


def wrapped(x: np.ndarray, wrap: str) -> np.ndarray:
    if wrap == "repeat":
        return x - np.floor(x)
    if wrap == "clamp":
        return np.clip(x, 0.0, 1.0)
    folded = np.mod(x, 2.0)
    return np.where(folded > 1.0, 2.0 - folded, folded)


def quad_uv(camera: Camera, dx: float = 0.0, dy: float = 0.0):
    """(H, W, 2) texture coordinates where the pixel rays meet the quad's plane
    (perspective-correct by construction), and whether they meet the quad."""
    e1, e2 = QUAD_EDGES
    normal = np.cross(e1, e2)
    o, d = centre_rays(camera, dx, dy)
    t = ((QUAD_ORIGIN - o) @ normal) / (d @ normal)
    p = o + t[..., None] * d - QUAD_ORIGIN
    gram = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    st = np.linalg.solve(gram, np.stack([p @ e1, p @ e2], -1)[..., None])[..., 0]
    inside = (t > 0) & np.all((st > 0.0) & (st < 1.0), axis=-1)
    uv0, u1, u2 = QUAD_UV
    return uv0 + st[..., :1] * u1 + st[..., 1:] * u2, inside


def apply_matrix(matrix: np.ndarray | None, uv: np.ndarray) -> np.ndarray:
    if matrix is None:
        return uv
    return uv @ matrix[:2, :2].T + matrix[:2, 3]


def texture_matrix(degrees: float, scale: tuple[float, float], offset: tuple[float, float]):
    """offset after rotation after scale, on column vectors (u, v, 0, 1)."""
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    m = np.eye(4)
    m[:2, :2] = np.array([[c, -s], [s, c]]) @ np.diag(scale)
    m[:2, 3] = offset
    return m


QUAD_CAMERA = dict(eye=(0.3, 1.6, 1.7), target=(0.0, 0.2, -0.6), up=(0.0, 1.0, 0.0))


@pytest.mark.parametrize("wrap, matrix", [
    ("repeat", None),
    ("clamp", None),
    ("mirror", None),
    ("repeat", texture_matrix(30.0, (1.3, 0.8), (0.25, -0.1))),
    ("mirror", texture_matrix(-50.0, (0.7, 1.2), (0.0, 0.3))),
], ids=["repeat", "clamp", "mirror", "repeat-matrix", "mirror-matrix"])
def test_quad_texture_against_perspective_correct_lookup(checker, wrap, matrix):
    env, obj, png, colours = checker
    material = Material("diffuse", base_colour=1.0, textures={"base": png}, wrap=wrap,
                        texture_matrix=None if matrix is None else matrix.tolist())
    camera = Camera.look_at(**QUAD_CAMERA, resolution=(128, 128), fov=50.0)
    image = render_scene(Scene(env, objects=(SceneObject(obj, material),), ground=Ground("none")),
                         camera=camera, supersample=1, background=(0.0, 0.0, 0.0)).image

    check_checker(image, camera, quad_uv, matrix, wrap, colours)


def check_checker(image, camera, surface_uv, matrix, wrap, colours, least=500):
    """Compare a render of the checker with its blocks looked up at the texture
    coordinates ``surface_uv(camera, dx, dy)`` -> (uv, inside) gives, after ``matrix``
    and ``wrap``, on pixels well inside a block and inside the surface."""
    uv, inside = surface_uv(camera)
    for dx, dy in NUDGES[1:]:
        inside &= surface_uv(camera, dx, dy)[1]
    uv = apply_matrix(matrix, uv)
    # texels per pixel (the mip footprint): below 4, the levels read (0 to 2; 4 level-0
    # texels to a level-2 texel) are exact more than 2 level-0 texels inside a block
    footprint = np.zeros(inside.shape)
    for dx, dy in ((1.0, 0.0), (0.0, 1.0)):
        step = apply_matrix(matrix, surface_uv(camera, dx, dy)[0]) - uv
        footprint = np.maximum(footprint, TEXELS * np.linalg.norm(step, axis=-1))
    block = np.stack([wrapped(uv[..., 0], wrap), 1.0 - wrapped(uv[..., 1], wrap)], -1) * BLOCKS
    interior = np.abs(block - np.clip(np.round(block), 1, BLOCKS - 1))
    if wrap == "repeat":        # the seam between the last block and the first
        interior = np.minimum(interior, np.minimum(block, BLOCKS - block))
    compare = inside & np.all(interior >= BLOCK_MARGIN, axis=-1) & (footprint < 3.5)
    assert compare.sum() > least
    index = np.minimum(np.floor(block[compare]).astype(int), BLOCKS - 1)
    expected = colours[index[:, 1], index[:, 0]]            # row from the top, column
    # a constant white map: E/pi = 1 (its irradiance cube holds that to about 3e-4)
    np.testing.assert_allclose(image[compare], expected, rtol=1e-3, atol=1e-5)


def ground_uv(camera: Camera, dx: float = 0.0, dy: float = 0.0):
    """The ground's texture coordinates (u, v) = (x, -z) where pixel rays meet y = 0."""
    o, d = centre_rays(camera, dx, dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[..., 1] / d[..., 1]
    p = o + np.where(t > 0, t, 0.0)[..., None] * d
    return np.stack([p[..., 0], -p[..., 2]], -1), (d[..., 1] < 0) & (t > 0)


@pytest.mark.parametrize("wrap, matrix", [
    ("repeat", texture_matrix(20.0, (0.4, 0.5), (0.1, 0.2))),
    ("clamp", texture_matrix(0.0, (0.5, 0.5), (0.5, 0.5))),
    ("mirror", texture_matrix(-35.0, (0.45, 0.35), (0.0, 0.0))),
], ids=["repeat", "clamp", "mirror"])
def test_ground_texture_against_world_position_lookup(checker, wrap, matrix):
    """The ground's texture by world position (u = x, v = -z), transformed and wrapped."""
    env, _, png, colours = checker
    far_away = box_mesh((40.0, 5.0, 40.0), (0.1, 0.1, 0.1), 0.0)      # out of view
    ground = Ground("shadow", height=0.0, colour=(1.0, 1.0, 1.0), texture=png, wrap=wrap,
                    texture_matrix=matrix)
    scene = Scene(env, objects=(SceneObject(far_away, Material("diffuse")),), ground=ground)
    camera = Camera.look_at((0.3, 2.2, 2.0), (0.0, 0.0, -0.5), resolution=(128, 96), fov=60.0)
    image = render_scene(scene, camera=camera, supersample=1, background=(0.0, 0.0, 0.0)).image
    check_checker(image, camera, ground_uv, matrix, wrap, colours)


# --- 6: the fill rule: no cracks, no double coverage -------------------------------------------


def pixel_camera() -> Camera:
    """Orthographic, looking along -z at the plane z = 0: world (x, y) is pixel
    (32 + x, 32 - y), so sample centres sit at half-integer world coordinates."""
    return Camera.look_at((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), ortho=32.0,
                          resolution=(64, 64))


def grid_mesh(xs, ys, z=None):
    """Cells of a grid split along alternating diagonals, wound to face +z."""
    gx, gy = np.meshgrid(np.asarray(xs, float), np.asarray(ys, float), indexing="xy")
    gz = np.zeros_like(gx) if z is None else z(gx, gy)
    vertices = np.stack([gx, gy, gz], -1).reshape(-1, 3)
    nx = len(xs)
    faces = []
    for j in range(len(ys) - 1):
        for i in range(nx - 1):
            a, b, c, d = j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i
            faces += [[a, b, c], [a, c, d]] if (i + j) % 2 == 0 else [[a, b, d], [b, c, d]]
    return vertices, np.asarray(faces)


def sample_centres(camera: Camera):
    rows, cols = np.mgrid[0:camera.height, 0:camera.width].astype(np.float64)
    return cols + 0.5, rows + 0.5


def inside_polygon(x, y, polygon):
    """Signed-distance test of points against a convex counter-clockwise polygon (pixel
    coordinates, y down): (strictly inside, on or near the outline within 1e-6)."""
    distances = []
    for (x0, y0), (x1, y1) in zip(polygon, np.roll(polygon, -1, axis=0)):
        ex, ey = x1 - x0, y1 - y0
        distances.append(((x - x0) * ey - (y - y0) * ex) / math.hypot(ex, ey))
    distances = np.array(distances)
    inside = np.all(distances > 1e-6, axis=0) | np.all(distances < -1e-6, axis=0)
    return inside, np.any(np.abs(distances) <= 1e-6, axis=0)


# interior grid lines through sample centres (half-integers), the outline between them
GRID_X = [-20.25, -15.5, -10.5, -6.5, -2.5, 0.5, 3.5, 8.5, 12.5, 16.5, 19.75]
GRID_Y = [-18.75, -13.5, -9.5, -5.5, -1.5, 1.5, 4.5, 8.5, 11.5, 15.5, 21.25]


def test_grid_covers_every_sample_once_where_edges_cross_sample_centres():
    """Inner grid lines at half-integers: edges (the square cells' diagonals too) and
    vertices lie on sample centres; the outline lies between them."""
    camera = pixel_camera()
    vertices, faces = grid_mesh(GRID_X, GRID_Y)
    counts = coverage_counts(Mesh.from_arrays(vertices, faces), camera)
    x, y = sample_centres(camera)
    wx, wy = x - 32.0, 32.0 - y
    inside = (wx > GRID_X[0]) & (wx < GRID_X[-1]) & (wy > GRID_Y[0]) & (wy < GRID_Y[-1])
    np.testing.assert_array_equal(counts, inside.astype(np.int32))


def test_fan_covers_its_centre_and_spokes_once():
    """A fan about a sample centre whose ring vertices are sample centres too: every spoke
    and the outline pass through sample centres."""
    camera = pixel_camera()
    ring = np.array([(14, 0), (11, 7), (6, 12), (0, 13), (-7, 11), (-12, 5), (-13, -3),
                     (-9, -10), (-3, -14), (4, -13), (10, -9), (13, -4)], float)
    centre = np.array([0.5, -0.5])
    points = np.concatenate([[centre], centre + ring])
    vertices = np.concatenate([points, np.zeros((len(points), 1))], axis=1)
    faces = np.array([[0, 1 + i, 1 + (i + 1) % len(ring)] for i in range(len(ring))])
    counts = coverage_counts(Mesh.from_arrays(vertices, faces), camera)
    x, y = sample_centres(camera)
    outline = np.stack([32.0 + points[1:, 0], 32.0 - points[1:, 1]], -1)
    inside, on_outline = inside_polygon(x, y, outline)
    assert on_outline.sum() >= len(ring)                 # the outline passes through samples
    np.testing.assert_array_equal(counts[~on_outline], inside[~on_outline].astype(np.int32))
    assert counts.max() == 1
    assert counts[32, 32] == 1                           # the centre vertex's own sample


def test_tilted_jittered_grid_in_perspective_has_no_cracks():
    rng = np.random.default_rng(6)
    xs = np.linspace(-1.0, 1.0, 13)
    ys = np.linspace(-1.0, 1.0, 11)
    vertices, faces = grid_mesh(xs, ys)
    interior = (np.abs(vertices[:, 0]) < 1) & (np.abs(vertices[:, 1]) < 1)
    vertices[interior, :2] += rng.uniform(-0.05, 0.05, (interior.sum(), 2))
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, 0.8, -0.6], [0.0, 0.6, 0.8]])
    vertices = vertices @ tilt.T
    camera = Camera.look_at((0.7, 0.4, 3.0), (0.0, 0.0, 0.0), resolution=(96, 80), fov=45.0)
    counts = coverage_counts(Mesh.from_arrays(vertices, faces), camera)
    corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float) @ tilt.T
    rel = corners - camera.eye
    f = 0.5 * camera.height / math.tan(math.radians(camera.fov) / 2)
    depth = rel @ camera.forward
    outline = np.stack([0.5 * camera.width + f * (rel @ camera.right) / depth,
                        0.5 * camera.height - f * (rel @ camera.up) / depth], -1)
    x, y = sample_centres(camera)
    inside, near = inside_polygon(x, y, outline)
    for dx, dy in NUDGES[1:]:                            # samples within 0.003 px of it
        near |= inside_polygon(x + 0.01 * dx, y + 0.01 * dy, outline)[0] != inside
    keep = ~near
    assert inside.sum() > 1500
    np.testing.assert_array_equal(counts[keep], inside[keep].astype(np.int32))


def ray_mesh(vertices, faces, origins, directions):
    """Möller-Trumbore against every triangle, float64: the number of triangles each ray
    meets within barycentric tolerance 1e-9 (edges and vertices count for all who share
    them), the number it meets more than 1e-6 inside, and the y of the nearest hit (NaN
    where none)."""
    v0 = vertices[faces[:, 0]]
    e1 = vertices[faces[:, 1]] - v0
    e2 = vertices[faces[:, 2]] - v0
    hits = np.zeros(len(origins), int)
    strict = np.zeros(len(origins), int)
    y = np.full(len(origins), np.nan)
    for s in range(0, len(origins), 256):
        o, d = origins[s:s + 256, None, :], directions[s:s + 256, None, :]
        p = np.cross(d, e2)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / np.sum(e1 * p, -1)
            q = o - v0
            b1 = np.sum(q * p, -1) * inv
            r = np.cross(q, e1)
            b2 = np.sum(d * r, -1) * inv
            t = np.sum(e2 * r, -1) * inv
        ok = (b1 >= -1e-9) & (b2 >= -1e-9) & (b1 + b2 <= 1 + 1e-9) & (t > 0) & np.isfinite(t)
        hits[s:s + 256] = ok.sum(axis=1)
        strict[s:s + 256] = (ok & (b1 > 1e-6) & (b2 > 1e-6) & (b1 + b2 < 1 - 1e-6)).sum(axis=1)
        t = np.where(ok, t, np.inf).min(axis=1)
        point = origins[s:s + 256] + np.where(np.isfinite(t), t, 0.0)[:, None] * directions[s:s + 256]
        y[s:s + 256] = np.where(np.isfinite(t), point[:, 1], np.nan)
    return hits, strict, y


def wavy_sheet():
    xs = np.linspace(-1.0, 1.0, 13)
    ys = np.linspace(-1.0, 1.0, 13)       # a vertex row at y = 0
    vertices, faces = grid_mesh(xs, ys, lambda x, y: 0.15 * np.sin(1.7 * x + 0.4) * np.cos(1.3 * y))
    normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    return Part(vertices, faces, normals)


SHEET_NUDGES = [(0.0, 0.0), (-0.02, -0.02), (0.02, -0.02), (-0.02, 0.02), (0.02, 0.02)]
"""Sample offsets (pixels) whose rays must agree for a sample to be compared."""


@pytest.fixture(scope="module")
def sheet_view():
    """The sheet, a camera, and per nudge what each sample's ray meets on the sheet."""
    sheet = wavy_sheet()
    camera = Camera.look_at((0.6, 0.9, 3.4), (0.0, 0.0, 0.0), resolution=(80, 80), fov=45.0)
    x, y = sample_centres(camera)
    rays = []
    for dx, dy in SHEET_NUDGES:
        o, d = pixel_rays(camera, x + dx, y + dy)
        hits, strict, hit_y = ray_mesh(sheet.vertices, sheet.faces, o.reshape(-1, 3),
                                       d.reshape(-1, 3))
        rays.append((hits.reshape(x.shape) > 0, strict.reshape(x.shape), hit_y.reshape(x.shape)))
    return sheet, camera, rays


@pytest.mark.parametrize("height", [0.13, 0.0, -0.61],
                         ids=["through-triangles", "through-a-vertex-row", "low"])
def test_clipped_surface_covers_exactly_what_lies_above_the_plane(sheet_view, height):
    sheet, camera, rays = sheet_view
    cut = clip_above(sheet, height)
    assert cut is not None and np.all(cut.vertices[np.unique(cut.faces), 1] >= height - 1e-12)
    whole = coverage_counts(Mesh.from_arrays(sheet.vertices, sheet.faces), camera)
    clipped = coverage_counts(Mesh.from_arrays(cut.vertices, cut.faces, cut.normals), camera)

    seen = rays[0][0]
    above = seen & (rays[0][2] >= height)
    agree = np.all([r[0] == seen for r in rays], axis=0)
    agree &= np.all([np.where(r[0], r[2] >= height, False) == above for r in rays], axis=0)
    # one layer: no ray meets two triangles' interiors
    assert rays[0][1].max() == 1
    assert agree.mean() > 0.9
    assert above[agree].sum() > 300 and (seen & ~above)[agree].sum() > 100
    np.testing.assert_array_equal(whole[agree], seen[agree].astype(np.int32))
    np.testing.assert_array_equal(clipped[agree], above[agree].astype(np.int32))


# --- 7: planar shadows --------------------------------------------------------------------------


PLATE_HALF = 0.5
PLATE_HEIGHT = 1.0
GROUND_GREY = 0.5
SHADOW_STRENGTH = 0.5
SHADOW_MARGIN = 0.06
"""World units kept clear of the shadow's outline: the default light's disk (1 degree of
radius) spreads the penumbra over 2 tan(1 deg) = 0.035 at the plate's height, and the
shadow texture's texels are 1/500 of its extent."""


def plate(y: float, x0: float = 0.0):
    """A horizontal square of edge 1 centred on (x0, y, 0), facing up."""
    h = PLATE_HALF
    vertices = np.array([[x0 - h, y, -h], [x0 + h, y, -h], [x0 + h, y, h], [x0 - h, y, h]])
    faces = np.array([[0, 2, 1], [0, 3, 2]])
    return vertices, faces, np.tile([0.0, 1.0, 0.0], (4, 1))


SHADOW_CAMERA = dict(eye=(-0.2, 0.95, 1.6), target=(-0.5, 0.0, -0.2), up=(0.0, 1.0, 0.0))
"""Below the plate: no ray to the ground passes it, so the whole shadow is in view."""


@pytest.fixture(scope="module")
def grey_env():
    return envmap.EnvironmentMap.from_array(np.ones((32, 64, 3), np.float32), "latlong")


def shadow_render(env, objects, light, background=(0.0, 0.0, 0.0)):
    ground = Ground("shadow", height=0.0, colour=(GROUND_GREY,) * 3,
                    shadow_strength=SHADOW_STRENGTH)
    scene = Scene(env, objects=tuple(SceneObject(o, Material("diffuse")) for o in objects),
                  ground=ground, light=light)
    camera = Camera.look_at(**SHADOW_CAMERA, resolution=(112, 96), fov=80.0)
    image = render_scene(scene, camera=camera, supersample=1, background=background).image
    o, d = centre_rays(camera)
    t = -o[..., 1] / d[..., 1]
    on_ground = (d[..., 1] < 0) & (t > 0)
    points = o + t[..., None] * d
    return image, on_ground, points


def shadow_square_distance(points, light):
    """How far inside the plate's shadow (the square carried along -light to the ground)
    each ground point is: positive inside, negative outside (Chebyshev, world units)."""
    light = np.asarray(light, np.float64) / np.linalg.norm(light)
    shift = -light * PLATE_HEIGHT / light[1]                 # plate -> ground, along -light
    x = points[..., 0] - shift[0]
    z = points[..., 2] - shift[2]
    return PLATE_HALF - np.maximum(np.abs(x), np.abs(z))


@pytest.mark.parametrize("light, centre_x", [((0.0, 1.0, 0.0), 0.0),
                                             ((1.0, 1.0, 0.0), -1.0)],
                         ids=["overhead", "45-degrees"])
def test_plate_shadow_is_its_square_along_the_light(grey_env, light, centre_x):
    image, on_ground, points = shadow_render(grey_env, [plate(PLATE_HEIGHT)], light)
    depth = shadow_square_distance(points, light)
    inside = on_ground & (depth > SHADOW_MARGIN)
    outside = on_ground & (depth < -SHADOW_MARGIN)
    assert inside.sum() > 150 and outside.sum() > 2000
    lit = GROUND_GREY                                        # albedo x E/pi of a map of 1
    np.testing.assert_allclose(image[outside], lit, rtol=1e-3)
    np.testing.assert_allclose(image[inside], lit * (1 - SHADOW_STRENGTH), rtol=1e-3)
    # measured from the shading: the darker ground points span the square, moved by
    # the plate's height times the light's slope (1 unit at 45 degrees)
    dark = on_ground & (image[..., 0] < 0.5 * (lit + lit * (1 - SHADOW_STRENGTH)))
    xs, zs = points[dark][:, 0], points[dark][:, 2]
    span = 0.5 * (xs.max() + xs.min()), xs.max() - xs.min(), zs.max() - zs.min()
    np.testing.assert_allclose(span, (centre_x, 2 * PLATE_HALF, 2 * PLATE_HALF), atol=0.05)


def test_shadow_catcher_keeps_the_shadow_as_alpha(grey_env):
    """Over a transparent background the ground is only its shadow: alpha = the light's
    share the shadow takes, colour none."""
    light = (0.0, 1.0, 0.0)
    image, on_ground, points = shadow_render(grey_env, [plate(PLATE_HEIGHT)], light,
                                             background="transparent")
    assert image.shape[2] == 4
    depth = shadow_square_distance(points, light)
    inside = on_ground & (depth > SHADOW_MARGIN)
    outside = on_ground & (depth < -SHADOW_MARGIN)
    assert inside.sum() > 150 and outside.sum() > 2000
    np.testing.assert_allclose(image[inside], np.broadcast_to((0.0, 0.0, 0.0, SHADOW_STRENGTH),
                                                              image[inside].shape), atol=1e-6)
    np.testing.assert_allclose(image[outside], 0.0, atol=1e-6)


def test_objects_below_the_ground_cast_nothing(grey_env):
    light = (0.0, 1.0, 0.0)
    image, on_ground, points = shadow_render(grey_env, [plate(PLATE_HEIGHT), plate(-0.5, 1.3)],
                                             light)
    depth = shadow_square_distance(points, light)
    # only the plate above the ground darkens it; the one below, at x = 0.8..1.8, does not
    outside = on_ground & (depth < -SHADOW_MARGIN)
    below = outside & (np.abs(points[..., 0] - 1.3) < 0.4) & (np.abs(points[..., 2]) < 0.4)
    assert below.sum() > 100
    np.testing.assert_allclose(image[outside], GROUND_GREY, rtol=1e-3)
    image, on_ground, _ = shadow_render(grey_env, [plate(-0.5)], light)
    np.testing.assert_allclose(image[on_ground], GROUND_GREY, rtol=1e-3)


def test_mirror_ground_reflects_billboards_as_seen_from_the_mirrored_camera(tmp_path):
    """A billboard faces the eye; its reflection is the board facing the mirrored eye (the
    same board: reflection keeps the horizontal direction to the eye), flipped. An even
    colour, so the filtering of either pass does not matter."""
    codes = np.zeros((64, 32, 4), np.uint8)
    codes[...] = (255, 128, 0, 255)
    board = Billboard(write_png(tmp_path / "even.png", codes), **BOARD)
    env, _, _ = linear_env()
    camera = Camera.look_at((1.5, 1.4, 4.5), (0.0, 0.4, 0.0), resolution=(80, 80), fov=55.0)
    mirrored_camera = Camera.look_at(reflect_point(camera.eye), reflect_point((0.0, 0.4, 0.0)),
                                     (0.0, -1.0, 0.0), resolution=(80, 80), fov=55.0)
    seen = render_scene(Scene(env, billboards=(board,),
                              ground=Ground("mirror", height=GROUND_HEIGHT, reflectance=1.0)),
                        camera=camera, supersample=1).image
    alone = render_scene(Scene(env, billboards=(board,), ground=Ground("none")),
                         camera=mirrored_camera, supersample=1).image[:, ::-1]
    _, _, agreed_board, _ = agreed_board_pixels(camera)
    reflected, _, agreed_reflection, _ = agreed_board_pixels(mirrored_camera)
    reflected, agreed_reflection = reflected[:, ::-1], agreed_reflection[:, ::-1]
    board_seen = board_hits(camera)[0]
    on_ground = np.ones_like(board_seen)
    for dx, dy in NUDGES:
        on_ground &= centre_rays(camera, dx, dy)[1][..., 1] < 0
    compare = on_ground & agreed_board & ~board_seen & agreed_reflection
    assert (compare & reflected).sum() > 150
    np.testing.assert_allclose(seen[compare], alone[compare], rtol=2e-5, atol=2e-6)


def test_a_scene_with_nothing_to_show_is_refused_in_one_line(grey_env):
    scene = Scene(grey_env, ground=Ground("shadow", height=0.0))
    with pytest.raises(EnvmapError) as raised:
        render_scene(scene, eye=(0.0, 2.0, 3.0), target=(0.0, 0.0, 0.0), resolution=(16, 16))
    assert "\n" not in str(raised.value)
