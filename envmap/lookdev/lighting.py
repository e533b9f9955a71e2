"""Image-based lighting of surfaces: what a map gives the materials, prepared once.

A :class:`Lighting` holds, for one environment map and one set of materials,
only what their shading reads:

* the **irradiance** cube ``E(n)/pi`` (:func:`envmap.ibl.irradiance`, 32 x 32
  faces), when a diffuse or plastic material is present;
* **prefiltered specular** levels (:func:`envmap.ibl.specular`, the split sum
  with n = v = r): one cube per distinct roughness present, plus roughness 0,
  which is the map itself; or, when roughness comes from a texture, a whole
  chain whose roughness values come from a mapping, so that any roughness
  falls between two levels;
* the **DFG table** (:func:`envmap.ibl.dfg_table`), made once per process.

Each level's face edge follows its roughness: the lobe's width is about
alpha = roughness^2 radians, and a level has faces whose texels are at most
1 / :data:`TEXELS_PER_ALPHA` of that (a power of two, at most the map's own
resolution and the quality's largest face), so rough levels are small.

Lightings are cached per map (weakly: the cache forgets a map nobody
holds), roughness set and options, so every frame of a turntable reuses
one.  A map whose pixels are changed in place after a Lighting was made
from it keeps its old Lighting: make a new map.
"""

from __future__ import annotations

import functools
import math
import time
import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from ..environment import EnvironmentMap
from ..errors import RenderError

__all__ = ["Lighting", "SpecularLevel", "LIGHTING_QUALITY", "level_face", "dfg_lookup_table",
           "IRRADIANCE_FACE", "DFG_SIZE", "DFG_SAMPLES", "CHAIN_MAPPING", "CHAIN_LEVELS", "MIN_FACE"]

IRRADIANCE_FACE = 32
"""Face edge of the irradiance cube (the clamped cosine is smooth: 32 x 32 faces hold it)."""

DFG_SIZE = 64
"""Entries per axis of the DFG table (it is smooth; bilinear between 64 x 64 entries)."""

DFG_SAMPLES = 1024
"""Samples per entry of the DFG table: measured against a dense integral, its bilinear lookup
is within 2.0e-3 (mean 2.0e-4) with 1024 and 1.95e-3 (1.6e-4) with envmap.ibl's 4096 -- the
interpolation dominates -- at a quarter of the time (0.13 s instead of 0.5 s)."""

CHAIN_MAPPING = "filament"
"""Roughness mapping of the chain made for textured roughness (envmap.ibl.specular's default)."""

CHAIN_LEVELS = 6
"""Levels of that chain (envmap.ibl.specular's default for 256 x 256 faces):
roughness 0, 0.11, 0.23, 0.37, 0.55, 1."""

MIN_FACE = 8
"""Smallest face edge of a prefiltered level."""

TEXELS_PER_ALPHA = {"fast": 1.0, "balanced": 2.0, "best": 4.0}
"""Texels across alpha radians (the lobe's width) on a level's faces, per quality."""

MAX_FACE = {"fast": 64, "balanced": 128, "best": 256}
"""Largest face edge of a prefiltered level, per quality."""

LIGHTING_QUALITY = tuple(TEXELS_PER_ALPHA)
"""The ``quality`` names :meth:`Lighting.prepare` accepts (those of envmap.ibl but ``exact``)."""

_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class SpecularLevel:
    """One prefiltered level.

    Attributes
    ----------
    roughness : float
        Perceptual roughness (alpha = roughness^2).
    cube : EnvironmentMap
        ``faces`` cube of the prefiltered radiance; for roughness 0, the map itself
        (any layout).
    face : int
        Face edge (0 for the map itself).
    seconds : float
        Time taken to make it.
    """

    roughness: float
    cube: EnvironmentMap
    face: int
    seconds: float


def _source_face(env: EnvironmentMap) -> int:
    """Face edge of a cube of about the map's own resolution (a power of two)."""
    if env.layout == "faces":
        texels = 6 * env.size * env.size
    else:
        height, width = env.image.shape[:2]
        texels = height * width
    edge = max(1, int(math.sqrt(texels / 6.0)))
    return 1 << (edge.bit_length() - 1)


