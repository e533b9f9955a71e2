"""Shading kernels: per-sample mirror shading fused with rasterization.

:func:`render_bands` draws the image band by band. Each worker owns a
scratch z-buffer for one band of sample rows; it rasterizes the band's
triangles into it (:func:`envmap.render._raster_kernels.raster_band`),
then shades every sample of the band and box-filters the k x k samples of
each pixel into the output. Only samples a triangle covers are shaded as
mirror; the others take the background. Nothing is allocated per band or
per sample.

Per covered sample (the steps are written out in :func:`render_bands`):

1. the camera ray through the sample centre;
2. its intersection with the plane of the source triangle gives the
   barycentric coordinates -- perspective-correct by construction, and
   unaffected by clipping (the original triangle is used, not its clipped
   fan);
3. the normal is interpolated from the vertex normals and normalised;
   on a back face (geometric normal facing away from the eye) it is
   negated: the inside of the mirror;
4. ``reflect`` mode: ``r = d - 2 (d . n) n`` is looked up in the
   environment in its own layout: a bilinear lat-long map by the kernel
   itself (the texel points of a row of samples at once, by
   :func:`envmap.render._latlong.latlong_points`; the generic sampler only
   for taps across the seam or a pole), any other map by
   :func:`envmap.kernels.resample.sample_direction`;
   ``spheremap`` mode: per-vertex sphere-map coordinates are interpolated
   with the same barycentrics (flipped to ``1 - st`` on back faces) and
   looked up in the mirror-ball image;
5. the colour is multiplied by the tint and, optionally, by Schlick's
   Fresnel term ``F0 + (1 - F0) (1 - |d . n|)^5`` (:func:`schlick`).

An uncovered sample takes the environment along its camera ray, a constant
colour, or nothing (alpha 0).

The pure-Python counterpart used by the tests is
:func:`envmap.render.analysis.surface_rays` (steps 1-4 in NumPy).
"""

from __future__ import annotations

import math

import numpy as np

from ..kernels.filters import sample_point
from ..kernels.geometry import normalize
from ..kernels.jit import jit, jit_parallel, prange
from ..kernels.resample import sample_direction
from ._latlong import latlong_points
from ._raster_kernels import raster_band

REFLECT = 0
"""Mode code: per-pixel reflection vector, environment in its own layout."""
SPHEREMAP = 1
"""Mode code: interpolated sphere-map coordinates, mirror-ball lookup."""

BACKGROUND_ENV = 0
"""Background code: the environment along the view ray."""
BACKGROUND_TRANSPARENT = 1
"""Background code: nothing (alpha 0)."""
BACKGROUND_COLOUR = 2
"""Background code: a constant colour."""

MIRRORBALL_KIND = 1
"""Projection code of the mirror ball (see ``envmap.conventions``)."""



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


