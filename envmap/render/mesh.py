"""Triangle meshes for the preview renderer: loading, cleaning, normals.

:func:`load_mesh` reads OBJ, PLY, STL, OFF and glTF/GLB files through
trimesh; :meth:`Mesh.from_arrays` wraps arrays. Either way the result is a
:class:`Mesh` the renderer can draw whatever the input held:

* **Normals.** The file's vertex normals are used when it has them. Otherwise
  (or for the vertices whose stored normal is zero or not finite) smooth
  normals are computed, each vertex's being the sum of the unit normals of
  the triangles around it weighted by the triangle's angle at that vertex.
  Before computing them, vertices at exactly the same position are merged,
  so an STL triangle soup or an OBJ with texture seams still comes out
  smooth.
* **Orientation.** Each triangle's winding is made to agree with its vertex
  normals, so the geometric normal and the shading normals point to the same
  side (the renderer's test for back faces relies on it).
* **Bad input.** Triangles with repeated or out-of-range indices, or with
  zero area, cover nothing and are dropped (logged at debug level).
  Triangles touching a non-finite vertex are dropped with a warning.
  Non-manifold edges need no special care: the renderer draws triangles
  one by one.
* **Scale.** Geometry is also kept in a *unit frame*: shifted to the centre
  of its bounding box and scaled so its bounding sphere has radius about 1.
  The renderer works there, so coordinates of 1e-200 or 1e200 are drawn
  the same as coordinates of 1. A warning says when the coordinates are so
  far from the origin, relative to the mesh's size, that float64 vertex
  positions are visibly quantised.

Public names
------------
:class:`Mesh`, :func:`load_mesh`, :func:`as_mesh`, :func:`smooth_normals`,
:data:`MESH_EXTENSIONS`, :class:`MeshError`.
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import EnvmapWarning, MeshError

__all__ = ["Mesh", "MeshError", "load_mesh", "as_mesh", "smooth_normals", "MESH_EXTENSIONS"]

log = logging.getLogger("envmap")

MESH_EXTENSIONS: tuple[str, ...] = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
"""File types :func:`load_mesh` reads."""

DEGENERATE_AREA = 1e-24
"""Twice the area, in the unit frame, below which a triangle counts as degenerate."""

PRECISION_WARNING = 1e-9
"""Warn when the mesh's size is below this fraction of its distance from the origin."""


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh ready to render.

    Attributes
    ----------
    vertices : (V, 3) float64
        Positions in the file's (world) coordinates.
    faces : (F, 3) int64
        Vertex indices of each triangle, wound so that the geometric normal
        ``(v1 - v0) x (v2 - v0)`` points to the side of the vertex normals.
    normals : (V, 3) float64
        Unit vertex normals.
    unit_vertices : (V, 3) float64
        Positions in the unit frame: ``(vertices / magnitude - centre) / radius``.
    magnitude : float
        Power of two that brings the largest coordinate into [0.5, 1].
    centre : (3,) float64
        Bounding-box centre after dividing by ``magnitude``.
    radius : float
        Bounding-sphere radius (about the box centre) after dividing by ``magnitude``.
    normals_from_file : bool
        True when the normals came from the input (a few zero or non-finite
        ones may have been replaced, with a warning).
    source : str or None
        Where the mesh was read from.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    normals: NDArray[np.float64]
    unit_vertices: NDArray[np.float64]
    magnitude: float
    centre: NDArray[np.float64]
    radius: float
    normals_from_file: bool = False
    source: str | None = None

    # --- construction --------------------------------------------------------

    @classmethod
    def from_arrays(
        cls,
        vertices: ArrayLike,
        faces: ArrayLike,
        normals: ArrayLike | None = None,
        *,
        source: str | None = None,
    ) -> Mesh:
        """Clean arrays into a :class:`Mesh` (see the module notes).

        Parameters
        ----------
        vertices : (V, 3) array_like of float
        faces : (F, 3) array_like of int
            Triangles as vertex indices.
        normals : (V, 3) array_like of float, optional
            Vertex normals; need not be unit length. Zero or non-finite
            entries are replaced by computed smooth normals (with a warning).
        source : str, optional
            Name used in messages.

        Returns
        -------
        Mesh

        Raises
        ------
        MeshError
            Wrong shapes, out-of-range indices, or nothing left to draw.

        Warns
        -----
        EnvmapWarning
            Triangles touching non-finite vertices were dropped; stored
            normals were replaced; coordinates are too far from the origin
            for float64 to place the vertices exactly.
        """
        name = source or "mesh"
        vertices = np.asarray(vertices, dtype=np.float64)
        faces_in = np.asarray(faces)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise MeshError(f"{name}: `vertices` must have shape (V, 3); got {vertices.shape}")
        if faces_in.ndim != 2 or faces_in.shape[1] != 3:
            raise MeshError(f"{name}: `faces` must have shape (F, 3) (triangles); "
                            f"got {faces_in.shape}")
        if faces_in.size and not np.issubdtype(faces_in.dtype, np.integer):
            raise MeshError(f"{name}: `faces` must hold integer vertex indices; "
                            f"got {faces_in.dtype}")
        faces_in = faces_in.astype(np.int64)
        if faces_in.size and (faces_in.min() < 0 or faces_in.max() >= len(vertices)):
            raise MeshError(f"{name}: `faces` index vertices outside 0..{len(vertices) - 1}")
        if normals is not None:
            normals = np.asarray(normals, dtype=np.float64)
            if normals.shape != vertices.shape:
                raise MeshError(f"{name}: `normals` must have the shape of `vertices` "
                                f"{vertices.shape}; got {normals.shape}")

        finite = np.all(np.isfinite(vertices), axis=1)
        keep = np.all(finite[faces_in], axis=1) if faces_in.size else np.zeros(0, bool)
        if not keep.all():
            warnings.warn(f"{name}: dropped {int((~keep).sum())} triangle(s) with non-finite "
                          "vertex coordinates", EnvmapWarning, stacklevel=2)
        faces_in = faces_in[keep]
        if len(faces_in) == 0:
            raise MeshError(f"{name}: the mesh has no triangles with finite vertices to draw")

        magnitude, centre, radius, unit = _unit_frame(vertices, faces_in, name)

        # drop triangles that cannot cover anything: repeated indices or no area
        repeated = ((faces_in[:, 0] == faces_in[:, 1]) | (faces_in[:, 1] == faces_in[:, 2])
                    | (faces_in[:, 0] == faces_in[:, 2]))
        double_area = np.linalg.norm(_face_cross(unit, faces_in), axis=1)
        degenerate = repeated | ~(double_area > DEGENERATE_AREA)
        if degenerate.any():
            log.debug("%s: dropped %d degenerate triangle(s) (repeated vertices or zero area)",
                      name, int(degenerate.sum()))
            faces_in = faces_in[~degenerate]
        if len(faces_in) == 0:
            raise MeshError(f"{name}: every triangle of the mesh is degenerate (zero area)")

        from_file = normals is not None
        if normals is None:
            faces_in = _consistent_winding(unit, faces_in, name)
            normals = smooth_normals(unit, faces_in, merge=True)
        else:
            normals = _unit_rows(normals)
            used = np.zeros(len(vertices), bool)
            used[faces_in] = True
            bad = used & ~np.any(normals != 0.0, axis=1)
            if bad.any():
                warnings.warn(
                    f"{name}: {int(bad.sum())} vertex normal(s) in the file are zero or not "
                    "finite; replaced by computed smooth normals", EnvmapWarning, stacklevel=2)
                computed = smooth_normals(unit, _consistent_winding(unit, faces_in, name),
                                          merge=True)
                normals[bad] = computed[bad]
        faces_out = _orient_to_normals(unit, faces_in, normals)
        return cls(vertices, faces_out, normals, unit, magnitude, centre, radius, from_file,
                   source)

    # --- frames ----------------------------------------------------------------

    def to_unit(self, points: ArrayLike) -> NDArray[np.float64]:
        """World points in the unit frame.

        Parameters
        ----------
        points : (..., 3) array_like of float

        Returns
        -------
        (..., 3) float64
        """
        points = np.asarray(points, dtype=np.float64)
        return (points / self.magnitude - self.centre) / self.radius

    def from_unit(self, points: ArrayLike) -> NDArray[np.float64]:
        """Unit-frame points in world coordinates.

        Parameters
        ----------
        points : (..., 3) array_like of float

        Returns
        -------
        (..., 3) float64
            Infinite where world coordinates overflow.
        """
        points = np.asarray(points, dtype=np.float64)
        with np.errstate(over="ignore"):
            return (points * self.radius + self.centre) * self.magnitude

    @property
    def world_scale(self) -> float:
        """World length of one unit-frame unit (may be inf for extreme meshes)."""
        with np.errstate(over="ignore"):
            return float(np.float64(self.radius) * np.float64(self.magnitude))

    @cached_property
    def used(self) -> NDArray[np.int64]:
        """(U,) int64 indices of the vertices some triangle uses, sorted."""
        return np.unique(self.faces)

    @property
    def bounds(self) -> NDArray[np.float64]:
        """(2, 3) float64 world bounding box of the vertices used by triangles."""
        used = self.vertices[self.used]
        return np.stack([used.min(axis=0), used.max(axis=0)])

    def __repr__(self) -> str:
        origin = f", source={self.source!r}" if self.source else ""
        normals = "file" if self.normals_from_file else "computed"
        return (f"Mesh({len(self.vertices)} vertices, {len(self.faces)} triangles, "
                f"{normals} normals{origin})")