def level_face(roughness: float, source_face: int, quality: str = "balanced") -> int:
    """Face edge of the prefiltered level of a roughness.

    The smallest power of two whose texels (pi/2 / face radians) are at most
    1 / ``TEXELS_PER_ALPHA[quality]`` of alpha = roughness^2, within
    [:data:`MIN_FACE`, min(``MAX_FACE[quality]``, ``source_face``)].

    Parameters
    ----------
    roughness : float
        In (0, 1].
    source_face : int
        Face edge of a cube of the map's own resolution.
    quality : str

    Returns
    -------
    int
    """
    alpha = max(float(roughness) ** 2, 1e-6)
    wanted = 0.5 * math.pi * TEXELS_PER_ALPHA[quality] / alpha
    largest = max(MIN_FACE, min(MAX_FACE[quality], source_face))
    face = MIN_FACE
    while face < wanted and face < largest:
        face *= 2
    return min(face, largest)


@functools.lru_cache(maxsize=4)
def dfg_lookup_table(size: int = DFG_SIZE) -> np.ndarray:
    """:func:`envmap.ibl.dfg_table` of ``size`` (:data:`DFG_SAMPLES` samples an entry), made
    once per process (it depends on nothing).

    Returns
    -------
    (size, size, 2) float32, read-only
        Row j is roughness (j + 0.5) / size, column i is n.v = (i + 0.5) / size;
        channel 0 the scale A of F0, channel 1 the bias B.
    """
    from .. import ibl

    table = np.ascontiguousarray(ibl.dfg_table(size, samples=DFG_SAMPLES), dtype=np.float32)
    table.flags.writeable = False
    return table


def _roughness_set(values: Iterable[float]) -> tuple[float, ...]:
    out = set()
    for value in values:
        try:
            rho = float(value)
        except (TypeError, ValueError):
            raise RenderError(f"roughness must be a number in [0, 1]; got {value!r}") from None
        if not 0.0 <= rho <= 1.0:
            raise RenderError(f"roughness must be in [0, 1]; got {value!r}")
        out.add(rho)
    return tuple(sorted(out))


def _as_directions(name: str, dirs: np.ndarray) -> np.ndarray:
    dirs = np.asarray(dirs)
    if dirs.ndim != 2 or dirs.shape[1] != 3:
        raise RenderError(f"`{name}` must have shape (N, 3); got {dirs.shape}")
    return dirs


