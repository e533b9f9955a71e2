"""Slow, obvious NumPy versions of envmap's projections and filters, from docs/conventions.md.

The mirror-sphere ray tracer is :mod:`envmap.testing.raytrace`.

Nothing here imports envmap's kernels or projection code: these are the
independent references the compiled kernels are checked against.
"""

from __future__ import annotations

import numpy as np

# Canonical (OpenEXR) faces, copied from the table of docs/conventions.md §4: (F, R, U) per face,
# in face order +X -X +Y -Y +Z -Z.
CANONICAL_FACES = np.array(
    [
        [[1, 0, 0], [0, 0, 1], [0, 1, 0]],
        [[-1, 0, 0], [0, 0, -1], [0, 1, 0]],
        [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
        [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
        [[0, 0, 1], [-1, 0, 0], [0, 1, 0]],
        [[0, 0, -1], [1, 0, 0], [0, 1, 0]],
    ],
    dtype=np.float64,
)

# The OpenGL cube-map table: major axis -> (sc, tc) as signed axis vectors,
# in the GL frame.  s grows right and t grows down.
GL_TABLE = {
    0: ((0, 0, -1), (0, -1, 0)),
    1: ((0, 0, 1), (0, -1, 0)),
    2: ((1, 0, 0), (0, 0, 1)),
    3: ((1, 0, 0), (0, 0, -1)),
    4: ((1, 0, 0), (0, -1, 0)),
    5: ((-1, 0, 0), (0, -1, 0)),
}
GL_MIRROR = np.diag([-1.0, 1.0, 1.0])
AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def latlong_direction(u, v):
    lon = np.pi * (1 - 2 * np.asarray(u, float))
    lat = np.pi * (0.5 - np.asarray(v, float))
    return np.stack([np.sin(lon) * np.cos(lat), np.sin(lat), np.cos(lon) * np.cos(lat)], -1)


def latlong_uv(d):
    d = np.asarray(d, float)
    lon = np.arctan2(d[..., 0], d[..., 2])
    lat = np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2]))
    return np.stack([(1 - lon / np.pi) / 2, 0.5 - lat / np.pi], -1)


def mirrorball_direction(u, v):
    p, q = 2 * np.asarray(u, float) - 1, 1 - 2 * np.asarray(v, float)
    inside = p * p + q * q <= 1
    nz = np.sqrt(np.clip(1 - p * p - q * q, 0, None))
    return np.stack([2 * nz * p, 2 * nz * q, 2 * nz * nz - 1], -1), inside


def mirrorball_uv(d):
    n = np.asarray(d, float) + [0, 0, 1]
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return np.stack([(1 + n[..., 0]) / 2, (1 - n[..., 1]) / 2], -1)


def angular_direction(u, v):
    p, q = 2 * np.asarray(u, float) - 1, 1 - 2 * np.asarray(v, float)
    rho = np.hypot(p, q)
    theta = np.pi * rho
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(rho > 0, np.sin(theta) / rho, np.pi)
    return np.stack([s * p, s * q, np.cos(theta)], -1), rho <= 1


def angular_uv(d):
    d = np.asarray(d, float)
    h = np.hypot(d[..., 0], d[..., 1])
    rho = np.arctan2(h, d[..., 2]) / np.pi
    with np.errstate(invalid="ignore", divide="ignore"):
        p = np.where(h > 0, rho * d[..., 0] / h, 0)
        q = np.where(h > 0, rho * d[..., 1] / h, 0)
    return np.stack([(1 + p) / 2, (1 - q) / 2], -1)


def gl_faces_in_envmap_frame():
    """(6, 3, 3) F, R, U of the GL faces, expressed in envmap's frame."""
    faces = np.zeros((6, 3, 3))
    for axis, (sc, tc) in GL_TABLE.items():
        faces[axis] = [GL_MIRROR @ AXES[axis], GL_MIRROR @ np.array(sc, float),
                       GL_MIRROR @ -np.array(tc, float)]
    return faces


