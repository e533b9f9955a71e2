"""Regenerate the sample meshes in ``samples/``.

Run ``python samples/make_meshes.py`` from anywhere; the files are written
next to this script (or to ``--output-dir``). Both come from
:mod:`envmap.render.shapes`.

Meshes
------
``torus_knot.ply``
    :func:`envmap.render.shapes.torus_knot` (2, 3): a tube of radius 0.25
    around a torus knot of R = 1, r = 0.45, 384 rings of 40 vertices (30 720
    triangles), with its exact vertex normals. Binary little-endian PLY.
``sphere_detail.obj``
    :func:`envmap.render.shapes.bumpy_sphere`: a unit icosphere (5
    subdivisions, 20 480 triangles) with 32 round dimples and a faint
    ripple. OBJ without normals, so the renderer computes them (smooth,
    angle-weighted); the dimples are concave, so it reflects itself.

Together they stay under :data:`MAX_TOTAL_BYTES`; the script checks it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from envmap.data.shapes import bumpy_sphere, torus_knot

SAMPLES_DIR = Path(__file__).resolve().parent
"""Default output folder: the folder holding this script."""

MAX_TOTAL_BYTES = 5 * 1000 * 1000
"""Upper limit on the two files together (5 MB)."""

KNOT_RINGS = 384
"""Rings along the torus knot."""
KNOT_SIDES = 40
"""Vertices per ring."""
SPHERE_SUBDIVISIONS = 5
"""Icosphere subdivisions of the detailed sphere."""


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> None:
    """Binary little-endian PLY with float32 positions and normals, uint8/int32 faces."""
    header = "\n".join([
        "ply", "format binary_little_endian 1.0",
        "comment envmap sample mesh: (2, 3) torus knot, see samples/make_meshes.py",
        f"element vertex {len(vertices)}",
        "property float x", "property float y", "property float z",
        "property float nx", "property float ny", "property float nz",
        f"element face {len(faces)}", "property list uchar int vertex_indices",
        "end_header", ""]).encode("ascii")
    vertex_data = np.concatenate([vertices, normals], axis=1).astype("<f4")
    face_data = np.zeros(len(faces), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face_data["n"] = 3
    face_data["v"] = faces
    with open(path, "wb") as handle:
        handle.write(header)
        handle.write(vertex_data.tobytes())
        handle.write(face_data.tobytes())


def write_obj(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Text OBJ with positions and triangles only (1-based indices)."""
    lines = ["# envmap sample mesh: unit sphere with dimples, see samples/make_meshes.py",
             "o sphere_detail"]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n", encoding="ascii")


def main(argv: list[str] | None = None) -> list[Path]:
    """Write both meshes; return their paths."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=SAMPLES_DIR)
    args = parser.parse_args(argv)
    out = args.output_dir
    out.mkdir(parents=True, exist_ok=True)

    knot = out / "torus_knot.ply"
    vertices, faces, normals = torus_knot(2, 3, segments=KNOT_RINGS, sides=KNOT_SIDES)
    write_ply(knot, vertices, faces, normals)

    sphere = out / "sphere_detail.obj"
    vertices, faces, _ = bumpy_sphere(SPHERE_SUBDIVISIONS)
    write_obj(sphere, vertices, faces)

    paths = [knot, sphere]
    total = sum(p.stat().st_size for p in paths)
    for path in paths:
        print(f"{path.name}: {path.stat().st_size / 1e6:.2f} MB")
    if total > MAX_TOTAL_BYTES:
        raise SystemExit(f"sample meshes take {total / 1e6:.2f} MB; the limit is "
                         f"{MAX_TOTAL_BYTES / 1e6:.0f} MB")
    return paths


if __name__ == "__main__":
    main()
