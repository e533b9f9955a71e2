"""A look-development frame's samples put together: ground, mirror, background, box filter.

:func:`compose_frame` walks every camera sample once. Samples on a mesh or
billboard take the colour shaded for them beforehand; the others meet the
ground plane (from above, nearer than any hit) or see the map. A ground
sample's own colour is its albedo under the irradiance, less the light its
shadow texture says it misses; a mirroring ground blends in the colour
shaded for the mirrored object seen there, or else the map along the
reflected ray. Each pixel is the mean of its k x k samples. The NumPy
version is :func:`envmap.lookdev.frame.draw_reference`.

Camera rays are those of :mod:`envmap.kernels.surface` (the same
``camera`` parameter array).
"""

from __future__ import annotations

import math

import numpy as np

from .arctan import latlong_points
from .codes import BILINEAR, LATLONG
from .jit import jit, jit_parallel, prange
from .resample import interior_bilinear, sample_direction
from .surface import (
    CAMERA_EYE,
    CAMERA_FOCAL,
    CAMERA_FORWARD,
    CAMERA_HEIGHT,
    CAMERA_ORTHO,
    CAMERA_RIGHT,
    CAMERA_UP,
    CAMERA_WIDTH,
    camera_ray,
)

GROUND_HEIGHT, GROUND_ALBEDO, GROUND_IRRADIANCE, GROUND_STRENGTH = 0, 1, 4, 7
"""Offsets in the ``ground`` parameter array: the plane's y, the albedo (3), the irradiance
E(up)/pi (3) and the fraction of it the shadow takes (3);"""
GROUND_REFLECTANCE, GROUND_FLAGS, GROUND_SIZE = 10, 11, 12
"""the mirror's reflectance, the flags (:data:`GROUND_SHOWN` ...), and the array's length."""

GROUND_SHOWN, GROUND_SHADOW, GROUND_MIRROR, GROUND_TEXTURED = 1, 2, 4, 8
"""Flags: there is a ground; it takes its shadow texture; it mirrors; its albedo is per sample."""

BACKGROUND_ENV, BACKGROUND_TRANSPARENT, BACKGROUND_COLOUR = 0, 1, 2
"""What samples that meet nothing show (the codes of :mod:`envmap.render.options`)."""


@jit
def environment_rgb(src, kind, basis, origin, axis_cell, face_size, x, y, z, channel_map, acc,
                    slot):
    """(r, g, b) of the map along the unit direction (x, y, z), bilinear, seamless.

    Interior taps of a lat-long or a cube face are read here; the rest go
    through :func:`envmap.kernels.resample.sample_direction` with the
    accumulator row ``acc[slot, 0]``.
    """
    inside, ti, tj, tx, ty = interior_bilinear(kind, src.shape[0], src.shape[1], basis, origin,
                                               axis_cell, face_size, x, y, z)
    if inside:
        w00 = (1.0 - tx) * (1.0 - ty)
        w01 = tx * (1.0 - ty)
        w10 = (1.0 - tx) * ty
        w11 = tx * ty
        r = channel_map[0]
        g = channel_map[1]
        b = channel_map[2]
        return (w00 * src[tj, ti, r] + w01 * src[tj, ti + 1, r]
                + w10 * src[tj + 1, ti, r] + w11 * src[tj + 1, ti + 1, r],
                w00 * src[tj, ti, g] + w01 * src[tj, ti + 1, g]
                + w10 * src[tj + 1, ti, g] + w11 * src[tj + 1, ti + 1, g],
                w00 * src[tj, ti, b] + w01 * src[tj, ti + 1, b]
                + w10 * src[tj + 1, ti, b] + w11 * src[tj + 1, ti + 1, b])
    for ch in range(acc.shape[2]):
        acc[slot, 0, ch] = 0.0
    # constants go to helpers as np.int64: numba compiles a helper (and all it calls) once
    # more for every literal value it is called with
    weight = sample_direction(src, kind, basis, origin, axis_cell, face_size, x, y, z,
                              np.int64(BILINEAR), acc, slot, np.int64(0))
    return (acc[slot, 0, channel_map[0]] / weight, acc[slot, 0, channel_map[1]] / weight,
            acc[slot, 0, channel_map[2]] / weight)


SCRATCH_X, SCRATCH_Y, SCRATCH_Z, SCRATCH_COL, SCRATCH_ROW = 0, 1, 2, 3, 4
"""Rows of a worker's scratch: the directions to look up in the map, their texel points;"""
SCRATCH_BASE, SCRATCH_WEIGHT, SCRATCH_PIXEL = 5, 8, 9
"""the colour (3) each lookup adds to, the lookup's weight and the pixel it belongs to;"""
SCRATCH_SUM = 10
"""the pixel row's sums of r, g, b, alpha and coverage (5 rows)."""
SCRATCH_ROWS = 15
"""Rows of a worker's scratch (each ``W k`` long)."""


