"""Binary PLY triangle meshes read with NumPy alone, so a render need not import trimesh.

Importing trimesh (and the SciPy and networkx modules it imports) takes
longer than a warm render's frame.  Binary PLY files whose faces are all
triangles, the common case, are read here in a few array operations;
:func:`read_triangle_ply` returns None for everything else (ASCII, other
polygons, list properties elsewhere, short files), which
:func:`envmap.render.mesh.load_mesh` then hands to trimesh as before.
What it returns is what trimesh's loader returns for the same file without
processing: positions and normals as float64, faces as int64, no vertex
merged or dropped.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["read_triangle_ply", "PLY_TYPES"]

PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
             "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
             "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
             "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
"""PLY scalar type names -> NumPy type codes (without byte order)."""

BYTE_ORDERS = {"binary_little_endian": "<", "binary_big_endian": ">"}
FACE_LISTS = ("vertex_indices", "vertex_index")
"""Names of the face element's list of vertex indices."""
NORMALS = ("nx", "ny", "nz")
HEADER_LIMIT = 1 << 16
"""Bytes searched for ``end_header``."""

Arrays = tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64] | None]


def _header(data: bytes) -> tuple[list[str], int] | None:
    """The header's lines and the offset of the body, or None without a PLY header."""
    if not data.startswith(b"ply"):
        return None
    end = data.find(b"end_header", 0, HEADER_LIMIT)
    if end < 0:
        return None
    body = data.find(b"\n", end)
    if body < 0:
        return None
    lines = data[:end].decode("latin-1").splitlines()
    return [line.strip() for line in lines], body + 1


def _elements(lines: list[str]) -> tuple[str, list[tuple[str, int, list[tuple[str, ...]]]]] | None:
    """(format, [(element, count, [property words...])]), or None when not understood."""
    fmt = None
    elements: list[tuple[str, int, list[tuple[str, ...]]]] = []
    for line in lines[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements:
            elements[-1][2].append(tuple(words[1:]))
        else:
            return None
    return (fmt, elements) if fmt is not None else None


def _record_dtype(properties: list[tuple[str, ...]], order: str,
                  list_name: str | None) -> np.dtype | None:
    """The dtype of one record; the one list allowed (``list_name``) as a count and 3 indices."""
    fields: list[tuple[str, str] | tuple[str, str, tuple[int]]] = []
    for words in properties:
        if len(words) == 2 and words[0] in PLY_TYPES:
            fields.append((words[1], order + PLY_TYPES[words[0]]))
        elif (len(words) == 4 and words[0] == "list" and words[3] == list_name
              and words[1] in PLY_TYPES and words[2] in PLY_TYPES
              and PLY_TYPES[words[1]][0] in "iu" and PLY_TYPES[words[2]][0] in "iu"):
            fields.append(("__count", order + PLY_TYPES[words[1]]))
            fields.append((list_name, order + PLY_TYPES[words[2]], (3,)))
        else:
            return None
    names = [field[0] for field in fields]
    if len(set(names)) != len(names):
        return None
    return np.dtype(fields)


def read_triangle_ply(data: bytes) -> Arrays | None:
    """(vertices, faces, normals or None) of a binary PLY of triangles, else None.

    Parameters
    ----------
    data : bytes
        The whole file.

    Returns
    -------
    vertices : (V, 3) float64
    faces : (F, 3) int64
        Vertex indices as stored (not checked: :meth:`Mesh.from_arrays` does).
    normals : (V, 3) float64 or None
        ``nx, ny, nz`` when the vertices have all three.

    None when the file is not a binary PLY whose only list property is the
    faces' vertex indices, every face a triangle, with the bytes its header
    announces.
    """
    header = _header(data)
    if header is None:
        return None
    lines, offset = header
    parsed = _elements(lines)
    if parsed is None or parsed[0] not in BYTE_ORDERS:
        return None
    order = BYTE_ORDERS[parsed[0]]
    arrays: dict[str, np.ndarray] = {}
    for name, count, properties in parsed[1]:
        list_name = None
        if name == "face":
            listed = [w[3] for w in properties if len(w) == 4 and w[0] == "list"]
            if len(listed) != 1 or listed[0] not in FACE_LISTS:
                return None
            list_name = listed[0]
        dtype = _record_dtype(properties, order, list_name)
        if dtype is None or offset + count * dtype.itemsize > len(data):
            return None
        if name in ("vertex", "face"):
            if name in arrays:
                return None
            arrays[name] = np.frombuffer(data, dtype, count, offset)
            if list_name is not None:
                arrays["__list"] = arrays[name][list_name]
                if not np.all(arrays[name]["__count"] == 3):
                    return None
        offset += count * dtype.itemsize
    if offset != len(data) or "vertex" not in arrays or "face" not in arrays:
        return None
    vertex = arrays["vertex"]
    names = vertex.dtype.names or ()
    if not all(axis in names for axis in "xyz"):
        return None
    vertices = np.stack([vertex[axis].astype(np.float64) for axis in "xyz"], axis=1)
    normals = (np.stack([vertex[axis].astype(np.float64) for axis in NORMALS], axis=1)
               if all(axis in names for axis in NORMALS) else None)
    faces = arrays["__list"].astype(np.int64)
    return vertices, faces, normals
