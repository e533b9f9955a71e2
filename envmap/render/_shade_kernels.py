"""Shading kernels: per-sample mirror shading fused with rasterization.

:func:`render_bands` draws the image band by band. Each worker owns a
scratch z-buffer for one band of sample rows; it rasterizes the band's
triangles into it (:func:`envmap.render._raster_kernels.raster_band`),
then shades every sample of the band and box-filters the k x k samples of
each pixel into the output. Only samples a triangle covers are shaded as
mirror; the others take the background. Nothing is allocated per band or
per sample.

The phases, one helper each:

* :func:`clear_band` -- the band's z-buffer;
* :func:`list_lookups` -- per sample row, what every sample looks up: the
  view ray (background) or the reflected ray of a covered sample (steps 1-5
  below); ``spheremap`` samples and constant backgrounds are finished here;
* :func:`add_lookups` -- per sample row, the environment lookups, added to
  the pixels' sums: a bilinear lat-long map by the kernel itself (the texel
  points of the whole row at once, by
  :func:`envmap.kernels.arctan.latlong_points`; the generic sampler only
  for taps across the seam or a pole), any other map by
  :func:`envmap.kernels.resample.sample_direction`;
* :func:`write_pixel_row` -- the box filter's result for one pixel row.

Per covered sample (written out in :func:`list_lookups`):

1. the camera ray through the sample centre;
2. its intersection with the plane of the source triangle gives the
   barycentric coordinates (:func:`barycentrics`) -- perspective-correct by
   construction, and unaffected by clipping (the original triangle is
   used, not its clipped fan);
3. the normal is interpolated from the vertex normals and normalised;
   on a back face (geometric normal facing away from the eye) it is
   negated: the inside of the mirror;
4. ``reflect`` mode: ``r = d - 2 (d . n) n`` is looked up in the
   environment in its own layout; ``spheremap`` mode: per-vertex sphere-map
   coordinates are interpolated with the same barycentrics (flipped to
   ``1 - st`` on back faces) and looked up in the mirror-ball image;
5. the colour is multiplied by the tint and, optionally, by Schlick's
   Fresnel term ``F0 + (1 - F0) (1 - |d . n|)^5`` (:func:`schlick`).

An uncovered sample takes the environment along its camera ray, a constant
colour, or nothing (alpha 0).

The per-sample steps stay inside the row helper, and the helpers that take
arrays are called once per sample row or band: every call costs its
argument passing, and a call that passes arrays reference-count updates,
which the workers contend for.

The pure-Python counterpart used by the tests is
:func:`envmap.render.analysis.surface_rays` (steps 1-4 in NumPy).
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels.arctan import latlong_points
from ..kernels.codes import BILINEAR, LATLONG, MIRRORBALL
from ..kernels.filters import sample_point
from ..kernels.geometry import normalize
from ..kernels.jit import jit, jit_parallel, prange
from ..kernels.resample import sample_direction
from ._raster_kernels import raster_band
from .options import BACKGROUND_COLOUR, BACKGROUND_ENV

REFLECT = 0
"""Mode code: per-pixel reflection vector, environment in its own layout."""
SPHEREMAP = 1
"""Mode code: interpolated sphere-map coordinates, mirror-ball lookup."""

MIRRORBALL_KIND = MIRRORBALL
"""Projection code of the mirror ball (see ``envmap.kernels.codes``)."""

ALPHA_FLOOR = 1e-6
"""Filtered alpha at or below which a map's colour is not divided by it."""

# rows of a worker's lookup list (``rays``): one entry per lookup of a sample row
RAY_X, RAY_Y, RAY_Z = 0, 1, 2
"""Rows of the lookup direction."""
RAY_COL, RAY_ROW = 3, 4
"""Rows of the lat-long texel point of the direction."""
RAY_RED, RAY_GREEN, RAY_BLUE = 5, 6, 7
"""Rows of the colour multiplier (tint and Fresnel of a mirror sample, 1 for the background)."""
RAY_PIXEL = 8
"""Row of the pixel column the lookup adds to."""
RAY_ROWS = 9
"""Rows of the lookup list."""