def strip_direction(faces, k, u, v):
    """Direction at face (u, v) of face k of a face table (F, R, U)."""
    a, b = 2 * np.asarray(u, float) - 1, 2 * np.asarray(v, float) - 1
    f, r, up = faces[k]
    d = f + a[..., None] * r - b[..., None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def gl_face_st(d_gl):
    """GL face index and (s, t) of directions in the GL frame (the GL spec's rule)."""
    d = np.asarray(d_gl, float)
    ax = np.abs(d)
    major = np.where((ax[..., 0] >= ax[..., 1]) & (ax[..., 0] >= ax[..., 2]), 0,
                     np.where(ax[..., 1] >= ax[..., 2], 1, 2))
    value = np.take_along_axis(d, major[..., None], -1)[..., 0]
    face = 2 * major + (value < 0)
    sc = np.zeros(d.shape[:-1])
    tc = np.zeros(d.shape[:-1])
    for f, (s_axis, t_axis) in GL_TABLE.items():
        sel = face == f
        sc[sel] = d[sel] @ np.array(s_axis, float)
        tc[sel] = d[sel] @ np.array(t_axis, float)
    ma = np.abs(value)
    return face, (sc / ma + 1) / 2, (tc / ma + 1) / 2


def bilinear_latlong(image, u, v):
    """Bilinear sample of a lat-long at (u, v), wrapping in u and across the poles.

    The image is padded by one texel on every side: columns wrap, and the
    rows beyond each pole are the edge rows rolled by half the width.
    """
    h, w, _ = image.shape
    top = np.roll(image[:1], w // 2, axis=1)
    bottom = np.roll(image[-1:], w // 2, axis=1)
    padded = np.concatenate([top, image, bottom], axis=0)
    padded = np.concatenate([padded[:, -1:], padded, padded[:, :1]], axis=1)
    x = np.asarray(u) * w - 0.5 + 1
    y = np.asarray(v) * h - 0.5 + 1
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    tx, ty = (x - x0)[..., None], (y - y0)[..., None]
    x0 = np.mod(x0 - 1, w) + 1  # keep the wrapped column inside the padded image
    x1 = x0 + 1
    return ((1 - ty) * ((1 - tx) * padded[y0, x0] + tx * padded[y0, x1])
            + ty * ((1 - tx) * padded[y0 + 1, x0] + tx * padded[y0 + 1, x1]))


# --- solid-angle-weighted supersampling (quality "balanced" and "best") ---------------


def latlong_texel_density(v, height, width):
    """Solid angle of a texel-sized patch of a lat-long at height fraction v.

    (2 pi / W)(pi / H) cos(lat), held above its value half a texel from a pole
    (rows past a pole, lat beyond +-90 degrees, take that floor too).
    """
    lat = np.pi * (0.5 - np.asarray(v, float))
    floor = np.sin(0.5 * np.pi / height)
    return (2 * np.pi / width) * (np.pi / height) * np.maximum(np.cos(lat), floor)


def cube_texel_density(u, v, n):
    """Solid angle of a texel-sized patch of an n x n cube face at face (u, v)."""
    a, b = 2 * np.asarray(u, float) - 1, 2 * np.asarray(v, float) - 1
    return (2.0 / n) ** 2 / (1 + a * a + b * b) ** 1.5


def bilinear_latlong_by_solid_angle(image, u, v):
    """Bilinear sample of a lat-long whose four taps weigh tent x sqrt(Omega(tap) / Omega(sample)).

    Returns (weighted sum (..., C), total weight (...)), not normalised: the
    caller sums both over a texel's samples and divides.  Wraps like
    :func:`bilinear_latlong`; a row past a pole weighs as the row it repeats.
    """
    h, w, c = image.shape
    top = np.roll(image[:1], w // 2, axis=1)
    bottom = np.roll(image[-1:], w // 2, axis=1)
    padded = np.concatenate([top, image, bottom], axis=0)
    padded = np.concatenate([padded[:, -1:], padded, padded[:, :1]], axis=1)
    x = np.asarray(u) * w - 0.5 + 1
    y = np.asarray(v) * h - 0.5 + 1
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    tx, ty = x - x0, y - y0
    x0 = np.mod(x0 - 1, w) + 1
    here = latlong_texel_density(v, h, w)
    total = np.zeros(np.shape(x) + (c,))
    weight = np.zeros(np.shape(x))
    for dy, wy in ((0, 1 - ty), (1, ty)):
        # padded row y0 + dy is image row y0 + dy - 1, centred at (y0 + dy - 0.5) / h
        omega = latlong_texel_density((y0 + dy - 0.5) / h, h, w)
        for dx, wx in ((0, 1 - tx), (1, tx)):
            tap = wx * wy * np.sqrt(omega / here)
            total += tap[..., None] * padded[y0 + dy, x0 + dx]
            weight += tap
    return total, weight


def supersample_latlong_by_solid_angle(image, directions, density, shape, k):
    """Texels of a (H, W) destination from a lat-long source, k x k samples each.

    ``directions(col, row)`` gives the source direction seen at continuous
    destination texel coordinates, ``density(col, row)`` the destination's
    solid angle per texel there.  Samples sit at the centres of a k x k grid
    of sub-texels and weigh ``density``; their taps weigh tent x the square
    root of the solid angle ratio (:func:`bilinear_latlong_by_solid_angle`); each texel is the weighted sum
    over its samples divided by the total weight.
    """
    height, width = shape
    offsets = (np.arange(k) + 0.5) / k
    rows = (np.arange(height)[:, None] + offsets[None, :]).reshape(-1)
    cols = (np.arange(width)[:, None] + offsets[None, :]).reshape(-1)
    col, row = np.meshgrid(cols, rows)                 # (H k, W k)
    uv = latlong_uv(directions(col, row))
    values, weights = bilinear_latlong_by_solid_angle(image, uv[..., 0], uv[..., 1])
    share = density(col, row)
    values = (share[..., None] * values).reshape(height, k, width, k, -1).sum(axis=(1, 3))
    weights = (share * weights).reshape(height, k, width, k).sum(axis=(1, 3))
    return values / weights[..., None]


# --- every layout, from the tables of docs/conventions.md §4-6 -------------------------
# Written from the document, not from envmap.projections: the ground truth maps its
# points to directions through these, so it is independent of the code it scores.

_AXIS = {"+X": 0, "-X": 1, "+Y": 2, "-Y": 3, "+Z": 4, "-Z": 5}


def _cells(rows):
    """[(row, col, F, R, U)] with axis names -> (row, col, (3, 3) F R U)."""
    return [(r, c, np.array([AXES[_AXIS[f]], AXES[_AXIS[right]], AXES[_AXIS[up]]]))
            for r, c, f, right, up in rows]


# (row, column) of each cell, then F, R, U: the tables of docs/conventions.md §5.
CROSS_TABLES = {
    "hcross": ((3, 4), _cells([(0, 1, "+Y", "-X", "-Z"), (1, 0, "+X", "+Z", "+Y"),
                               (1, 1, "+Z", "-X", "+Y"), (1, 2, "-X", "-Z", "+Y"),
                               (1, 3, "-Z", "+X", "+Y"), (2, 1, "-Y", "-X", "+Z")])),
    "vcross": ((4, 3), _cells([(0, 1, "+Y", "-X", "-Z"), (1, 0, "+X", "+Z", "+Y"),
                               (1, 1, "+Z", "-X", "+Y"), (1, 2, "-X", "-Z", "+Y"),
                               (2, 1, "-Y", "-X", "+Z"), (3, 1, "-Z", "-X", "-Y")])),
}

# Image edge per unit of ``size`` (height, width), docs/conventions.md §6.
SHAPE_PER_SIZE = {"latlong": (0.5, 1), "mirrorball": (1, 1), "angular": (1, 1),
                  "faces": (6, 1), "vstrip": (6, 1), "hstrip": (1, 6),
                  "hcross": (3, 4), "vcross": (4, 3)}


def preset_faces(preset):
    """(6, 3, 3) F, R, U of the faces px nx py ny pz nz of a preset, in envmap's frame."""
    if preset == "openexr":
        return CANONICAL_FACES
    if preset == "gl":
        return gl_faces_in_envmap_frame()
    raise ValueError(f"no reference table for preset {preset!r}")


def layout_shape(layout, size):
    """(height, width) of a layout at a size."""
    per_height, per_width = SHAPE_PER_SIZE[layout]
    return int(per_height * size), int(per_width * size)


def layout_cells(layout, preset="openexr"):
    """((rows, cols), [(row, col, (3, 3) F R U)]) of a cube layout."""
    if layout in CROSS_TABLES:
        return CROSS_TABLES[layout]
    faces = preset_faces(preset)
    if layout == "hstrip":
        return (1, 6), [(0, k, faces[k]) for k in range(6)]
    return (6, 1), [(k, 0, faces[k]) for k in range(6)]


def layout_direction(layout, uv, shape, preset="openexr"):
    """Directions at image points ``uv`` (..., 2) in [0, 1] of any layout, and validity."""
    uv = np.asarray(uv, float)
    u, v = uv[..., 0], uv[..., 1]
    if layout == "latlong":
        return latlong_direction(u, v), np.ones(u.shape, bool)
    if layout == "mirrorball":
        return mirrorball_direction(u, v)
    if layout == "angular":
        return angular_direction(u, v)
    (rows, cols), cells = layout_cells(layout, preset)
    x, y = u * cols, v * rows
    cell_col = np.clip(np.floor(x).astype(int), 0, cols - 1)
    cell_row = np.clip(np.floor(y).astype(int), 0, rows - 1)
    dirs = np.zeros(u.shape + (3,))
    valid = np.zeros(u.shape, bool)
    for row, col, (f, r, up) in cells:
        here = (cell_row == row) & (cell_col == col)
        a = 2 * (x[here] - col) - 1
        b = 2 * (y[here] - row) - 1
        d = f + a[:, None] * r - b[:, None] * up
        dirs[here] = d / np.linalg.norm(d, axis=-1, keepdims=True)
        valid[here] = True
    return dirs, valid
