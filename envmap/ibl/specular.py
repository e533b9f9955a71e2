"""The specular mip chain: the map blurred by GGX lobes of growing roughness (split sum).

Level k of a chain of ``levels`` has faces of edge ``max(1, size >> k)`` and
perceptual roughness rho_k (from a mapping, or given), and holds, for each
texel-centre direction r (with n = v = r),
``LD(r) = int L(l) D(h) max(0, r.l) dl / int D(h) max(0, r.l) dl``.
A level of roughness 0 is the map itself (a conversion).

The other levels are summed exactly over a mip of the source when that
costs less than sampling (or is small), else computed by GGX sampling with
filtered importance sampling: light directions l are drawn from the lobe's
core by importance and from its tail uniformly in log distance
(:func:`ggx_samples`; a Hammersley set, the same for every texel, turned
about r by a fixed per-texel angle), and each reads the source cube's
solid-angle-weighted pyramid at the level whose texel covers the sample's
footprint m / pdf (its share m of the lobe, Krivanek & Colbert) times K;
the estimate is ``sum L(l) n.l m / sum n.l m``.  Samples read through the seamless sampler, so
there are no edge fix-ups and no special directions.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..environment import EnvironmentMap
from ..errors import ArgumentError
from ..projections.cube import cube_texel_solid_angles
from ._sequence import hammersley
from ._source import check_size, cube_directions, output_preset, source_cube
from .mapping import get_mapping, level_roughness
from .quality import get_ibl_quality

__all__ = ["specular", "ggx_samples", "default_levels", "prepared_split",
           "ROUGHNESS_ATTRIBUTE", "LEVEL_ATTRIBUTE", "MAPPING_ATTRIBUTE", "SAMPLES_ATTRIBUTE",
           "METHOD_ATTRIBUTE"]

ROUGHNESS_ATTRIBUTE = "envmap:roughness"
"""Metadata key of a specular level's perceptual roughness."""
LEVEL_ATTRIBUTE = "envmap:ibl_level"
"""Metadata key of a specular level's index in its chain."""
MAPPING_ATTRIBUTE = "envmap:roughness_mapping"
"""Metadata key of the mapping that gave the roughness (``given`` when given)."""
SAMPLES_ATTRIBUTE = "envmap:ibl_samples"
"""Metadata key of the GGX samples per texel (0: a conversion or the exact sums)."""
METHOD_ATTRIBUTE = "envmap:ibl_method"
"""Metadata key of how a level was made (``map``, ``summed NxN``, ``sampled``, ``exact``)."""

MIN_SUM_FACE = 16
"""Smallest mip face summed over (the clamped cosine needs a few texels per face)."""

SMALLEST_FACE = 8
"""The default chain stops at 8 x 8 faces (Filament stops at 16)."""

NS_PER_GGX_SAMPLE = 45.0
"""Serial cost of one importance sample (one bilinear read; measured 40-50 ns)."""

NS_PER_GGX_PAIR = 0.7
"""Serial cost of one (output, source texel) pair of the GGX sums (measured 0.6-0.8 ns)."""

NS_PER_BORDER_TEXEL = 30.0
"""Serial cost of sampling one border texel of the bordered pyramid."""

_SOURCES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def default_levels(size: int) -> int:
    """Levels of a chain whose level 0 has faces of ``size``: down to 8 x 8 faces."""
    count = 1
    while (size >> count) >= SMALLEST_FACE:
        count += 1
    return count


BRIGHT_FACTOR = 8.0
"""Values above this many times the map's mean (per channel) are summed exactly, not sampled."""

BRIGHT_MAX = 4096
"""Most source texels summed exactly per level (the threshold rises to keep to it)."""


@dataclass(frozen=True)
class BorderedPyramid:
    """A cube's mip chain, each face with a one-texel seamless border, for the sampler.

    Attributes
    ----------
    levels : (M,) float32
        Level l is (6, s_l + 2, s_l + 2, C), flattened, one after another.
    offsets : (L,) int64
    sizes : (L,) int64
        Face edge of each level without its border (halving down to 1).
    """

    levels: np.ndarray
    offsets: np.ndarray
    sizes: np.ndarray