# rows of a worker's pixel-row sums (``pixel_sums``)
SUM_RED, SUM_GREEN, SUM_BLUE, SUM_COVERED = 0, 1, 2, 3
"""Rows of the sums of red, green, blue and covered samples of one pixel row."""
SUM_ROWS = 4
"""Rows of the pixel-row sums."""

# entries of the camera array ``view`` (see ``_raster_kernels.project_vertices``)
VIEW_EYE, VIEW_RIGHT, VIEW_UP, VIEW_FORWARD = 0, 3, 6, 9
"""First entries of the eye point and the right, up and forward vectors."""
VIEW_FOCAL, VIEW_CX, VIEW_CY, VIEW_PERSPECTIVE = 12, 13, 14, 15
"""Focal length and image centre on the sample grid; 1.0 for a perspective camera."""

# entries of the shading parameters ``params``
PARAM_TINT, PARAM_F0, PARAM_FRESNEL, PARAM_BACKGROUND = 0, 3, 4, 5
"""Tint (3), Schlick F0, 1.0 to apply Fresnel, background colour (3)."""


@jit
def barycentrics(ox, oy, oz, dx, dy, dz, p0x, p0y, p0z, e1x, e1y, e1z, e2x, e2y, e2z):
    """(u, v) of the ray's meeting point with a triangle's plane (Moller-Trumbore).

    ``u`` weighs corner 1 and ``v`` corner 2. Values are clamped into the
    triangle (a covered sample can lie a fraction of a fixed-point step
    outside it); a ray parallel to the plane gets the centroid.
    """
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    det = e1x * px + e1y * py + e1z * pz
    if det == 0.0 or not math.isfinite(det):
        return 1.0 / 3.0, 1.0 / 3.0
    inv = 1.0 / det
    tx = ox - p0x
    ty = oy - p0y
    tz = oz - p0z
    u = (tx * px + ty * py + tz * pz) * inv
    qx = ty * e1z - tz * e1y
    qy = tz * e1x - tx * e1z
    qz = tx * e1y - ty * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv
    if not (math.isfinite(u) and math.isfinite(v)):
        return 1.0 / 3.0, 1.0 / 3.0
    u = max(u, 0.0)
    v = max(v, 0.0)
    s = u + v
    if s > 1.0:
        u /= s
        v /= s
    return u, v


@jit
def unit_vector(x, y, z):
    """(x, y, z) scaled to unit length, and whether it could be.

    One square root and one division where the squared length is safely in
    range (always, for interpolated unit normals that do not cancel);
    otherwise the overflow-safe :func:`envmap.kernels.geometry.normalize`.
    """
    squared = x * x + y * y + z * z
    if 1e-200 < squared < 1e200:
        inv = 1.0 / math.sqrt(squared)
        return x * inv, y * inv, z * inv, True
    return normalize(x, y, z)


@jit
def schlick(cosine, f0):
    """Schlick's Fresnel reflectance ``F0 + (1 - F0) (1 - cos)^5``."""
    m = 1.0 - min(abs(cosine), 1.0)
    m2 = m * m
    return f0 + (1.0 - f0) * m2 * m2 * m


@jit
def clear_band(depth, ids, rows):
    """Empty the first ``rows`` rows of a band's z-buffer: depth -inf, no triangle (-1)."""
    for lr in range(rows):
        for sc in range(depth.shape[1]):
            depth[lr, sc] = -math.inf
            ids[lr, sc] = -1