# --- helpers ---------------------------------------------------------------------


def _face_cross(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """(F, 3) ``(v1 - v0) x (v2 - v0)`` of each triangle."""
    p0, p1, p2 = (vertices[faces[:, i]] for i in range(3))
    return np.cross(p1 - p0, p2 - p0)


def _unit_rows(vectors: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows scaled to unit length without overflow; zero or non-finite rows become 0."""
    scale = np.max(np.abs(vectors), axis=1, keepdims=True)
    ok = np.all(np.isfinite(vectors), axis=1, keepdims=True) & (scale > 0)
    safe = np.where(ok, vectors / np.where(ok, scale, 1.0), 0.0)
    length = np.linalg.norm(safe, axis=1, keepdims=True)
    return np.where(length > 0, safe / np.where(length > 0, length, 1.0), 0.0)


def _unit_frame(vertices, faces, name):
    """Power-of-two magnitude, box centre, sphere radius and unit-frame positions."""
    used = vertices[np.unique(faces)]
    largest = float(np.max(np.abs(used)))
    magnitude = 1.0 if largest == 0.0 else math.ldexp(1.0, math.frexp(largest)[1])
    scaled = used / magnitude                         # exact: division by a power of two
    low, high = scaled.min(axis=0), scaled.max(axis=0)
    centre = 0.5 * low + 0.5 * high
    radius = float(np.max(np.linalg.norm(scaled - centre, axis=1)))
    if not radius > 0.0:
        raise MeshError(f"{name}: every vertex of the mesh is at the same point")
    extent = float(np.max(high - low))
    if extent < PRECISION_WARNING * float(np.max(np.abs(scaled))):
        digits = max(0, int(15.9 + math.log10(extent / float(np.max(np.abs(scaled))))))
        warnings.warn(
            f"{name}: the mesh is {extent * magnitude:.3g} across but {largest:.3g} from the "
            f"origin; float64 keeps only about {digits} significant digits of its vertex "
            "positions, so facets may be visibly snapped", EnvmapWarning, stacklevel=3)
    if np.any((used != 0.0) & (np.abs(used) < np.finfo(np.float64).tiny)):
        warnings.warn(f"{name}: some vertex coordinates are subnormal (below 2.2e-308) and "
                      "have lost precision", EnvmapWarning, stacklevel=3)
    unit = (vertices / magnitude - centre) / radius
    unit[~np.all(np.isfinite(unit), axis=1)] = 0.0   # vertices no kept triangle uses
    return magnitude, centre, radius, unit


def smooth_normals(vertices: ArrayLike, faces: ArrayLike, *, merge: bool = True) -> NDArray[np.float64]:
    """Angle-weighted smooth vertex normals.

    Each vertex gets the sum of the unit geometric normals of its triangles,
    each weighted by the triangle's interior angle at the vertex, normalised.

    Parameters
    ----------
    vertices : (V, 3) array_like of float
    faces : (F, 3) array_like of int
        Triangles; winding decides the side the normals point to.
    merge : bool
        Sum over every vertex at the same position (so coincident but
        separately indexed vertices share one normal).

    Returns
    -------
    (V, 3) float64
        Unit normals; zero for vertices no non-degenerate triangle uses.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if merge:
        _, index = np.unique(vertices, axis=0, return_inverse=True)
        index = index.reshape(-1)
        groups = int(index.max()) + 1 if len(index) else 0
    else:
        index = np.arange(len(vertices))
        groups = len(vertices)
    p = [vertices[faces[:, i]] for i in range(3)]                       # 3 x (F, 3)
    face_normal = _unit_rows(np.cross(p[1] - p[0], p[2] - p[0]))         # (F, 3)
    total = np.zeros((groups, 3))
    for corner in range(3):
        a = p[(corner + 1) % 3] - p[corner]
        b = p[(corner + 2) % 3] - p[corner]
        # the interior angle, robust for slivers: atan2(|a x b|, a . b)
        angle = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
        weighted = face_normal * angle[:, None]                           # (F, 3)
        target = index[faces[:, corner]]
        for axis in range(3):
            total[:, axis] += np.bincount(target, weighted[:, axis], minlength=groups)
    return _unit_rows(total[index])


def _orient_to_normals(vertices, faces, normals) -> NDArray[np.int64]:
    """Faces with v1 and v2 swapped where the winding disagrees with the vertex normals."""
    cross = _face_cross(vertices, faces)
    mean = normals[faces[:, 0]] + normals[faces[:, 1]] + normals[faces[:, 2]]
    flip = np.einsum("ij,ij->i", cross, mean) < 0.0
    faces = faces.copy()
    faces[flip, 1], faces[flip, 2] = faces[flip, 2], faces[flip, 1].copy()
    return np.ascontiguousarray(faces)


def _consistent_winding(vertices, faces, name) -> NDArray[np.int64]:
    """Faces turned over where they disagree with their neighbours' winding.

    Consistently wound neighbours traverse their shared edge in opposite
    directions, so a directed edge that occurs twice (vertices at the same
    position counting as one) is a disagreement. Such meshes are re-wound by
    a walk over neighbouring triangles (trimesh's ``fix_winding``) before
    smooth normals are computed, with a warning; without it the normals
    would cancel where the windings clash.
    """
    _, index = np.unique(vertices, axis=0, return_inverse=True)
    merged = index.reshape(-1)[faces]                                    # (F, 3)
    directed = np.concatenate([merged[:, [0, 1]], merged[:, [1, 2]], merged[:, [2, 0]]])
    _, counts = np.unique(directed, axis=0, return_counts=True)
    clashes = int((counts > 1).sum())
    if not clashes:
        return faces
    trimesh = import_trimesh()
    from trimesh.repair import fix_winding

    fixed = trimesh.Trimesh(vertices=np.zeros((int(index.max()) + 1, 3)), faces=merged,
                            process=False)
    fixed.vertices = _first_of_groups(vertices, index.reshape(-1))
    fix_winding(fixed)
    new = np.asarray(fixed.faces)
    same = np.zeros(len(faces), bool)
    for shift in range(3):
        same |= np.all(np.roll(new, shift, axis=1) == merged, axis=1)
    flipped = ~same
    warnings.warn(
        f"{name}: neighbouring triangles disagreed on their winding along {clashes} edge(s); "
        f"turned {int(flipped.sum())} triangle(s) over before computing smooth normals",
        EnvmapWarning, stacklevel=4)
    faces = faces.copy()
    faces[flipped] = faces[flipped][:, [0, 2, 1]]
    return faces


def _first_of_groups(vertices, index) -> NDArray[np.float64]:
    """(G, 3) one position per group of coincident vertices."""
    out = np.zeros((int(index.max()) + 1, 3))
    out[index] = vertices
    return out


# --- files -------------------------------------------------------------------------


def load_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Read a mesh file (OBJ, PLY, STL, OFF, glTF or GLB) through trimesh.

    Binary PLY files of triangles are read without trimesh, with the same
    result (:mod:`envmap.render._ply`): importing trimesh takes longer than
    a preview's frame.

    Scenes (glTF, multi-object OBJ) are flattened with their node transforms
    applied to positions and normals. Vertex normals stored in the file are
    used; see :class:`Mesh` for the rest. Text parts of the file that are
    not UTF-8 are read as Latin-1 (see :func:`_utf8_bytes`).

    Parameters
    ----------
    path : path
        One of :data:`MESH_EXTENSIONS`.

    Returns
    -------
    Mesh

    Raises
    ------
    MeshError
        The file is missing, has an unsupported extension, cannot be parsed,
        or holds no triangles.
    """
    path = Path(path)
    name = str(path)
    if not path.exists():
        raise MeshError(f"{name}: no such mesh file")
    if path.is_dir():
        raise MeshError(f"{name}: expected a mesh file, found a directory")
    if path.suffix.lower() not in MESH_EXTENSIONS:
        found = f"extension {path.suffix!r}" if path.suffix else "no extension"
        raise MeshError(f"{name}: unsupported mesh type ({found}); expected one of "
                        f"{', '.join(MESH_EXTENSIONS)}")
    if path.suffix.lower() == ".ply":
        from ._ply import read_triangle_ply

        try:
            arrays = read_triangle_ply(path.read_bytes())
        except OSError:
            arrays = None                   # trimesh reports it below
        if arrays is not None and len(arrays[1]):
            return Mesh.from_arrays(*arrays, source=name)
    trimesh = import_trimesh()
    try:
        with warnings.catch_warnings(), _signals_redelivered():
            warnings.simplefilter("ignore")
            loaded = _load_file(trimesh, path)
    except Exception as error:  # trimesh raises many types for malformed files
        message = " ".join(str(error).split()) or type(error).__name__
        raise MeshError(f"{name}: cannot read mesh: {message}") from error
    parts = _mesh_parts(loaded, trimesh)
    if not parts:
        raise MeshError(f"{name}: the file holds no triangles")
    vertices = np.concatenate([p[0] for p in parts])
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    faces = np.concatenate([p[1] + o for p, o in zip(parts, offsets)])
    if all(p[2] is not None for p in parts):
        normals = np.concatenate([p[2] for p in parts])
    elif any(p[2] is not None for p in parts):
        # keep the stored normals of the parts that have them
        normals = np.concatenate([
            p[2] if p[2] is not None else smooth_normals(p[0], p[1], merge=True) for p in parts])
    else:
        normals = None
    if len(faces) == 0:
        raise MeshError(f"{name}: the file holds no triangles")
    return Mesh.from_arrays(vertices, faces, normals, source=name)


TEXT_MESH_EXTENSIONS = (".obj", ".off")
"""Mesh formats that are text throughout (ASCII STL and PLY headers are text too)."""

STL_HEADER = 84
"""Bytes before the triangles of a binary STL (80 free bytes and a uint32 count)."""
STL_TRIANGLE = 50
"""Bytes per triangle of a binary STL."""


def _as_utf8(data: bytes) -> bytes:
    """``data`` if it is UTF-8, else the same text read as Latin-1 and encoded in UTF-8.

    Mesh formats are ASCII except for comments and names, so a byte that is
    not UTF-8 can only be in those; Latin-1 (where every byte is a character)
    keeps the file readable without guessing its encoding.
    """
    try:
        data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1").encode("utf-8")
    return data


def _binary_stl(data: bytes) -> bool:
    """Whether ``data`` has the exact length of the binary STL its header announces."""
    if len(data) < STL_HEADER:
        return False
    count = int.from_bytes(data[80:STL_HEADER], "little")
    return len(data) == STL_HEADER + STL_TRIANGLE * count


def _utf8_bytes(suffix: str, data: bytes) -> bytes | None:
    """The file's bytes with its text parts in UTF-8, or None for a format left as it is.

    trimesh decodes text as UTF-8 and, when that fails, guesses the encoding
    with the optional module ``charset_normalizer``; handing it UTF-8 keeps
    loading independent of that module.
    """
    if suffix in TEXT_MESH_EXTENSIONS or (suffix == ".stl" and not _binary_stl(data)):
        return _as_utf8(data)
    if suffix == ".ply":
        end = data.find(b"end_header")
        line_end = data.find(b"\n", end) if end >= 0 else -1
        if line_end >= 0:
            return _as_utf8(data[:line_end + 1]) + data[line_end + 1:]
    return None


def _load_file(trimesh: Any, path: Path) -> Any:
    """``trimesh.load`` of a mesh file without processing, text parts given as UTF-8."""
    suffix = path.suffix.lower()
    if suffix in (".gltf", ".glb"):
        return trimesh.load(str(path), process=False)
    from trimesh.resolvers import FilePathResolver

    data = _utf8_bytes(suffix, path.read_bytes())
    if data is None:
        return trimesh.load(str(path), process=False)
    return trimesh.load(io.BytesIO(data), file_type=suffix[1:], process=False,
                        resolver=FilePathResolver(str(path)))


def import_trimesh() -> Any:
    """``import trimesh``, interruptible.

    trimesh guards its optional imports with ``except BaseException``, so a
    KeyboardInterrupt raised while it imports is swallowed: the import goes
    on and leaves placeholders that fail later (with a TypeError). Here the
    signal is delivered again once the import returns, and a module
    imported half is dropped from ``sys.modules``, so that the next import
    starts afresh.
    """
    try:
        with _signals_redelivered() as received:
            import trimesh
    except BaseException:
        if received:
            for name in [name for name in sys.modules
                         if name == "trimesh" or name.startswith("trimesh.")]:
                del sys.modules[name]
        raise
    return trimesh


REDELIVERED_SIGNALS = ("SIGINT", "SIGTERM")
"""Signals :func:`_signals_redelivered` watches, where the platform has them."""


@contextlib.contextmanager
def _signals_redelivered() -> Iterator[list[tuple[int, FrameType | None]]]:
    """Make SIGINT and SIGTERM reach their Python handlers through code that swallows them.

    Inside the block a signal goes to its handler at once, as usual; if the
    handler's exception (KeyboardInterrupt, SystemExit) does not come out of
    the block (third-party code catching ``BaseException`` swallowed it, or
    turned it into another error), the handler is called again when the
    block ends. Only Python handlers are wrapped (Python's default for
    SIGINT is one: it raises KeyboardInterrupt); ignored or default-action
    signals are left alone, and so is everything outside the main thread,
    which cannot set handlers. The block gets the list of signals received
    (number and frame).
    """
    received: list[tuple[int, FrameType | None]] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous: dict[int, Callable[[int, FrameType | None], Any]] = {}

    def deliver(signum: int, frame: FrameType | None) -> None:
        received.append((signum, frame))
        previous[signum](signum, frame)

    for name in REDELIVERED_SIGNALS:
        signum = getattr(signal, name, None)
        handler = None if signum is None else signal.getsignal(signum)
        if signum is not None and callable(handler):
            previous[signum] = handler
            signal.signal(signum, deliver)
    delivered = False
    try:
        yield received
    except (KeyboardInterrupt, SystemExit):
        delivered = True                    # the handler's exception came through
        raise
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        if received and not delivered:
            signum, frame = received[0]
            previous[signum](signum, frame)


def stored_normals(geometry: Any) -> NDArray[np.float64] | None:
    """The vertex normals a trimesh loader read from the file, if any.

    trimesh keeps loaded normals in its cache and recomputes them when they
    are missing; reading the cache (before anything invalidates it) is the
    only way to tell the two apart.
    """
    cache = getattr(getattr(geometry, "_cache", None), "cache", None)
    normals = cache.get("vertex_normals") if isinstance(cache, dict) else None
    if normals is None:
        return None
    normals = np.array(normals, dtype=np.float64)
    return normals if normals.shape == np.shape(geometry.vertices) else None


def _mesh_parts(loaded: Any, trimesh: Any) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None]]:
    """(vertices, faces, normals or None) of every triangle mesh in a loaded object."""
    if isinstance(loaded, trimesh.Trimesh):
        normals = stored_normals(loaded)
        return [(np.array(loaded.vertices, np.float64), np.array(loaded.faces, np.int64),
                 normals)] if len(loaded.faces) else []
    if not isinstance(loaded, trimesh.Scene):
        return []
    parts = []
    for node in loaded.graph.nodes_geometry:
        transform, geometry_name = loaded.graph[node]
        geometry = loaded.geometry.get(geometry_name)
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue
        normals = stored_normals(geometry)
        vertices = np.array(geometry.vertices, np.float64)
        matrix = np.asarray(transform, np.float64)
        linear = matrix[:3, :3]
        vertices = vertices @ linear.T + matrix[:3, 3]
        faces = np.array(geometry.faces, np.int64)
        if np.linalg.det(linear) < 0:           # a mirroring transform reverses windings
            faces = faces[:, [0, 2, 1]]
        if normals is not None:
            normals = normals @ np.linalg.inv(linear)   # inverse transpose, as row vectors
        parts.append((vertices, faces, normals))
    return parts


def as_mesh(mesh: Any) -> Mesh:
    """A :class:`Mesh` from a Mesh, a path, a trimesh.Trimesh or a (vertices, faces) pair.

    Parameters
    ----------
    mesh : Mesh, path, trimesh.Trimesh or ((V, 3), (F, 3)[, (V, 3)]) tuple
        Anything with ``vertices`` and ``faces`` works as a trimesh does.

    Returns
    -------
    Mesh

    Raises
    ------
    MeshError
        For anything else, or a mesh that cannot be drawn.
    """
    if isinstance(mesh, Mesh):
        return mesh
    if isinstance(mesh, (str, os.PathLike)):
        return load_mesh(mesh)
    if isinstance(mesh, tuple) and len(mesh) in (2, 3):
        return Mesh.from_arrays(*mesh)
    vertices = getattr(mesh, "vertices", None)
    faces = getattr(mesh, "faces", None)
    if vertices is not None and faces is not None:
        return Mesh.from_arrays(vertices, faces, stored_normals(mesh))
    raise MeshError(f"cannot use {type(mesh).__name__} as a mesh; expected a Mesh, a file path, "
                    "a trimesh.Trimesh or a (vertices, faces[, normals]) tuple")