def face_chain(faces: np.ndarray) -> list[np.ndarray]:
    """The box-filtered, solid-angle-weighted mip chain of six power-of-two faces, to 1 x 1.

    As :func:`envmap.sampling.mipmap.cube_mip_chain` (each texel the
    solid-angle-weighted mean of the four under it, so flux is kept), in
    NumPy from the faces' solid angles alone.

    Parameters
    ----------
    faces : (6, N, N, C) float32

    Returns
    -------
    list of (6, N / 2^k, N / 2^k, C) float32, level 0 (``faces`` itself) first
    """
    levels = [faces]
    size = faces.shape[1]
    omega = cube_texel_solid_angles(size)
    weighted = faces.astype(np.float64) * omega[None, ..., None]
    while size > 1:
        half = size // 2
        # the four texels under each: strided adds, not a reduction over a 6-d view
        weighted = (weighted[:, 0::2, 0::2] + weighted[:, 0::2, 1::2]
                    + weighted[:, 1::2, 0::2] + weighted[:, 1::2, 1::2])
        omega = omega[0::2, 0::2] + omega[0::2, 1::2] + omega[1::2, 0::2] + omega[1::2, 1::2]
        levels.append((weighted / omega[None, ..., None]).astype(np.float32))
        size = half
    return levels


def bordered_pyramid(chain: list[np.ndarray], basis: np.ndarray) -> BorderedPyramid:
    """A cube's mip chain (``openexr`` faces) with a one-texel seamless border on each face.

    A border texel holds the map seen along its centre's direction on the
    face's extended plane, read by the seamless bilinear sampler
    (:func:`envmap.convert.sample`) from the same level.
    """
    from ..convert import sample
    from ..kernels.jit import threads_for

    parts, sizes = [], []
    for level in chain:
        size = level.shape[1]
        edge = size + 2
        bordered = np.zeros((6, edge, edge, level.shape[-1]), dtype=np.float32)
        bordered[:, 1:-1, 1:-1] = level
        ring = np.ones((edge, edge), dtype=bool)
        ring[1:-1, 1:-1] = False
        rows, cols = np.nonzero(ring)
        a = 2.0 * (cols - 0.5) / size - 1.0
        b = 2.0 * (rows - 0.5) / size - 1.0
        dirs = (basis[:, None, 0] + a[None, :, None] * basis[:, None, 1]
                - b[None, :, None] * basis[:, None, 2])                 # (6, R, 3)
        level_map = EnvironmentMap(level, "faces", "openexr")
        with threads_for(dirs.size * NS_PER_BORDER_TEXEL):    # a ring: little work
            bordered[:, rows, cols] = sample(level_map, dirs)
        parts.append(bordered.reshape(-1))
        sizes.append(size)
    lengths = [part.size for part in parts]
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return BorderedPyramid(np.concatenate(parts), offsets, np.asarray(sizes, dtype=np.int64))


@dataclass(frozen=True)
class Split:
    """A source cube split into a clamped part (sampled) and its bright remainder (summed).

    Attributes
    ----------
    cube : EnvironmentMap
        The map, every value clamped to at most ``threshold``, as a
        power-of-two ``faces`` cube (``openexr``).
    dirs : (K, 3) float64
        Centres of the input's texels that were above it.
    values : (K, C) float64
        What was taken off them.
    omega : (K,) float64
        Their solid angles.
    threshold : float
    pyramid : BorderedPyramid
        Of ``cube``.
    chain : list of (6, n, n, C) float32
        The mip chain of ``cube`` (clamped).
    texels : (3, K) int64
        Face, row and column of the level-0 texel of ``cube`` holding each
        of ``dirs``.
    """

    cube: EnvironmentMap
    dirs: np.ndarray
    values: np.ndarray
    omega: np.ndarray
    threshold: float
    pyramid: BorderedPyramid
    chain: list
    texels: np.ndarray

    def full_level(self, index: int) -> np.ndarray:
        """Level ``index`` of the mip chain of ``cube`` with the remainder added back.

        The chain is linear, so that is the clamped level plus each bright
        texel's value x solid angle over the solid angle of the level's texel
        that holds it (flux kept), without a second chain.
        """
        level = self.chain[index]
        if not self.dirs.shape[0]:
            return level
        size = level.shape[1]
        face, row, col = self.texels[0], self.texels[1] >> index, self.texels[2] >> index
        share = self.omega / cube_texel_solid_angles(size)[row, col]
        full = level.astype(np.float64)
        np.add.at(full, (face, row, col), self.values * share[:, None])
        return full.astype(np.float32)