@jit
def compose_rows(slot, camera, k, hit_t, hit_colour, mirror_hit, mirror_colour, albedo, ground,
                 shadow, shadow_frame, env, kind, basis, origin, axis_cell, face_size,
                 channel_map, background_code, background_colour, scratch, acc, pixels,
                 coverage):
    """The pixel rows ``slot``, ``slot + slots``, ... of :func:`compose_frame` (one worker)."""
    ex, ey, ez = camera[CAMERA_EYE], camera[CAMERA_EYE + 1], camera[CAMERA_EYE + 2]
    fx, fy, fz = camera[CAMERA_FORWARD], camera[CAMERA_FORWARD + 1], camera[CAMERA_FORWARD + 2]
    rx, ry, rz = camera[CAMERA_RIGHT], camera[CAMERA_RIGHT + 1], camera[CAMERA_RIGHT + 2]
    ux, uy, uz = camera[CAMERA_UP], camera[CAMERA_UP + 1], camera[CAMERA_UP + 2]
    step = 1.0 / camera[CAMERA_FOCAL]
    sample_width = int(camera[CAMERA_WIDTH])
    half_w = 0.5 * camera[CAMERA_WIDTH]
    half_h = 0.5 * camera[CAMERA_HEIGHT]
    ortho = camera[CAMERA_ORTHO] != 0.0
    flags = int(ground[GROUND_FLAGS])
    shown = (flags & GROUND_SHOWN) != 0
    shadowed = (flags & GROUND_SHADOW) != 0
    mirrors = (flags & GROUND_MIRROR) != 0 and ground[GROUND_REFLECTANCE] > 0.0
    textured = (flags & GROUND_TEXTURED) != 0
    height = ground[GROUND_HEIGHT]
    reflectance = ground[GROUND_REFLECTANCE]
    strength_mean = (ground[GROUND_STRENGTH] + ground[GROUND_STRENGTH + 1]
                     + ground[GROUND_STRENGTH + 2]) / 3.0
    x0, z0, texel = shadow_frame[0], shadow_frame[1], shadow_frame[2]
    size = shadow.shape[0] - 2
    transparent = background_code == BACKGROUND_TRANSPARENT
    rows = pixels.shape[0]
    cols = pixels.shape[1]
    env_height = env.shape[0]
    env_width = env.shape[1]
    latlong = kind == LATLONG
    red_ch, green_ch, blue_ch = channel_map[0], channel_map[1], channel_map[2]
    slots = scratch.shape[0]
    inv = 1.0 / (k * k)
    block = scratch[slot]
    qx = block[SCRATCH_X]
    qy = block[SCRATCH_Y]
    qz = block[SCRATCH_Z]
    qcol = block[SCRATCH_COL]
    qrow = block[SCRATCH_ROW]
    for prow in range(slot, rows, slots):
        for c in range(cols):
            for s in range(5):
                block[SCRATCH_SUM + s, c] = 0.0
        for sj in range(k):
            srow = prow * k + sj
            count = 0
            for scol in range(sample_width):
                pixel = scol // k
                n = srow * sample_width + scol
                if hit_t[n] < math.inf:
                    block[SCRATCH_SUM, pixel] += hit_colour[n, 0]
                    block[SCRATCH_SUM + 1, pixel] += hit_colour[n, 1]
                    block[SCRATCH_SUM + 2, pixel] += hit_colour[n, 2]
                    block[SCRATCH_SUM + 3, pixel] += 1.0
                    block[SCRATCH_SUM + 4, pixel] += 1.0
                    continue
                a = (scol + 0.5 - half_w) * step
                b = (half_h - (srow + 0.5)) * step
                ox, oy, oz, dx, dy, dz = camera_ray(ex, ey, ez, fx, fy, fz, rx, ry, rz, ux,
                                                    uy, uz, ortho, a, b)
                if shown and oy > height and dy < 0.0:
                    t = (height - oy) / dy
                    px = ox + t * dx
                    pz = oz + t * dz
                    occ = 0.0
                    if shadowed:
                        gx = min(max((px - x0) / texel + 0.5, 0.0), size + 1.0)
                        gz = min(max((pz - z0) / texel + 0.5, 0.0), size + 1.0)
                        j0 = min(int(gx), size)
                        i0 = min(int(gz), size)
                        wx = gx - j0
                        wz = gz - i0
                        occ = ((shadow[i0, j0] * (1.0 - wx) + shadow[i0, j0 + 1] * wx)
                               * (1.0 - wz)
                               + (shadow[i0 + 1, j0] * (1.0 - wx) + shadow[i0 + 1, j0 + 1] * wx)
                               * wz)
                    if textured:
                        ar, ag, ab = albedo[n, 0], albedo[n, 1], albedo[n, 2]
                    else:
                        ar = ground[GROUND_ALBEDO]
                        ag = ground[GROUND_ALBEDO + 1]
                        ab = ground[GROUND_ALBEDO + 2]
                    own_r = ar * ground[GROUND_IRRADIANCE] * (1.0 - occ * ground[GROUND_STRENGTH])
                    own_g = ag * ground[GROUND_IRRADIANCE + 1] * (
                        1.0 - occ * ground[GROUND_STRENGTH + 1])
                    own_b = ab * ground[GROUND_IRRADIANCE + 2] * (
                        1.0 - occ * ground[GROUND_STRENGTH + 2])
                    own_a = occ * strength_mean
                    if mirrors:
                        if mirror_hit[n]:
                            mr, mg, mb = mirror_colour[n, 0], mirror_colour[n, 1], mirror_colour[n, 2]
                            if transparent:
                                block[SCRATCH_SUM, pixel] += reflectance * mr
                                block[SCRATCH_SUM + 1, pixel] += reflectance * mg
                                block[SCRATCH_SUM + 2, pixel] += reflectance * mb
                                block[SCRATCH_SUM + 3, pixel] += (reflectance
                                                                  + (1.0 - reflectance) * own_a)
                            else:
                                keep = 1.0 - reflectance
                                block[SCRATCH_SUM, pixel] += keep * own_r + reflectance * mr
                                block[SCRATCH_SUM + 1, pixel] += keep * own_g + reflectance * mg
                                block[SCRATCH_SUM + 2, pixel] += keep * own_b + reflectance * mb
                                block[SCRATCH_SUM + 3, pixel] += 1.0
                        elif transparent:
                            block[SCRATCH_SUM + 3, pixel] += own_a
                        else:
                            # the map along the reflected ray, looked up below
                            qx[count] = dx
                            qy[count] = -dy
                            qz[count] = dz
                            block[SCRATCH_BASE, count] = (1.0 - reflectance) * own_r
                            block[SCRATCH_BASE + 1, count] = (1.0 - reflectance) * own_g
                            block[SCRATCH_BASE + 2, count] = (1.0 - reflectance) * own_b
                            block[SCRATCH_WEIGHT, count] = reflectance
                            block[SCRATCH_PIXEL, count] = pixel
                            block[SCRATCH_SUM + 3, pixel] += 1.0
                            count += 1
                    elif transparent:
                        block[SCRATCH_SUM + 3, pixel] += own_a
                    else:
                        block[SCRATCH_SUM, pixel] += own_r
                        block[SCRATCH_SUM + 1, pixel] += own_g
                        block[SCRATCH_SUM + 2, pixel] += own_b
                        block[SCRATCH_SUM + 3, pixel] += 1.0
                    continue
                if background_code == BACKGROUND_ENV:
                    qx[count] = dx
                    qy[count] = dy
                    qz[count] = dz
                    block[SCRATCH_BASE, count] = 0.0
                    block[SCRATCH_BASE + 1, count] = 0.0
                    block[SCRATCH_BASE + 2, count] = 0.0
                    block[SCRATCH_WEIGHT, count] = 1.0
                    block[SCRATCH_PIXEL, count] = pixel
                    block[SCRATCH_SUM + 3, pixel] += 1.0
                    count += 1
                elif background_code == BACKGROUND_COLOUR:
                    block[SCRATCH_SUM, pixel] += background_colour[0]
                    block[SCRATCH_SUM + 1, pixel] += background_colour[1]
                    block[SCRATCH_SUM + 2, pixel] += background_colour[2]
                    block[SCRATCH_SUM + 3, pixel] += 1.0
            # the listed lookups: a lat-long's texel points in one vectorised loop
            if latlong and count > 0:
                latlong_points(qx, qy, qz, np.int64(count), env_height, env_width, qcol, qrow)
            for m in range(count):
                pixel = int(block[SCRATCH_PIXEL, m])
                weight = block[SCRATCH_WEIGHT, m]
                direct = False
                if latlong:
                    tfx = qcol[m] - 0.5
                    tfy = qrow[m] - 0.5
                    ti = int(math.floor(tfx))
                    tj = int(math.floor(tfy))
                    if 0 <= ti < env_width - 1 and 0 <= tj < env_height - 1:
                        tx = tfx - ti
                        ty = tfy - tj
                        w00 = (1.0 - tx) * (1.0 - ty)
                        w01 = tx * (1.0 - ty)
                        w10 = (1.0 - tx) * ty
                        w11 = tx * ty
                        er = (w00 * env[tj, ti, red_ch] + w01 * env[tj, ti + 1, red_ch]
                              + w10 * env[tj + 1, ti, red_ch] + w11 * env[tj + 1, ti + 1, red_ch])
                        eg = (w00 * env[tj, ti, green_ch] + w01 * env[tj, ti + 1, green_ch]
                              + w10 * env[tj + 1, ti, green_ch]
                              + w11 * env[tj + 1, ti + 1, green_ch])
                        eb = (w00 * env[tj, ti, blue_ch] + w01 * env[tj, ti + 1, blue_ch]
                              + w10 * env[tj + 1, ti, blue_ch] + w11 * env[tj + 1, ti + 1, blue_ch])
                        direct = True
                if not direct:
                    er, eg, eb = environment_rgb(env, kind, basis, origin, axis_cell,
                                                 face_size, qx[m], qy[m], qz[m], channel_map,
                                                 acc, slot)
                block[SCRATCH_SUM, pixel] += block[SCRATCH_BASE, m] + weight * er
                block[SCRATCH_SUM + 1, pixel] += block[SCRATCH_BASE + 1, m] + weight * eg
                block[SCRATCH_SUM + 2, pixel] += block[SCRATCH_BASE + 2, m] + weight * eb
        for c in range(cols):
            pixels[prow, c, 0] = block[SCRATCH_SUM, c] * inv
            pixels[prow, c, 1] = block[SCRATCH_SUM + 1, c] * inv
            pixels[prow, c, 2] = block[SCRATCH_SUM + 2, c] * inv
            if pixels.shape[2] == 4:
                pixels[prow, c, 3] = block[SCRATCH_SUM + 3, c] * inv
            coverage[prow, c] = block[SCRATCH_SUM + 4, c] * inv