@jit
def list_lookups(ids, lr, k, b, view, params, background_code, mode, faces, positions,
                 normals, texcoords, ball, ball_basis, ball_origin, ball_axis_cell,
                 filter_code, channel_map, alpha_index, acc, slot, rays, sums):
    """List the environment lookups of one sample row; finish the samples that need none.

    Parameters
    ----------
    ids : (rows, W k) int32
        The band's triangle per sample (-1 where none); row ``lr`` is shaded.
    lr : int
        Sample row in the band.
    k : int
        Samples per pixel along each axis.
    b : float
        Image-plane height of the row's sample centres (image up).
    view : (16,) float64
        Camera on the sample grid (``VIEW_*`` entries).
    params : (8,) float64
        Shading parameters (``PARAM_*`` entries).
    background_code, mode : int
    faces, positions, normals, texcoords
        The mesh (see :func:`render_bands`).
    ball, ball_basis, ball_origin, ball_axis_cell, filter_code
        The mirror ball of ``spheremap`` mode and its tables.
    channel_map, alpha_index
        Environment channels giving R, G and B; its alpha channel or -1.
    acc : (slots, P, C) float32
        Filter accumulators; row 0 of block ``slot`` is used.
    rays : (RAY_ROWS, W k) float64
        Output: the row's lookups, in sample order (``RAY_*`` rows).
    sums : (SUM_ROWS, W) float64
        The pixel row's sums: covered samples, and the colour of samples
        finished here (``spheremap`` mirror samples, a constant background),
        are added.

    Returns
    -------
    int
        The number of lookups listed.
    """
    samples_wide = ids.shape[1]
    channels = acc.shape[2]
    ex, ey, ez = view[VIEW_EYE], view[VIEW_EYE + 1], view[VIEW_EYE + 2]
    rx, ry, rz = view[VIEW_RIGHT], view[VIEW_RIGHT + 1], view[VIEW_RIGHT + 2]
    ux, uy, uz = view[VIEW_UP], view[VIEW_UP + 1], view[VIEW_UP + 2]
    fx, fy, fz = view[VIEW_FORWARD], view[VIEW_FORWARD + 1], view[VIEW_FORWARD + 2]
    inv_focal = 1.0 / view[VIEW_FOCAL]
    cx = view[VIEW_CX]
    perspective = view[VIEW_PERSPECTIVE] > 0.5
    tint_r, tint_g, tint_b = params[PARAM_TINT], params[PARAM_TINT + 1], params[PARAM_TINT + 2]
    f0 = params[PARAM_F0]
    use_fresnel = params[PARAM_FRESNEL] > 0.5
    red_ch, green_ch, blue_ch = channel_map[0], channel_map[1], channel_map[2]
    ball_size = ball.shape[0]
    # the list's rows as 1D arrays: one index per store
    qx = rays[RAY_X]
    qy = rays[RAY_Y]
    qz = rays[RAY_Z]
    mul_r = rays[RAY_RED]
    mul_g = rays[RAY_GREEN]
    mul_b = rays[RAY_BLUE]
    column = rays[RAY_PIXEL]
    lookups = 0
    c = -1                                  # sc // k, without dividing
    sx = k - 1
    for sc in range(samples_wide):
        sx += 1
        if sx == k:
            sx = 0
            c += 1
        tri = ids[lr, sc]
        if tri < 0 and background_code != BACKGROUND_ENV:
            if background_code == BACKGROUND_COLOUR:
                sums[SUM_RED, c] += params[PARAM_BACKGROUND]
                sums[SUM_GREEN, c] += params[PARAM_BACKGROUND + 1]
                sums[SUM_BLUE, c] += params[PARAM_BACKGROUND + 2]
            continue
        # 1. the camera ray through the sample centre
        a = (sc + 0.5 - cx) * inv_focal                # image right
        if perspective:
            ox, oy, oz = ex, ey, ez
            # forward + a right + b up has length >= 1: no scaling needed
            dx = fx + a * rx + b * ux
            dy = fy + a * ry + b * uy
            dz = fz + a * rz + b * uz
            inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
            dx *= inv
            dy *= inv
            dz *= inv
        else:
            ox = ex + a * rx + b * ux
            oy = ey + a * ry + b * uy
            oz = ez + a * rz + b * uz
            dx, dy, dz = fx, fy, fz
        if tri < 0:
            # the environment along the view ray
            qx[lookups] = dx
            qy[lookups] = dy
            qz[lookups] = dz
            mul_r[lookups] = 1.0
            mul_g[lookups] = 1.0
            mul_b[lookups] = 1.0
            column[lookups] = c
            lookups += 1
            continue
        sums[SUM_COVERED, c] += 1.0
        # 2. where the ray meets the source triangle's plane
        i0 = faces[tri, 0]
        i1 = faces[tri, 1]
        i2 = faces[tri, 2]
        p0x = positions[i0, 0]
        p0y = positions[i0, 1]
        p0z = positions[i0, 2]
        e1x = positions[i1, 0] - p0x
        e1y = positions[i1, 1] - p0y
        e1z = positions[i1, 2] - p0z
        e2x = positions[i2, 0] - p0x
        e2y = positions[i2, 1] - p0y
        e2z = positions[i2, 2] - p0z
        u, v = barycentrics(ox, oy, oz, dx, dy, dz, p0x, p0y, p0z, e1x, e1y, e1z, e2x, e2y,
                            e2z)
        w = 1.0 - u - v
        # 3. the normal; the geometric normal says which side of the mirror the eye sees
        gx = e1y * e2z - e1z * e2y
        gy = e1z * e2x - e1x * e2z
        gz = e1x * e2y - e1y * e2x
        back = gx * dx + gy * dy + gz * dz > 0.0
        nx, ny, nz, ok = unit_vector(
            w * normals[i0, 0] + u * normals[i1, 0] + v * normals[i2, 0],
            w * normals[i0, 1] + u * normals[i1, 1] + v * normals[i2, 1],
            w * normals[i0, 2] + u * normals[i1, 2] + v * normals[i2, 2])
        if not ok:
            nx, ny, nz, _ = normalize(gx, gy, gz)
        if back:
            nx = -nx
            ny = -ny
            nz = -nz
        # 4. the lookup, 5. tint and Fresnel
        d_dot_n = dx * nx + dy * ny + dz * nz
        scale = 1.0
        if use_fresnel:
            scale = schlick(d_dot_n, f0)
        if mode == REFLECT:
            # |r| = |d| = 1 for a unit normal: no renormalising
            qx[lookups] = dx - 2.0 * d_dot_n * nx
            qy[lookups] = dy - 2.0 * d_dot_n * ny
            qz[lookups] = dz - 2.0 * d_dot_n * nz
            mul_r[lookups] = scale * tint_r
            mul_g[lookups] = scale * tint_g
            mul_b[lookups] = scale * tint_b
            column[lookups] = c
            lookups += 1
            continue
        s = w * texcoords[i0, 0] + u * texcoords[i1, 0] + v * texcoords[i2, 0]
        t = w * texcoords[i0, 1] + u * texcoords[i1, 1] + v * texcoords[i2, 1]
        if back:
            s = 1.0 - s
            t = 1.0 - t
        for ch in range(channels):
            acc[slot, 0, ch] = 0.0
        # constants go to helpers as np.int64: numba compiles a helper (and all it calls)
        # once more for every literal value it is called with
        weight = sample_point(ball, np.int64(MIRRORBALL_KIND), s * ball_size,
                              (1.0 - t) * ball_size, np.int64(-1), filter_code, ball_basis,
                              ball_origin, ball_axis_cell, np.int64(0), acc, slot, np.int64(0))
        scale = filtered_scale(acc, slot, weight, alpha_index, scale)
        sums[SUM_RED, c] += acc[slot, 0, red_ch] * scale * tint_r
        sums[SUM_GREEN, c] += acc[slot, 0, green_ch] * scale * tint_g
        sums[SUM_BLUE, c] += acc[slot, 0, blue_ch] * scale * tint_b
    return lookups