def _bright_texels(env: EnvironmentMap) -> tuple[np.ndarray, float]:
    """Flat indices of the input's texels above the threshold, and the threshold."""
    flat = env.pixels.reshape(-1, env.channels)
    omega = env.solid_angles().reshape(-1).astype(np.float64)
    peak = np.zeros(flat.shape[0], dtype=np.float32)
    flux = 0.0
    for ch in range(env.channels):        # channel by channel: no (M, C) float64 copies
        column = flat[:, ch]
        column = np.where(np.isfinite(column), column, np.float32(0.0))
        np.maximum(peak, column, out=peak)
        flux = max(flux, float(omega @ column.astype(np.float64)))
    threshold = BRIGHT_FACTOR * flux / (4.0 * math.pi)
    if np.count_nonzero(peak > threshold) > BRIGHT_MAX:
        threshold = float(np.partition(peak, peak.size - BRIGHT_MAX - 1)[peak.size - BRIGHT_MAX - 1])
    if not threshold > 0.0:
        return np.zeros(0, np.int64), threshold
    return np.flatnonzero(peak > threshold), threshold


def _cube_texels(dirs: np.ndarray, basis: np.ndarray, axis_cell: np.ndarray, size: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face, row, column) of the texels of a ``faces`` cube of edge ``size`` holding ``dirs``."""
    major = np.argmax(np.abs(dirs), axis=1)
    negative = dirs[np.arange(dirs.shape[0]), major] < 0
    face = axis_cell[2 * major + negative]
    frames = basis[face]                                               # (K, 3, 3)
    along = np.einsum("kj,kj->k", dirs, frames[:, 0])
    a = np.einsum("kj,kj->k", dirs, frames[:, 1]) / along
    b = -np.einsum("kj,kj->k", dirs, frames[:, 2]) / along
    col = np.clip(np.floor((a + 1) * 0.5 * size), 0, size - 1).astype(np.int64)
    row = np.clip(np.floor((b + 1) * 0.5 * size), 0, size - 1).astype(np.int64)
    return face, row, col


def split_bright(env: EnvironmentMap, quality: str) -> Split:
    """Split off the input's texels above :data:`BRIGHT_FACTOR` x its mean radiance.

    A sun of 1e4 over a few texels would make the importance samples that hit
    it fireflies and those that miss it lose its energy, and resampling it
    into a cube would move its energy; taken off the input (at most
    :data:`BRIGHT_MAX` texels, at their own directions and exact solid
    angles) and summed exactly, it does neither, and the clamped rest, which
    is resampled and sampled, has a small variance.  Level 0 gets the
    remainder back, added to the cube texels that hold those directions
    (flux kept).
    """
    bright, threshold = _bright_texels(env)
    flat = env.pixels.reshape(-1, env.channels)
    if bright.size:
        height, width = env.image.shape[:2]
        row, col = np.divmod(bright, width)
        uv = np.stack([(col + 0.5) / width, (row + 0.5) / height], axis=1)
        dirs, valid = env.projection.to_direction(uv, (height, width))
        omega = env.solid_angles().reshape(-1)[bright]
        keep = valid & (omega > 0)
        bright, dirs, omega = bright[keep], dirs[keep], omega[keep]
        values = flat[bright].astype(np.float64)
        values = np.where(np.isfinite(values), values, 0.0) - np.minimum(values, threshold)
        clamped = env.with_pixels(np.minimum(env.pixels, np.float32(threshold)), env.layout,
                                  env.preset)
    else:
        dirs, values, omega = np.zeros((0, 3)), np.zeros((0, env.channels)), np.zeros(0)
        clamped = env
    cube = source_cube(clamped, quality)
    tables = cube.projection.tables(cube.image.shape[:2])
    chain = face_chain(cube.pixels)
    texels = np.stack(_cube_texels(dirs, tables.basis, tables.axis_cell, cube.size)) \
        if bright.size else np.zeros((3, 0), np.int64)
    return Split(cube, np.ascontiguousarray(dirs, dtype=np.float64),
                 np.ascontiguousarray(values, dtype=np.float64),
                 np.ascontiguousarray(omega, dtype=np.float64), threshold,
                 bordered_pyramid(chain, tables.basis), chain, texels)


def prepared_split(env: EnvironmentMap, quality: str) -> Split:
    """:func:`split_bright` of a map, made once per map and quality."""
    cached = _SOURCES.get(env)
    if cached is not None and quality in cached:
        return cached[quality]
    split = split_bright(env, quality)
    _SOURCES.setdefault(env, {})[quality] = split
    return split


def lobe_integral(roughness: float) -> float:
    """W = int D_GGX(h) max(0, r.l) dl over the sphere, in closed form (4 at alpha -> 0, 1 at 1).

    With c = r.l = 2 t - 1, t = (r.h)^2, dl = 2 pi dc = 4 pi dt:
    ``W = 4 a^2 int_{1/2}^{1} (2t - 1) / ((a^2 - 1) t + 1)^2 dt``
    ``= 4 a^2 / b^2 [2 ln u + (2 + b) / u]`` from u = (a^2 + 1) / 2 to a^2, b = a^2 - 1.
    """
    a2 = float(roughness) ** 4
    b = a2 - 1.0
    if abs(b) < 1e-4:
        return 1.0 + (2.0 / 3.0) * b   # first-order expansion about alpha = 1
    def primitive(u: float) -> float:
        return 2.0 * math.log(u) + (2.0 + b) / u
    return 4.0 * a2 / (b * b) * (primitive(a2) - primitive(0.5 * (a2 + 1.0)))


CORE_MASS = 0.8
"""Share of the lobe (in the sampled measure D(h) (r.h)) drawn as its core, r.h near 1."""

TAIL_SHARE = 0.5
"""Share of a level's samples spent on the rest, the tail (measured: 0.5 beats 0.4 and 0.65;
both halves are then powers of two, the Hammersley set's best counts)."""