@jit_parallel
def render_bands(slots, band_px, spp, bins, offsets, tri_fixed, tri_q, tri_src, tri_box,
                 depth_scratch, id_scratch, rays, pixel_sums, acc, view, positions, normals, faces, texcoords,
                 mode, env, kind, basis, origin, axis_cell, face_size, filter_code,
                 ball, ball_basis, ball_origin, ball_axis_cell, channel_map, alpha_index,
                 background_code, params, image, coverage):
    """Rasterize, shade and box-filter the image, bands of rows in parallel.

    The per-sample steps are written out in this one function rather than in
    helper functions: every call that passes arrays costs reference-count
    updates, which dominate at a million samples. Each sample row is shaded
    in three passes: (a) every sample's lookup direction (the view ray, or
    the reflected ray of a covered sample; ``spheremap`` samples and plain
    backgrounds are finished here), (b) for a bilinear lat-long map, the
    texel points of the whole row at once
    (:func:`envmap.render._latlong.latlong_points`, vectorised), (c) the
    filtered lookups, added to the pixels' sums.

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
    rays : (slots, 9, W k) float64
        Per-worker scratch: the environment lookups of one sample row, packed
        in sample order: direction (rows 0-2), lat-long texel point (3-4),
        colour multiplier (5-7) and the pixel column they add to (8).
    pixel_sums : (slots, 4, W) float64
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
        :data:`BACKGROUND_ENV`, :data:`BACKGROUND_TRANSPARENT` or :data:`BACKGROUND_COLOUR`.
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
    with_alpha = image.shape[2] == 4
    channels = acc.shape[2]
    bands = offsets.shape[0] - 1
    samples_wide = width * spp
    inv_samples = 1.0 / (spp * spp)
    # camera (see _raster_kernels.project_vertices)
    ex, ey, ez = view[0], view[1], view[2]
    rx_, ry_, rz_ = view[3], view[4], view[5]
    ux_, uy_, uz_ = view[6], view[7], view[8]
    fx_, fy_, fz_ = view[9], view[10], view[11]
    inv_focal = 1.0 / view[12]
    cx = view[13]
    cy = view[14]
    perspective = view[15] > 0.5
    # shading constants
    tint_r, tint_g, tint_b = params[0], params[1], params[2]
    f0 = params[3]
    use_fresnel = params[4] > 0.5
    red_ch, green_ch, blue_ch = channel_map[0], channel_map[1], channel_map[2]
    ball_size = ball.shape[0]
    latlong_bilinear = kind == 0 and filter_code == 1
    env_height = env.shape[0]
    env_width = env.shape[1]
    for slot in prange(slots):
        depth = depth_scratch[slot]
        ids = id_scratch[slot]
        # one sample row's lookups, packed: direction (0:3), lat-long texel point
        # (3:5), colour multiplier (5:8) and the pixel column they add to (8)
        qx = rays[slot, 0]
        qy = rays[slot, 1]
        qz = rays[slot, 2]
        cols = rays[slot, 3]
        rows = rays[slot, 4]
        mul_r = rays[slot, 5]
        mul_g = rays[slot, 6]
        mul_b = rays[slot, 7]
        column = rays[slot, 8]
        # one pixel row's sums: red, green, blue, covered samples
        sums = pixel_sums[slot]
        for band in range(slot, bands, slots):
            row0 = band * band_px
            row1 = min(height, row0 + band_px)
            srow0 = row0 * spp
            srow1 = row1 * spp
            # 1. clear the band's z-buffer and draw its triangles
            for lr in range(srow1 - srow0):
                for sc in range(samples_wide):
                    depth[lr, sc] = -math.inf
                    ids[lr, sc] = -1
            raster_band(bins, offsets[band], offsets[band + 1], tri_fixed, tri_q, tri_src,
                        tri_box, srow0, srow1, srow0, depth, ids, False)
            # 2. shade the samples row by row and box-filter the pixels
            for r in range(row0, row1):
                for m in range(4):
                    for c in range(width):
                        sums[m, c] = 0.0
                for sy in range(spp):
                    lr = (r - row0) * spp + sy
                    b = (cy - (r * spp + sy + 0.5)) * inv_focal       # image up
                    # 2a. what each sample looks up: the view ray (background) or the
                    # reflected ray (mirror), listed in order; spheremap mode and other
                    # backgrounds are done here
                    lookups = 0
                    c = -1                                  # sc // spp, without dividing
                    sx = spp - 1
                    for sc in range(samples_wide):
                        sx += 1
                        if sx == spp:
                            sx = 0
                            c += 1
                        tri = ids[lr, sc]
                        if tri < 0 and background_code != BACKGROUND_ENV:
                            if background_code == BACKGROUND_COLOUR:
                                sums[0, c] += params[5]
                                sums[1, c] += params[6]
                                sums[2, c] += params[7]
                            continue
                        # the camera ray through the sample centre
                        a = (sc + 0.5 - cx) * inv_focal                # image right
                        if perspective:
                            ox, oy, oz = ex, ey, ez
                            # forward + a right + b up has length >= 1: no scaling needed
                            dx = fx_ + a * rx_ + b * ux_
                            dy = fy_ + a * ry_ + b * uy_
                            dz = fz_ + a * rz_ + b * uz_
                            inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
                            dx *= inv
                            dy *= inv
                            dz *= inv
                        else:
                            ox = ex + a * rx_ + b * ux_
                            oy = ey + a * ry_ + b * uy_
                            oz = ez + a * rz_ + b * uz_
                            dx, dy, dz = fx_, fy_, fz_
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
                        sums[3, c] += 1.0
                        # where the ray meets the source triangle's plane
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
                        u, v = barycentrics(ox, oy, oz, dx, dy, dz, p0x, p0y, p0z,
                                            e1x, e1y, e1z, e2x, e2y, e2z)
                        w = 1.0 - u - v
                        # geometric normal: which side of the mirror the eye sees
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
                        weight = sample_point(ball, MIRRORBALL_KIND, s * ball_size,
                                              (1.0 - t) * ball_size, -1, filter_code,
                                              ball_basis, ball_origin, ball_axis_cell, 0, acc,
                                              slot, 0)
                        scale = filtered_scale(acc, slot, weight, alpha_index, scale)
                        sums[0, c] += acc[slot, 0, red_ch] * scale * tint_r
                        sums[1, c] += acc[slot, 0, green_ch] * scale * tint_g
                        sums[2, c] += acc[slot, 0, blue_ch] * scale * tint_b
                    # 2b. lat-long texel points of the whole row at once (a loop the
                    # compiler vectorises)
                    if latlong_bilinear and lookups > 0:
                        latlong_points(qx, qy, qz, lookups, env_height, env_width, cols, rows)
                    # 2c. the lookups
                    for n in range(lookups):
                        c = int(column[n])
                        if latlong_bilinear:
                            # the commonest map, a bilinear lat-long, is filtered here, as
                            # sample_direction would: its chain of helpers passes arrays,
                            # and every call level costs reference-count updates (more
                            # than the lookup itself). Taps that need the seamless rules
                            # (seam, poles) go the generic way.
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
                                    + w10 * env[tj + 1, ti, red_ch]
                                    + w11 * env[tj + 1, ti + 1, red_ch]))
                                vg = float(np.float32(
                                    w00 * env[tj, ti, green_ch] + w01 * env[tj, ti + 1, green_ch]
                                    + w10 * env[tj + 1, ti, green_ch]
                                    + w11 * env[tj + 1, ti + 1, green_ch]))
                                vb = float(np.float32(
                                    w00 * env[tj, ti, blue_ch] + w01 * env[tj, ti + 1, blue_ch]
                                    + w10 * env[tj + 1, ti, blue_ch]
                                    + w11 * env[tj + 1, ti + 1, blue_ch]))
                                scale = 1.0
                                if alpha_index >= 0:
                                    alpha = float(np.float32(
                                        w00 * env[tj, ti, alpha_index]
                                        + w01 * env[tj, ti + 1, alpha_index]
                                        + w10 * env[tj + 1, ti, alpha_index]
                                        + w11 * env[tj + 1, ti + 1, alpha_index]))
                                    if alpha > 1e-6:
                                        scale /= alpha
                                sums[0, c] += vr * scale * mul_r[n]
                                sums[1, c] += vg * scale * mul_g[n]
                                sums[2, c] += vb * scale * mul_b[n]
                                continue
                        for ch in range(channels):
                            acc[slot, 0, ch] = 0.0
                        if latlong_bilinear:
                            weight = sample_direction(env, 0, basis, origin, axis_cell, 0,
                                                      qx[n], qy[n], qz[n], 1, acc, slot, 0)
                        else:
                            weight = sample_direction(env, kind, basis, origin, axis_cell,
                                                      face_size, qx[n], qy[n], qz[n],
                                                      filter_code, acc, slot, 0)
                        scale = filtered_scale(acc, slot, weight, alpha_index, 1.0)
                        sums[0, c] += acc[slot, 0, red_ch] * scale * mul_r[n]
                        sums[1, c] += acc[slot, 0, green_ch] * scale * mul_g[n]
                        sums[2, c] += acc[slot, 0, blue_ch] * scale * mul_b[n]
                for c in range(width):
                    image[r, c, 0] = sums[0, c] * inv_samples
                    image[r, c, 1] = sums[1, c] * inv_samples
                    image[r, c, 2] = sums[2, c] * inv_samples
                    coverage[r, c] = sums[3, c] * inv_samples
                    if with_alpha:
                        image[r, c, 3] = sums[3, c] * inv_samples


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
        if alpha > 1e-6:
            scale /= alpha
    return scale