@jit
def add_lookups(count, rays, qx, qy, qz, cols, rows, env, kind, basis, origin, axis_cell,
                face_size, filter_code, channel_map, alpha_index, acc, slot, sums):
    """Look the listed directions up in the environment and add them to the pixels' sums.

    Parameters
    ----------
    count : int
        Lookups listed in ``rays`` (:func:`list_lookups`).
    rays : (RAY_ROWS, W k) float64
        The lookups; for a bilinear lat-long map their texel points are
        written into the ``RAY_COL`` and ``RAY_ROW`` rows.
    qx, qy, qz, cols, rows : (W k,) float64
        Those rows of ``rays`` (``RAY_X`` ... ``RAY_ROW``), as the caller made
        them once: a view made per call costs reference-count updates.
    env, kind, basis, origin, axis_cell, face_size, filter_code
        The environment image, its projection tables and the filter.
    channel_map, alpha_index
        Environment channels giving R, G and B; its alpha channel or -1.
    acc : (slots, P, C) float32
        Filter accumulators of the generic sampler; row 0 of block ``slot``.
    sums : (SUM_ROWS, W) float64
        The pixel row's colour sums, added to.
    """
    latlong_bilinear = kind == LATLONG and filter_code == BILINEAR
    env_height = env.shape[0]
    env_width = env.shape[1]
    channels = acc.shape[2]
    red_ch, green_ch, blue_ch = channel_map[0], channel_map[1], channel_map[2]
    mul_r = rays[RAY_RED]
    mul_g = rays[RAY_GREEN]
    mul_b = rays[RAY_BLUE]
    column = rays[RAY_PIXEL]
    # lat-long texel points of the whole row at once (a loop the compiler vectorises)
    if latlong_bilinear and count > 0:
        latlong_points(qx, qy, qz, count, env_height, env_width, cols, rows)
    for n in range(count):
        c = int(column[n])
        if latlong_bilinear:
            # the commonest map, a bilinear lat-long, is filtered here, as
            # sample_direction would: its chain of helpers passes arrays, and every
            # call level costs reference-count updates (more than the lookup itself).
            # Taps that need the seamless rules (seam, poles) go the generic way.
            fx = cols[n] - 0.5
            fy = rows[n] - 0.5
            ti = int(math.floor(fx))
            tj = int(math.floor(fy))
            if 0 <= ti < env_width - 1 and 0 <= tj < env_height - 1:
                tx = fx - ti
                ty = fy - tj
                w00 = (1.0 - tx) * (1.0 - ty)
                w01 = tx * (1.0 - ty)
                w10 = (1.0 - tx) * ty
                w11 = tx * ty
                # rounded to float32, as the generic path's accumulator is
                vr = float(np.float32(
                    w00 * env[tj, ti, red_ch] + w01 * env[tj, ti + 1, red_ch]
                    + w10 * env[tj + 1, ti, red_ch] + w11 * env[tj + 1, ti + 1, red_ch]))
                vg = float(np.float32(
                    w00 * env[tj, ti, green_ch] + w01 * env[tj, ti + 1, green_ch]
                    + w10 * env[tj + 1, ti, green_ch] + w11 * env[tj + 1, ti + 1, green_ch]))
                vb = float(np.float32(
                    w00 * env[tj, ti, blue_ch] + w01 * env[tj, ti + 1, blue_ch]
                    + w10 * env[tj + 1, ti, blue_ch] + w11 * env[tj + 1, ti + 1, blue_ch]))
                scale = 1.0
                if alpha_index >= 0:
                    alpha = float(np.float32(
                        w00 * env[tj, ti, alpha_index] + w01 * env[tj, ti + 1, alpha_index]
                        + w10 * env[tj + 1, ti, alpha_index]
                        + w11 * env[tj + 1, ti + 1, alpha_index]))
                    if alpha > ALPHA_FLOOR:
                        scale /= alpha
                sums[SUM_RED, c] += vr * scale * mul_r[n]
                sums[SUM_GREEN, c] += vg * scale * mul_g[n]
                sums[SUM_BLUE, c] += vb * scale * mul_b[n]
                continue
        for ch in range(channels):
            acc[slot, 0, ch] = 0.0
        weight = sample_direction(env, kind, basis, origin, axis_cell, face_size, qx[n], qy[n],
                                  qz[n], filter_code, acc, slot, np.int64(0))
        scale = filtered_scale(acc, slot, weight, alpha_index, 1.0)
        sums[SUM_RED, c] += acc[slot, 0, red_ch] * scale * mul_r[n]
        sums[SUM_GREEN, c] += acc[slot, 0, green_ch] * scale * mul_g[n]
        sums[SUM_BLUE, c] += acc[slot, 0, blue_ch] * scale * mul_b[n]