@dataclass(frozen=True, eq=False)
class Lighting:
    """What a map gives the materials of a scene: irradiance, prefiltered levels, DFG.

    Made by :meth:`prepare`; every lookup takes and returns (N, ...) arrays,
    float32.

    Attributes
    ----------
    levels : tuple of SpecularLevel
        Sorted by roughness; the first is roughness 0, the map itself.
    irradiance_cube : EnvironmentMap or None
        E(n)/pi, ``faces`` of :data:`IRRADIANCE_FACE`; None when not asked for.
    dfg_table : (S, S, 2) float32
    quality : str
    textured_roughness : bool
        The levels are a whole chain (any roughness is interpolated).
    seconds : dict of str to float
        Time taken by each part: ``irradiance``, ``specular``, ``dfg``, ``total``.
    """

    levels: tuple[SpecularLevel, ...]
    irradiance_cube: EnvironmentMap | None
    dfg_table: np.ndarray
    quality: str
    textured_roughness: bool
    seconds: dict

    @classmethod
    def prepare(
        cls,
        env: EnvironmentMap,
        roughness_values: Iterable[float] = (),
        *,
        textured_roughness: bool = False,
        needs_irradiance: bool = True,
        quality: str = "balanced",
        progress: Callable[[int, int], None] | None = None,
    ) -> Lighting:
        """The Lighting of a map for the roughness values present, cached.

        Parameters
        ----------
        env : EnvironmentMap
            Any layout.
        roughness_values : iterable of float
            Perceptual roughness of every glossy material present (duplicates
            are fine); one level is made per distinct value, plus roughness 0
            (the map itself).
        textured_roughness : bool
            Roughness comes from a texture: add a whole chain (the
            :data:`CHAIN_MAPPING` mapping, :data:`CHAIN_LEVELS` levels) so any
            roughness is interpolated between two levels.
        needs_irradiance : bool
            Make the irradiance cube (a diffuse or plastic material is present).
        quality : {"fast", "balanced", "best"}
            The IBL quality of every part, and the level face edges
            (:data:`TEXELS_PER_ALPHA`, :data:`MAX_FACE`).
        progress : callable, optional
            ``progress(done, total)`` over the cubes made (not called on a cache hit).

        Returns
        -------
        Lighting
            The cached one when this map was prepared with the same values and
            options before.

        Raises
        ------
        RenderError
            For a roughness outside [0, 1] or an unknown quality.
        """
        if quality not in TEXELS_PER_ALPHA:
            raise RenderError(f"unknown lighting quality {quality!r}; expected one of "
                              f"{', '.join(LIGHTING_QUALITY)}")
        values = set(_roughness_set(roughness_values)) - {0.0}    # 0 is always there
        textured = bool(textured_roughness)
        key = (tuple(sorted(values)), textured, bool(needs_irradiance), quality)
        per_map = _CACHE.get(env)
        if per_map is not None and key in per_map:
            return per_map[key]
        lighting = cls._make(env, values, textured, bool(needs_irradiance), quality, progress)
        _CACHE.setdefault(env, {})[key] = lighting
        return lighting

    @classmethod
    def _make(cls, env: EnvironmentMap, values: set[float], textured: bool,
              needs_irradiance: bool, quality: str,
              progress: Callable[[int, int], None] | None) -> Lighting:
        from .. import ibl

        start = time.perf_counter()
        if textured:
            values |= set(ibl.level_roughness(CHAIN_MAPPING, CHAIN_LEVELS,
                                              MIN_FACE << (CHAIN_LEVELS - 1)))
        values.discard(0.0)
        rough = sorted(values)
        total = len(rough) + int(needs_irradiance)
        done = 0
        seconds = {"irradiance": 0.0, "specular": 0.0, "dfg": 0.0}
        # Level 0 is the map itself; holding a shallow copy (the same pixels) keeps the
        # cache's weak key free to go.
        itself = env.with_pixels(env.pixels, env.layout, env.preset)
        levels = [SpecularLevel(0.0, itself, 0, 0.0)]
        source = _source_face(env)
        for rho in rough:
            face = level_face(rho, source, quality)
            began = time.perf_counter()
            cube = ibl.specular(env, size=face, roughness=[rho], quality=quality)[0]
            took = time.perf_counter() - began
            levels.append(SpecularLevel(rho, cube, face, took))
            seconds["specular"] += took
            done += 1
            if progress is not None:
                progress(done, total)
        irradiance_cube = None
        if needs_irradiance:
            began = time.perf_counter()
            irradiance_cube = ibl.irradiance(env, IRRADIANCE_FACE, quality)
            seconds["irradiance"] = time.perf_counter() - began
            done += 1
            if progress is not None:
                progress(done, total)
        began = time.perf_counter()
        table = dfg_lookup_table(DFG_SIZE)
        seconds["dfg"] = time.perf_counter() - began
        seconds["total"] = time.perf_counter() - start
        return cls(tuple(levels), irradiance_cube, table, quality, textured, seconds)

    @functools.cached_property
    def _dfg_channels(self) -> tuple[np.ndarray, np.ndarray]:
        """The table's scale and bias, each flattened (row-major) and contiguous."""
        return tuple(np.ascontiguousarray(self.dfg_table[..., c]).reshape(-1)  # type: ignore[return-value]
                     for c in range(2))

    @property
    def roughness_levels(self) -> tuple[float, ...]:
        """Roughness of each level, ascending, 0 first."""
        return tuple(level.roughness for level in self.levels)

    @property
    def cube_count(self) -> int:
        """Cubes made: prefiltered levels (not the map itself) and the irradiance cube."""
        return len(self.levels) - 1 + int(self.irradiance_cube is not None)

    def describe(self) -> list[str]:
        """One line per part: what was made, its face edge and the time it took."""
        lines = [f"level roughness {level.roughness:.3f}: "
                 + (f"{level.face}x{level.face} faces, {level.seconds:.2f} s"
                    if level.face else "the map itself")
                 for level in self.levels]
        if self.irradiance_cube is not None:
            lines.append(f"irradiance: {IRRADIANCE_FACE}x{IRRADIANCE_FACE} faces, "
                         f"{self.seconds['irradiance']:.2f} s")
        lines.append(f"DFG table: {self.dfg_table.shape[0]}^2, {self.seconds['dfg']:.2f} s")
        lines.append(f"total: {self.seconds['total']:.2f} s")
        return lines

    def irradiance(self, normals: np.ndarray) -> np.ndarray:
        """E(n)/pi: the radiance leaving a white Lambertian surface of normal n.

        Parameters
        ----------
        normals : (N, 3) array_like
            Unit normals.

        Returns
        -------
        (N, C) float32
        """
        from ..convert import sample

        if self.irradiance_cube is None:
            raise RenderError("this lighting has no irradiance (prepared with "
                              "needs_irradiance=False); a diffuse or plastic material needs it")
        return sample(self.irradiance_cube, _as_directions("normals", normals), "bilinear")

    def prefiltered(self, directions: np.ndarray, roughness: np.ndarray | float) -> np.ndarray:
        """LD(r): the prefiltered radiance along reflected directions, per roughness.

        Linear in roughness between the two nearest levels (a roughness
        equal to a level's reads that level alone; beyond the last level, the
        last level).  Roughness 0 reads the map itself, bilinearly.

        Parameters
        ----------
        directions : (N, 3) array_like
            Unit reflected directions.
        roughness : (N,) array_like or float

        Returns
        -------
        (N, C) float32
        """
        from ..convert import sample

        dirs = _as_directions("directions", directions)
        count = dirs.shape[0]
        rho = np.broadcast_to(np.asarray(roughness, dtype=np.float32), (count,))
        known = np.asarray(self.roughness_levels, dtype=np.float32)
        channels = self.levels[0].cube.channels
        if count == 0:
            return np.zeros((0, channels), dtype=np.float32)
        low, high = float(rho.min()), float(rho.max())
        if low == high:                                   # one roughness: one or two lookups
            where = float(np.interp(low, known, np.arange(known.size, dtype=np.float64)))
            first = int(math.floor(where))
            share = np.float32(where - first)
            out = sample(self.levels[first].cube, dirs, "bilinear")
            if share > 0.0:
                out *= np.float32(1.0) - share
                out += share * sample(self.levels[first + 1].cube, dirs, "bilinear")
            return out
        position = np.interp(np.nan_to_num(rho, nan=0.0), known,
                             np.arange(known.size, dtype=np.float32)).astype(np.float32)
        floor = np.floor(position)
        frac = position - floor
        # group the samples by the level below them (a radix sort of small ints), so each
        # group reads its two levels in one contiguous run
        key = floor.astype(np.int16)
        order = np.argsort(key, kind="stable")
        bounds = np.searchsorted(key[order], np.arange(known.size + 1))
        grouped = dirs[order]
        shares = frac[order]
        result = np.empty((count, channels), dtype=np.float32)
        for k in range(known.size):
            start, stop = int(bounds[k]), int(bounds[k + 1])
            if start == stop:
                continue
            part = sample(self.levels[k].cube, grouped[start:stop], "bilinear")
            share = shares[start:stop]
            if k + 1 < known.size and share.any():
                upper = sample(self.levels[k + 1].cube, grouped[start:stop], "bilinear")
                upper -= part
                upper *= share[:, None]
                part += upper
            result[start:stop] = part
        out = np.empty_like(result)
        out[order] = result
        return out

    def dfg(self, n_dot_v: np.ndarray, roughness: np.ndarray | float) -> np.ndarray:
        """(A, B), the scale and bias of F0, bilinear in the DFG table.

        Parameters
        ----------
        n_dot_v : (N,) array_like
            Clamped to the table's first and last column centres.
        roughness : (N,) array_like or float
            Perceptual roughness, clamped likewise.

        Returns
        -------
        (N, 2) float32
        """
        size = self.dfg_table.shape[0]
        nv = np.asarray(n_dot_v, dtype=np.float32).reshape(-1)
        rho = np.asarray(roughness, dtype=np.float32)
        top = np.float32(size - 1)
        # fmin/fmax send NaN to the bound, so every index stays in the table
        x = np.fmin(np.fmax(nv * np.float32(size) - np.float32(0.5), np.float32(0.0)), top)
        corner = np.fmin(np.floor(x), np.float32(size - 2))    # float32: no float64 promotion
        i0 = corner.astype(np.intp)                           # intp: take() is slow on int32
        fx = x - corner
        out = np.empty((nv.size, 2), dtype=np.float32)
        if rho.ndim == 0 or (rho.size and rho.min() == rho.max()):
            # one roughness: blend its two rows once, then interpolate along n.v only
            y = min(max(float(rho.reshape(-1)[0]) * size - 0.5, 0.0), size - 1.0)
            j0 = min(int(y), size - 2)
            row = self.dfg_table[j0] + (self.dfg_table[j0 + 1] - self.dfg_table[j0]) * np.float32(
                y - j0)
            for channel in range(2):
                line = np.ascontiguousarray(row[:, channel])
                left = line.take(i0)
                out[:, channel] = left + (line.take(i0 + 1) - left) * fx
            return out
        rho = np.broadcast_to(rho, nv.shape)
        y = np.fmin(np.fmax(rho * np.float32(size) - np.float32(0.5), np.float32(0.0)), top)
        corner = np.fmin(np.floor(y), np.float32(size - 2))
        j0 = corner.astype(np.intp)
        fy = y - corner
        index = j0 * size + i0
        for channel, flat in enumerate(self._dfg_channels):
            upper = flat.take(index)
            upper += (flat.take(index + 1) - upper) * fx
            lower = flat.take(index + size)
            lower += (flat.take(index + size + 1) - lower) * fx
            out[:, channel] = upper + (lower - upper) * fy
        return out