TAIL_MIN_TAN = 0.5
"""No separate tail when the core already reaches tan(theta_h) = 0.5 (alpha >= 1/4)."""


def _lobe_points(alpha2: float, xi: np.ndarray, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Light directions (K, 3) in r's frame at GGX coordinates xi and their pdf(l) = D(h) / 4."""
    cos_h2 = (1.0 - xi) / (1.0 + (alpha2 - 1.0) * xi)
    cos_h = np.sqrt(cos_h2)
    sin_h = np.sqrt(np.maximum(0.0, 1.0 - cos_h2))
    cos_l = 2.0 * cos_h2 - 1.0
    denom = (alpha2 - 1.0) * cos_h2 + 1.0
    pdf = alpha2 / (np.pi * denom * denom) / 4.0
    dirs = np.stack([2.0 * cos_h * sin_h * np.cos(phi), 2.0 * cos_h * sin_h * np.sin(phi),
                     cos_l], axis=1)
    return dirs, pdf


def ggx_samples(roughness: float, count: int, lod_bias: float) -> np.ndarray:
    """The samples of one level, in the frame whose z is r = n = v.

    In the GGX coordinate ``xi = tan^2 / (alpha^2 + tan^2)`` of theta_h
    (the share of the lobe's measure D(h) (r.h) inside theta_h; r.l >= 0
    is ``xi <= xi_1 = 1 / (1 + alpha^2)``), the lobe is split in two:

    * the core, ``xi < CORE_MASS`` (theta_h up to atan(2 alpha)), drawn by
      importance, a Hammersley set of ``count / 2`` points, uniform in xi;
    * the tail, from there to r.l = 0, a Hammersley set of the other
      ``count / 2`` points uniform in ``log tan(theta_h)``: a sample at
      distance theta covers a patch about as wide as theta, so the tail,
      a small share of the lobe spread over most of the hemisphere, is
      read at the right scale everywhere instead of by a few samples on
      the face-sized mips (measured against the exact mode, level 1 of a
      256 chain: 1024 importance samples 0.18 % RMS, 256 split ones 0.14 %).

    A lobe whose core already reaches tan(theta_h) = :data:`TAIL_MIN_TAN`
    has no tail: all samples are its core, up to r.l = 0.  Each sample
    carries its share m of the lobe (the xi-width of its stratum), and its
    footprint is m / pdf(l) (Krivanek & Colbert), pdf(l) = D(h) / 4.

    Parameters
    ----------
    roughness : float
        Perceptual roughness (> 0); alpha = roughness^2.
    count : int
        Samples drawn (a power of two keeps both halves Hammersley's best).
    lod_bias : float
        Added to each sample's mip level.

    Returns
    -------
    (S, 5) float64
        lx, ly, lz, weight (n.l times count m), and
        ``0.5 log2(m / pdf(l)) + lod_bias``.
    """
    alpha2 = float(roughness) ** 4
    xi_top = 1.0 / (1.0 + alpha2)
    core_tan = math.sqrt(alpha2 * CORE_MASS / (1.0 - CORE_MASS))
    tail = 0 if core_tan >= TAIL_MIN_TAN or count < 2 else int(round(count * TAIL_SHARE))
    core = count - tail
    xi_core = CORE_MASS if tail else xi_top
    points = hammersley(core)
    xi = xi_core * points[:, 0]
    phi = 2.0 * np.pi * points[:, 1]
    share = np.full(core, xi_core / core)
    if tail:
        points = hammersley(tail)
        span = math.log(1.0 / core_tan)

        def xi_at(u: np.ndarray) -> np.ndarray:
            t2 = (core_tan * np.exp(span * u)) ** 2
            return t2 / (alpha2 + t2)

        edges = np.arange(tail + 1) / tail
        xi = np.concatenate([xi, xi_at(points[:, 0])])
        phi = np.concatenate([phi, 2.0 * np.pi * points[:, 1]])
        share = np.concatenate([share, np.diff(xi_at(edges))])
    dirs, pdf = _lobe_points(alpha2, xi, phi)
    table = np.column_stack([dirs, dirs[:, 2] * share * count,
                             0.5 * np.log2(share / pdf) + lod_bias])
    return np.ascontiguousarray(table[dirs[:, 2] > 0.0])


def _prefilter(split: Split, dirs: np.ndarray, roughness: float, count: int,
               lod_bias: float) -> np.ndarray:
    """LD by importance sampling the clamped cube, plus the bright remainder summed."""
    from ..kernels.ibl import prefilter_gather
    from ..kernels.jit import threads_for

    pyramid = split.pyramid
    tables = split.cube.projection.tables(split.cube.image.shape[:2])
    table = ggx_samples(roughness, count, lod_bias)
    out = np.zeros((dirs.shape[0], split.cube.channels), dtype=np.float64)
    with threads_for(dirs.shape[0] * table.shape[0] * NS_PER_GGX_SAMPLE):
        prefilter_gather(pyramid.levels, pyramid.offsets, pyramid.sizes, tables.basis,
                         tables.axis_cell, dirs, table, True, out)
    return out + _bright_sums(split, dirs, roughness)


def _level_zero(env: EnvironmentMap, face: int, preset: str, quality: str, exact: bool
                ) -> np.ndarray:
    """The map itself at ``face``: a mip of the source cube when one has that size, else a
    conversion (always a conversion for the exact mode)."""
    from ..projections.cube import rearrangement

    if not exact:
        split = prepared_split(env, quality)
        size = split.cube.size
        if face <= size and not face & (face - 1):
            level = split.full_level(size.bit_length() - face.bit_length())
            if preset == "openexr":
                return level
            index, _ = rearrangement("faces", "openexr", "faces", preset, face)
            flat = level.reshape(-1, level.shape[-1])
            return flat[index.ravel()].reshape(level.shape)
    return env.convert("faces", size=face, preset=preset, quality=quality, nan="zero").pixels


def _mip_face(roughness: float, source_face: int, core_texels: float) -> int:
    """Face edge of the smallest mip whose texels are at most 1/``core_texels`` of the lobe's
    core (2 alpha radians across; :attr:`.quality.IblQuality.core_texels`)."""
    alpha = float(roughness) ** 2
    wanted = 0.5 * math.pi * core_texels / (2.0 * alpha)
    face = MIN_SUM_FACE
    while face < wanted and face < source_face:
        face *= 2
    return min(face, source_face)


def _lanes(values: np.ndarray) -> np.ndarray:
    """(G, M) float64: (M, C) values channel by channel, zero rows up to a multiple of 4."""
    from ..kernels.ibl import LANES

    rows = -(-values.shape[1] // LANES) * LANES
    out = np.zeros((rows, values.shape[0]), dtype=np.float64)
    out[:values.shape[1]] = values.T
    return out


def _sources(dirs: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(4, M) float64: rows x, y, z of ``dirs`` (M, 3) and the solid angles ``omega`` (M,)."""
    return np.ascontiguousarray(np.vstack([np.asarray(dirs, np.float64).T,
                                           np.asarray(omega, np.float64)[None]]))


def _summed(split: Split, dirs: np.ndarray, roughness: float, face: int) -> np.ndarray:
    """LD by exact sums over every texel of the clamped cube's mip of edge ``face``,
    plus the bright remainder summed at full resolution."""
    from ..kernels.ibl import ggx_sums
    from ..kernels.jit import threads_for

    small = split.chain[split.cube.size.bit_length() - face.bit_length()]
    omega = np.broadcast_to(cube_texel_solid_angles(face), (6, face, face)).reshape(-1)
    sources = _sources(cube_directions(face, "openexr"), omega)
    values = _lanes(small.reshape(-1, small.shape[-1]).astype(np.float64))
    out = np.zeros((dirs.shape[0], small.shape[-1]), dtype=np.float64)
    with threads_for(float(dirs.shape[0]) * sources.shape[1] * NS_PER_GGX_PAIR):
        ggx_sums(dirs, sources, values, float(roughness) ** 2, True, out)
    return out + _bright_sums(split, dirs, roughness)


def _bright_sums(split: Split, dirs: np.ndarray, roughness: float) -> np.ndarray:
    """The bright remainder's share of LD: its exact sum over the lobe's integral."""
    from ..kernels.ibl import ggx_sums
    from ..kernels.jit import threads_for

    extra = np.zeros((dirs.shape[0], split.values.shape[1]), dtype=np.float64)
    if split.dirs.shape[0]:
        with threads_for(dirs.shape[0] * split.dirs.shape[0] * NS_PER_GGX_PAIR):
            ggx_sums(dirs, _sources(split.dirs, split.omega), _lanes(split.values),
                     float(roughness) ** 2, False, extra)
    return extra / lobe_integral(roughness)


def _roughness_list(levels: int | None, roughness: Sequence[float] | None, mapping: str,
                    size: int) -> tuple[list[float], str]:
    if roughness is not None:
        values = [float(value) for value in roughness]
        if not values or any(not 0.0 <= value <= 1.0 for value in values):
            raise ArgumentError(f"`roughness` must be values in [0, 1]; got {list(roughness)}")
        if levels is not None and levels != len(values):
            raise ArgumentError(f"`levels` is {levels} but `roughness` gives {len(values)} values")
        return values, "given"
    get_mapping(mapping)
    count = default_levels(size) if levels is None else check_size("levels", levels)
    if count > size.bit_length():
        raise ArgumentError(f"a chain with {size}-texel faces has at most {size.bit_length()} "
                            f"levels; got {count}")
    return level_roughness(mapping, count, size), mapping


def specular(
    env: EnvironmentMap,
    size: int = 256,
    levels: int | None = None,
    roughness: Sequence[float] | None = None,
    mapping: str = "filament",
    quality: str = "balanced",
    *,
    preset: str | None = None,
    samples: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[EnvironmentMap]:
    """The GGX-prefiltered specular mip chain of a map, one cube map per level.

    Parameters
    ----------
    env : EnvironmentMap
        Any layout.
    size : int
        Face edge of level 0; level k has ``max(1, size >> k)``.
    levels : int, optional
        Number of levels; default down to 8 x 8 faces (6 for 256).
    roughness : sequence of float, optional
        The perceptual roughness of each level, given directly (then
        ``mapping`` is not used and ``levels`` is its length).
    mapping : str
        A key of :data:`envmap.ibl.MAPPINGS`: the roughness of each level.
    quality : {"fast", "balanced", "best", "exact"}
        :data:`envmap.ibl.IBL_QUALITY`.
    preset : str, optional
        Face convention of the output cubes (default: the input cube's, or
        ``openexr``).
    samples : int, optional
        GGX samples per texel, overriding the quality level's.
    progress : callable, optional
        ``progress(levels_done, levels)``.

    Returns
    -------
    list of EnvironmentMap
        Layout ``faces``, pixels (6, n_k, n_k, C) float32; each level's
        ``metadata`` records its roughness (``envmap:roughness``), index,
        mapping and sample count.
    """
    size = check_size("size", size)
    level = get_ibl_quality(quality)
    preset = output_preset(env, preset)
    values, mapping_used = _roughness_list(levels, roughness, mapping, size)
    count = level.samples if samples is None else check_size("samples", samples)
    if level.name == "exact":
        from .exact import check_exact

        check_exact(6 * max((max(1, size >> k) ** 2 for k, rho in enumerate(values) if rho > 0),
                            default=0), env)
    chain = []
    for index, rho in enumerate(values):
        face = max(1, size >> index)
        used = 0
        method = "exact" if level.name == "exact" else "map"
        if rho == 0.0:
            pixels = _level_zero(env, face, preset, level.convert, level.name == "exact")
            method = "map"
        elif level.name == "exact":
            from .exact import exact_specular

            pixels = exact_specular(env, face, rho, preset).astype(np.float32)
        else:
            dirs = cube_directions(face, preset)
            split = prepared_split(env, level.convert)
            sum_face = _mip_face(rho, split.cube.size, level.core_texels)
            pairs = dirs.shape[0] * 6.0 * sum_face ** 2
            sampled_ns = dirs.shape[0] * count * NS_PER_GGX_SAMPLE
            if pairs <= max(level.sum_pairs, sampled_ns / NS_PER_GGX_PAIR):
                pixels = _summed(split, dirs, rho, sum_face).reshape(6, face, face, -1)
                method = f"summed {sum_face}x{sum_face}"
            else:
                pixels = _prefilter(split, dirs, rho, count, level.lod_bias).reshape(
                    6, face, face, -1)
                used = count
                method = "sampled"
        metadata = {**env.metadata, ROUGHNESS_ATTRIBUTE: float(rho), LEVEL_ATTRIBUTE: index,
                    MAPPING_ATTRIBUTE: mapping_used, SAMPLES_ATTRIBUTE: used,
                    METHOD_ATTRIBUTE: method}
        chain.append(EnvironmentMap(np.ascontiguousarray(pixels, dtype=np.float32), "faces",
                                    preset, env.channel_names, env.alpha_channel, metadata))
        if progress is not None:
            progress(index + 1, len(values))
    return chain