@jit_parallel
def compose_frame(camera, k, hit_t, hit_colour, mirror_hit, mirror_colour, albedo, ground,
                  shadow, shadow_frame, env, kind, basis, origin, axis_cell, face_size,
                  channel_map, background_code, background_colour, scratch, acc, pixels,
                  coverage):
    """Fill ``pixels`` (H, W, 3 or 4) and ``coverage`` (H, W) from the frame's samples.

    Each worker takes every ``slots``-th pixel row. A sample row is walked
    twice: first every sample is settled except for its lookups in the map,
    which are listed; then the listed directions' texel points are computed
    in one loop the compiler vectorises (a lat-long's two arc tangents are
    most of a lookup's cost) and read.

    Parameters
    ----------
    camera : (CAMERA_SIZE,) float64
        As :func:`envmap.kernels.surface.surface_points` takes it.
    k : int
        Samples per pixel along each axis.
    hit_t : (H k * W k,) float64
        Distance to the mesh or billboard each sample sees; inf for none.
    hit_colour : (H k * W k, 3) float32
        Its shaded colour.
    mirror_hit : (H k * W k,) bool
        Whether a ground sample's mirror shows an object.
    mirror_colour : (H k * W k, 3) float32
        That object's shaded colour.
    albedo : (H k * W k, 3) or (1, 3) float32
        The ground's albedo per sample (with ``GROUND_TEXTURED``), else unused.
    ground : (GROUND_SIZE,) float64
    shadow : (S + 2, S + 2) float32
        The shadow texture with a border of zeros (unused without ``GROUND_SHADOW``).
    shadow_frame : (3,) float64
        x0, z0 and the texel size of the unpadded texture.
    env, kind, basis, origin, axis_cell, face_size
        The map and its projection tables.
    channel_map : (3,) int64
        The map's channels giving R, G, B.
    background_code : int
    background_colour : (3,) float64
    scratch : (slots, SCRATCH_ROWS, W k) float64
        One block per worker (see ``SCRATCH_*``).
    acc : (slots, 1, C) float32
        Accumulators of the generic map lookups, one row per worker.
    pixels : (H, W, 3 or 4) float32
    coverage : (H, W) float32
    """
    for worker in prange(scratch.shape[0]):
        compose_rows(np.int64(worker), camera, k, hit_t, hit_colour, mirror_hit, mirror_colour, albedo,
                     ground, shadow, shadow_frame, env, kind, basis, origin, axis_cell,
                     face_size, channel_map, background_code, background_colour, scratch, acc,
                     pixels, coverage)