@jit
def write_pixel_row(sums, inv_samples, r, image, coverage):
    """Pixel row ``r`` of the image and coverage: the row's sums times 1 / k^2.

    With a fourth image channel (a transparent background) the coverage is
    its alpha, the colour being premultiplied by it already.
    """
    with_alpha = image.shape[2] == 4
    for c in range(image.shape[1]):
        image[r, c, 0] = sums[SUM_RED, c] * inv_samples
        image[r, c, 1] = sums[SUM_GREEN, c] * inv_samples
        image[r, c, 2] = sums[SUM_BLUE, c] * inv_samples
        coverage[r, c] = sums[SUM_COVERED, c] * inv_samples
        if with_alpha:
            image[r, c, 3] = sums[SUM_COVERED, c] * inv_samples


@jit_parallel
def render_bands(slots, band_px, spp, bins, offsets, tri_fixed, tri_q, tri_src, tri_box,
                 depth_scratch, id_scratch, rays, pixel_sums, acc, view, positions, normals, faces, texcoords,
                 mode, env, kind, basis, origin, axis_cell, face_size, filter_code,
                 ball, ball_basis, ball_origin, ball_axis_cell, channel_map, alpha_index,
                 background_code, params, image, coverage):
    """Rasterize, shade and box-filter the image, bands of rows in parallel.

    Each worker draws its bands one after another: :func:`clear_band` and
    ``raster_band`` fill the band's z-buffer; then, for each pixel row and
    each of its k sample rows, :func:`list_lookups` lists what the samples
    look up (and finishes those that need no lookup) and :func:`add_lookups`
    looks them up; :func:`write_pixel_row` stores the pixel row.

    Parameters
    ----------
    slots : int
        Number of workers; worker s draws bands s, s + slots, s + 2 slots...
        (interleaved, so a mesh in the middle of the image is shared out).
    band_px : int
        Pixel rows per band.
    spp : int
        k: samples per pixel along each axis.
    bins, offsets : (B,) int64, (bands + 1,) int64
        Raster triangles of each band (binned by bands of ``band_px * k``
        sample rows).
    tri_fixed, tri_q, tri_src, tri_box
        Raster triangles (see ``_raster_kernels.setup_triangles``).
    depth_scratch, id_scratch : (slots, band_px k, W k) float64, int32
        Per-worker z-buffers of one band.
    rays : (slots, RAY_ROWS, W k) float64
        Per-worker lookup list of one sample row (see :func:`list_lookups`).
    pixel_sums : (slots, SUM_ROWS, W) float64
        Per-worker sums of one pixel row: red, green, blue, covered samples.
    acc : (slots, P, C) float32
        Per-worker filter accumulator (C environment channels) in row 0 of
        each worker's block; the P - 1 spare rows keep workers' rows on
        different cache lines.
    view : (16,) float64
        Camera (see ``_raster_kernels.project_vertices``), on the sample grid.
    positions, normals : (V, 3) float64
        Unit-frame vertex positions and unit normals.
    faces : (F, 3) int64
        Source triangles.
    texcoords : (V, 2) float64
        Sphere-map coordinates per vertex (``spheremap`` mode; else a dummy).
    mode : int
        :data:`REFLECT` or :data:`SPHEREMAP`.
    env, kind, basis, origin, axis_cell, face_size
        The environment image and its projection tables (what
        :func:`envmap.kernels.resample.sample_direction` takes).
    filter_code : int
        Environment filter (0 nearest, 1 bilinear, 2 bicubic).
    ball : (S, S, C) float32
        Mirror-ball image for ``spheremap`` mode (a dummy otherwise).
    ball_basis, ball_origin, ball_axis_cell
        Tables passed to the mirror-ball lookup (the empty, non-cube tables).
    channel_map : (3,) int64
        Environment channels giving R, G and B.
    alpha_index : int
        Environment alpha channel, or -1.
    background_code : int
        ``BACKGROUND_ENV``, ``BACKGROUND_TRANSPARENT`` or ``BACKGROUND_COLOUR``
        (:mod:`envmap.render.options`).
    params : (8,) float64
        Tint (0:3), Schlick F0 (3), 1.0 to apply Fresnel (4), background
        colour (5:8).
    image : (H, W, 3) or (H, W, 4) float32
        Output: RGB, and with a fourth channel (a transparent background) the
        coverage as alpha, the RGB then being premultiplied by it.
    coverage : (H, W) float32
        Output: the fraction of each pixel's samples the mesh covers.
    """
    height = image.shape[0]
    width = image.shape[1]
    bands = offsets.shape[0] - 1
    inv_samples = 1.0 / (spp * spp)
    inv_focal = 1.0 / view[VIEW_FOCAL]
    cy = view[VIEW_CY]
    for worker in prange(slots):
        slot = np.int64(worker)                   # one type of index for the helpers called
        depth = depth_scratch[slot]
        ids = id_scratch[slot]
        lookups = rays[slot]
        qx = lookups[RAY_X]
        qy = lookups[RAY_Y]
        qz = lookups[RAY_Z]
        cols = lookups[RAY_COL]
        rows = lookups[RAY_ROW]
        sums = pixel_sums[slot]
        for band in range(slot, bands, slots):
            row0 = band * band_px
            row1 = min(height, row0 + band_px)
            srow0 = row0 * spp
            srow1 = row1 * spp
            clear_band(depth, ids, srow1 - srow0)
            raster_band(bins, offsets[band], offsets[band + 1], tri_fixed, tri_q, tri_src,
                        tri_box, srow0, srow1, srow0, depth, ids, False)
            for r in range(row0, row1):
                for m in range(SUM_ROWS):
                    for c in range(width):
                        sums[m, c] = 0.0
                for sy in range(spp):
                    b = (cy - (r * spp + sy + 0.5)) * inv_focal       # image up
                    count = list_lookups(ids, (r - row0) * spp + sy, spp, b, view, params,
                                         background_code, mode, faces, positions, normals,
                                         texcoords, ball, ball_basis, ball_origin,
                                         ball_axis_cell, filter_code, channel_map,
                                         alpha_index, acc, slot, lookups, sums)
                    add_lookups(count, lookups, qx, qy, qz, cols, rows, env, kind, basis, origin,
                                axis_cell, face_size, filter_code, channel_map, alpha_index,
                                acc, slot, sums)
                write_pixel_row(sums, inv_samples, r, image, coverage)


@jit
def filtered_scale(acc, slot, weight, alpha_index, scale):
    """``scale`` divided by a filtered sample's weight and, with an alpha channel, its alpha.

    ``acc[slot, 0]`` holds the weighted sum of the taps; a map with alpha
    (a mirror ball's soft rim) has its colour divided by the filtered alpha.
    Zero weight (no tap) gives 0.
    """
    if weight <= 0.0:
        return 0.0
    scale /= weight
    if alpha_index >= 0:
        alpha = acc[slot, 0, alpha_index] / weight
        if alpha > ALPHA_FLOOR:
            scale /= alpha
    return scale
