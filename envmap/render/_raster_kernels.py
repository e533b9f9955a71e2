"""Rasterizer kernels: projection, clipping, binning and z-buffered coverage.

The renderer draws on a *sample grid*: an image ``k`` times larger than the
output in both directions (``k x k`` samples per pixel). Sample (column X,
row Y) is the point ``(X + 0.5, Y + 0.5)`` of that grid, which is the centre
of sub-pixel ``(X mod k, Y mod k)`` of pixel ``(X // k, Y // k)``.

Pipeline (each stage a kernel; :mod:`envmap.render.raster` drives them):

1. :func:`project_vertices` -- homogeneous sample-grid coordinates
   ``(hx, hy, hw)`` and eye depth ``ed`` of every vertex. Screen position is
   ``(hx / hw, hy / hw)``; ``hw = ed`` for a perspective camera, 1 for an
   orthographic one.
2. :func:`setup_triangles` -- per triangle: cull back faces (optionally) and
   triangles outside one clip plane; snap the others that need no clipping
   to fixed point and store them as *raster triangles*.
3. :func:`clip_triangles` -- the rest are clipped against five planes (near,
   and a guard band around the image that keeps fixed-point coordinates
   small) and fan-triangulated into extra raster triangles.
4. :func:`count_bins` / :func:`fill_bins` -- raster triangles are listed
   per band of sample rows.
5. :func:`raster_band` -- coverage and depth test of a band's raster
   triangles within that band; :func:`rasterize_bands` runs it over all
   bands in parallel for the visibility and coverage-count queries, and the
   shading kernel calls it band by band.

Fill rule
---------
Vertices are snapped to 1/256 of a sample (:data:`SUBPIXEL`), and edge
functions are evaluated exactly in int64. A sample is covered when it lies
strictly inside all three edges, or on an edge that is a *top* or *left*
edge. With ``E(p) = A px + B py + C`` and the triangle wound so that its
inside is positive, an edge is a left edge when ``A > 0`` (the inside is to
its right, +x) and a top edge when ``A == 0, B > 0`` (horizontal, inside
below, +y with rows going down). The two triangles sharing an edge see it
with opposite (A, B), so exactly one of them owns every sample on it: no
cracks and no double coverage. Clipping keeps this: an edge crossing a plane
is cut at a point computed from its inside end towards its outside end, so
both triangles sharing it get the same point.

Depth
-----
Each raster vertex carries a key ``q`` that is affine in screen space and
larger for nearer points: ``1 / ed`` (perspective) or ``-ed``
(orthographic). The z-buffer keeps the largest q; exact ties go to the
lower source-triangle index, so the result does not depend on drawing order.
"""

from __future__ import annotations

import math

from ..kernels.jit import jit, jit_parallel, prange

SUBPIXEL = 256
"""Fixed-point steps per sample (8 bits of sub-sample precision)."""
HALF_SUBPIXEL = 128
"""Fixed-point offset of a sample centre from its sample's corner."""
MAX_POLYGON = 16
"""Room in the clipping buffers (a triangle clipped by five planes has at most 8 corners)."""
FAN_SLOTS = 6
"""Raster triangles reserved per clipped triangle (fan of an octagon)."""
PLANES = 5
"""Clip planes: near, left, right, top, bottom (guard band)."""


@jit
def project_vertices(positions, view, limits, clip, outcode):
    """Homogeneous sample-grid coordinates and clip outcodes of every vertex.

    Serial: a few nanoseconds per vertex, less than waking the worker threads.

    Parameters
    ----------
    positions : (V, 3) float64
        Vertex positions (unit frame).
    view : (16,) float64
        Camera: eye (0:3), right (3:6), up (6:9), forward (9:12), focal length
        in samples (12), image centre cx, cy in samples (13, 14), 1.0 for a
        perspective camera or 0.0 for an orthographic one (15).
    limits : (5,) float64
        Near distance and guard band (see :func:`plane_distance`).
    clip : (V, 7) float64
        Output: ``hx, hy, hw, ed`` per vertex, then for vertices inside every
        plane their screen point ``hx / hw, hy / hw`` and depth key
        (:func:`depth_key`), which :func:`setup_triangles` would otherwise
        compute once per triangle corner (zeros for the others).
    outcode : (V,) int64
        Output: bit p set when the vertex is outside clip plane p.
    """
    near, xmin, xmax, ymin, ymax = limits[0], limits[1], limits[2], limits[3], limits[4]
    focal = view[12]
    cx = view[13]
    cy = view[14]
    perspective = view[15] > 0.5
    for v in range(positions.shape[0]):
        px = positions[v, 0] - view[0]
        py = positions[v, 1] - view[1]
        pz = positions[v, 2] - view[2]
        ex = px * view[3] + py * view[4] + pz * view[5]       # along right
        ey = px * view[6] + py * view[7] + pz * view[8]       # along up
        ed = px * view[9] + py * view[10] + pz * view[11]     # along forward
        if perspective:
            clip[v, 0] = cx * ed + focal * ex
            clip[v, 1] = cy * ed - focal * ey
            clip[v, 2] = ed
        else:
            clip[v, 0] = cx + focal * ex
            clip[v, 1] = cy - focal * ey
            clip[v, 2] = 1.0
        clip[v, 3] = ed
        code = 0
        for plane in range(PLANES):
            if plane_distance(plane, clip[v, 0], clip[v, 1], clip[v, 2], ed, near, xmin, xmax,
                              ymin, ymax) < 0.0:
                code |= 1 << plane
        outcode[v] = code
        if code == 0:
            clip[v, 4] = clip[v, 0] / clip[v, 2]
            clip[v, 5] = clip[v, 1] / clip[v, 2]
            clip[v, 6] = depth_key(ed, perspective)
        else:
            clip[v, 4] = 0.0
            clip[v, 5] = 0.0
            clip[v, 6] = 0.0


@jit
def plane_distance(plane, hx, hy, hw, ed, near, xmin, xmax, ymin, ymax):
    """Signed distance (>= 0 inside) of a homogeneous vertex from clip plane ``plane``.

    The planes are the near plane ``ed = near`` and the guard band
    ``xmin <= hx / hw <= xmax``, ``ymin <= hy / hw <= ymax`` (in samples); the
    kernels carry the five numbers as ``limits`` (5,) float64. All five
    distances are linear in the vertex, so clipping can interpolate them
    along an edge.
    """
    if plane == 0:
        return ed - near
    if plane == 1:
        return hx - xmin * hw
    if plane == 2:
        return xmax * hw - hx
    if plane == 3:
        return hy - ymin * hw
    return ymax * hw - hy


@jit
def snap(value):
    """Fixed-point coordinate (int) of a sample-grid coordinate: round(value * 256)."""
    return int(math.floor(value * SUBPIXEL + 0.5))


@jit
def mark_empty(slot, tri_box):
    """Give raster triangle ``slot`` an empty box, so binning skips it."""
    tri_box[slot, 0] = 0
    tri_box[slot, 1] = -1
    tri_box[slot, 2] = 0
    tri_box[slot, 3] = -1


@jit
def snap_triangle(x0, y0, q0, x1, y1, q1, x2, y2, q2, width, height):
    """Snap one screen triangle to fixed point; scalars in, scalars out.

    The triangle is wound so that its edge functions are positive inside.
    Its box is the range of sample columns and rows whose centres may be
    covered, clipped to the image. Returns ``(ok, fx0, fy0, fx1, fy1, fx2,
    fy2, q0, q1, q2, col_lo, col_hi, row_lo, row_hi)``; ``ok`` is False for
    triangles with no area or no sample centre in their box.
    """
    fx0 = snap(x0)
    fy0 = snap(y0)
    fx1 = snap(x1)
    fy1 = snap(y1)
    fx2 = snap(x2)
    fy2 = snap(y2)
    area = (fx2 - fx1) * (fy0 - fy1) - (fy2 - fy1) * (fx0 - fx1)
    if area < 0:
        fx1, fx2 = fx2, fx1
        fy1, fy2 = fy2, fy1
        q1, q2 = q2, q1
    # samples whose centre (256 i + 128) lies within [min, max] of the corners
    col_lo = max(-((HALF_SUBPIXEL - min(fx0, fx1, fx2)) // SUBPIXEL), 0)
    col_hi = min((max(fx0, fx1, fx2) - HALF_SUBPIXEL) // SUBPIXEL, width - 1)
    row_lo = max(-((HALF_SUBPIXEL - min(fy0, fy1, fy2)) // SUBPIXEL), 0)
    row_hi = min((max(fy0, fy1, fy2) - HALF_SUBPIXEL) // SUBPIXEL, height - 1)
    ok = area != 0 and col_lo <= col_hi and row_lo <= row_hi
    return (ok, fx0, fy0, fx1, fy1, fx2, fy2, q0, q1, q2, col_lo, col_hi, row_lo, row_hi)


@jit
def store_triangle(snapped, source, slot, tri_fixed, tri_q, tri_src, tri_box):
    """Store a :func:`snap_triangle` result as raster triangle ``slot`` (an empty box if not ok)."""
    (ok, fx0, fy0, fx1, fy1, fx2, fy2, q0, q1, q2, col_lo, col_hi, row_lo,
     row_hi) = snapped
    if not ok:
        tri_box[slot, 0] = 0
        tri_box[slot, 1] = -1
        tri_box[slot, 2] = 0
        tri_box[slot, 3] = -1
        return False
    tri_fixed[slot, 0] = fx0
    tri_fixed[slot, 1] = fy0
    tri_fixed[slot, 2] = fx1
    tri_fixed[slot, 3] = fy1
    tri_fixed[slot, 4] = fx2
    tri_fixed[slot, 5] = fy2
    tri_q[slot, 0] = q0
    tri_q[slot, 1] = q1
    tri_q[slot, 2] = q2
    tri_src[slot] = source
    tri_box[slot, 0] = col_lo
    tri_box[slot, 1] = col_hi
    tri_box[slot, 2] = row_lo
    tri_box[slot, 3] = row_hi
    return True


@jit
def emit_triangle(x0, y0, q0, x1, y1, q1, x2, y2, q2, source, slot, width, height,
                  tri_fixed, tri_q, tri_src, tri_box):
    """Snap one screen triangle and store it as raster triangle ``slot``.

    Returns False (and stores an empty box) for triangles with no area or
    no sample centre in their box (see :func:`snap_triangle`).
    """
    return store_triangle(snap_triangle(x0, y0, q0, x1, y1, q1, x2, y2, q2, width, height),
                          source, slot, tri_fixed, tri_q, tri_src, tri_box)


@jit
def depth_key(ed, perspective):
    """The z-buffer key of an eye depth: larger is nearer."""
    if perspective:
        return 1.0 / ed
    return -ed


@jit_parallel
def setup_triangles(faces, clip, outcode, positions, view, cull_back, width, height,
                    status, tri_fixed, tri_q, tri_src, tri_box):
    """Classify every triangle and store those that need no clipping.

    Parameters
    ----------
    faces : (F, 3) int64
        Vertex indices, wound so that ``(p1 - p0) x (p2 - p0)`` is the outer side.
    clip, outcode : (V, 7) float64, (V,) int64
        From :func:`project_vertices`.
    positions : (V, 3) float64
        Vertex positions (for the back-face test).
    view : (16,) float64
        Camera (see :func:`project_vertices`).
    cull_back : bool
        Skip triangles whose outer side faces away from the eye.
    width, height : int
        Sample-grid size.
    status : (F,) int8
        Output: 0 nothing to draw, 1 stored as raster triangle t, 2 needs clipping.
    tri_fixed, tri_q, tri_src, tri_box : (N, 6) int64, (N, 3) float64, (N,) int64, (N, 4) int64
        Raster triangles (the first F slots are written here): fixed-point
        corners, depth keys, source triangle, and sample box
        (col_lo, col_hi, row_lo, row_hi).
    """
    perspective = view[15] > 0.5
    # no calls that pass arrays here: each would cost reference-count updates that
    # the workers contend for (more than the triangle's own work)
    for t in prange(faces.shape[0]):
        i0 = faces[t, 0]
        i1 = faces[t, 1]
        i2 = faces[t, 2]
        draw = True
        if cull_back:
            ax = positions[i1, 0] - positions[i0, 0]
            ay = positions[i1, 1] - positions[i0, 1]
            az = positions[i1, 2] - positions[i0, 2]
            bx = positions[i2, 0] - positions[i0, 0]
            by = positions[i2, 1] - positions[i0, 1]
            bz = positions[i2, 2] - positions[i0, 2]
            gx = ay * bz - az * by
            gy = az * bx - ax * bz
            gz = ax * by - ay * bx
            if perspective:
                facing = (gx * (positions[i0, 0] - view[0]) + gy * (positions[i0, 1] - view[1])
                          + gz * (positions[i0, 2] - view[2]))
            else:
                facing = gx * view[9] + gy * view[10] + gz * view[11]
            draw = not facing > 0.0
        code = 0
        if draw:
            if outcode[i0] & outcode[i1] & outcode[i2]:
                draw = False               # all corners outside one plane: nothing to draw
            elif outcode[i0] | outcode[i1] | outcode[i2]:
                code = 2                   # some corners outside: clip
                draw = False
        if draw:
            (ok, fx0, fy0, fx1, fy1, fx2, fy2, q0, q1, q2, col_lo, col_hi, row_lo,
             row_hi) = snap_triangle(clip[i0, 4], clip[i0, 5], clip[i0, 6],
                                     clip[i1, 4], clip[i1, 5], clip[i1, 6],
                                     clip[i2, 4], clip[i2, 5], clip[i2, 6], width, height)
            if ok:
                code = 1
                tri_fixed[t, 0] = fx0
                tri_fixed[t, 1] = fy0
                tri_fixed[t, 2] = fx1
                tri_fixed[t, 3] = fy1
                tri_fixed[t, 4] = fx2
                tri_fixed[t, 5] = fy2
                tri_q[t, 0] = q0
                tri_q[t, 1] = q1
                tri_q[t, 2] = q2
                tri_src[t] = t
                tri_box[t, 0] = col_lo
                tri_box[t, 1] = col_hi
                tri_box[t, 2] = row_lo
                tri_box[t, 3] = row_hi
        status[t] = code
        if code != 1:
            tri_box[t, 0] = 0                  # an empty box: binning skips it
            tri_box[t, 1] = -1
            tri_box[t, 2] = 0
            tri_box[t, 3] = -1


@jit
def clip_polygon(src, count, dst, plane, limits):
    """Sutherland-Hodgman: clip polygon src[:count] (rows hx, hy, hw, ed) by one plane into dst.

    Each crossing point is computed from the edge's inside corner towards its
    outside corner, whichever way the polygon walks the edge, so neighbouring
    triangles agree on it exactly. Returns the new corner count.
    """
    out = 0
    for i in range(count):
        j = i + 1 if i + 1 < count else 0
        da = plane_distance(plane, src[i, 0], src[i, 1], src[i, 2], src[i, 3], limits[0],
                            limits[1], limits[2], limits[3], limits[4])
        db = plane_distance(plane, src[j, 0], src[j, 1], src[j, 2], src[j, 3], limits[0],
                            limits[1], limits[2], limits[3], limits[4])
        if da >= 0.0:
            for m in range(4):
                dst[out, m] = src[i, m]
            out += 1
            if db < 0.0:
                s = da / (da - db)
                for m in range(4):
                    dst[out, m] = src[i, m] + s * (src[j, m] - src[i, m])
                out += 1
        elif db >= 0.0:
            s = db / (db - da)
            for m in range(4):
                dst[out, m] = src[j, m] + s * (src[i, m] - src[j, m])
            out += 1
    return out


@jit
def clip_triangles(todo, faces, clip, view, limits, width, height, first_slot, poly_a, poly_b,
                   tri_fixed, tri_q, tri_src, tri_box):
    """Clip the triangles listed in ``todo`` and store their fans.

    Parameters
    ----------
    todo : (M,) int64
        Triangles with status 2 from :func:`setup_triangles`.
    first_slot : int
        Raster-triangle slot of the first fan; triangle ``todo[j]`` uses
        slots ``first_slot + 6 j`` ... ``+ 5`` (unused ones get empty boxes).
    poly_a, poly_b : (16, 4) float64
        Scratch polygons.

    Returns
    -------
    int
        Number of raster triangles stored.
    """
    perspective = view[15] > 0.5
    stored = 0
    for j in range(todo.shape[0]):
        t = todo[j]
        for corner in range(3):
            v = faces[t, corner]
            for m in range(4):
                poly_a[corner, m] = clip[v, m]
        count = 3
        for plane in range(PLANES):
            count = clip_polygon(poly_a, count, poly_b, plane, limits)
            for i in range(count):
                for m in range(4):
                    poly_a[i, m] = poly_b[i, m]
            if count < 3:
                break
        base = first_slot + FAN_SLOTS * j
        for m in range(FAN_SLOTS):
            mark_empty(base + m, tri_box)
        if count < 3:
            continue
        x0 = poly_a[0, 0] / poly_a[0, 2]
        y0 = poly_a[0, 1] / poly_a[0, 2]
        q0 = depth_key(poly_a[0, 3], perspective)
        for m in range(count - 2):
            a = m + 1
            b = m + 2
            if emit_triangle(x0, y0, q0,
                             poly_a[a, 0] / poly_a[a, 2], poly_a[a, 1] / poly_a[a, 2],
                             depth_key(poly_a[a, 3], perspective),
                             poly_a[b, 0] / poly_a[b, 2], poly_a[b, 1] / poly_a[b, 2],
                             depth_key(poly_a[b, 3], perspective),
                             t, base + m, width, height, tri_fixed, tri_q, tri_src, tri_box):
                stored += 1
    return stored


@jit
def count_bins(tri_box, band_rows, counts):
    """counts[b + 1] = number of raster triangles touching band b; then a running sum.

    ``counts`` (bands + 1,) int64 is zero on entry and holds the start of
    each band's list in :func:`fill_bins`'s output on exit.
    """
    for t in range(tri_box.shape[0]):
        if tri_box[t, 0] > tri_box[t, 1]:
            continue
        for b in range(tri_box[t, 2] // band_rows, tri_box[t, 3] // band_rows + 1):
            counts[b + 1] += 1
    for b in range(1, counts.shape[0]):
        counts[b] += counts[b - 1]


@jit
def fill_bins(tri_box, band_rows, offsets, cursor, bins):
    """List raster triangles per band, in increasing index order.

    ``cursor`` (bands,) int64 is scratch (zero on entry); ``bins`` has
    ``offsets[-1]`` entries.
    """
    for t in range(tri_box.shape[0]):
        if tri_box[t, 0] > tri_box[t, 1]:
            continue
        for b in range(tri_box[t, 2] // band_rows, tri_box[t, 3] // band_rows + 1):
            bins[offsets[b] + cursor[b]] = t
            cursor[b] += 1


@jit
def is_top_left(a, b):
    """Whether an edge with gradient (A, B) owns the samples lying on it."""
    return a > 0 or (a == 0 and b > 0)


@jit
def raster_band(bins, start, stop, tri_fixed, tri_q, tri_src, tri_box, row_lo, row_hi,
                row_offset, depth, ids, count_only):
    """Cover the samples of raster triangles ``bins[start:stop]`` in sample rows [row_lo, row_hi).

    One call draws a band's whole list: the triangles are small (a few
    samples each at 100 000 triangles), and a call per triangle would cost
    more in passing arrays than in drawing.

    Parameters
    ----------
    bins : (B,) int64
        Raster triangle indices (see :func:`fill_bins`).
    start, stop : int
        The range of ``bins`` to draw.
    tri_fixed, tri_q, tri_src, tri_box
        Raster triangles (see :func:`setup_triangles`).
    row_lo, row_hi : int
        Sample rows of the band being drawn.
    row_offset : int
        Sample row held by row 0 of ``depth`` and ``ids``.
    depth : (R, W) float64
        Depth keys (``-inf`` where empty).
    ids : (R, W) int32
        Source triangle of each sample (-1 where empty); with
        ``count_only``, the number of raster triangles covering it.
    count_only : bool
        Count coverage instead of depth testing (for tests of the fill rule).
    """
    for n in range(start, stop):
        t = bins[n]
        col_lo = tri_box[t, 0]
        col_hi = tri_box[t, 1]
        r0 = max(tri_box[t, 2], row_lo)
        r1 = min(tri_box[t, 3], row_hi - 1)
        if r0 > r1 or col_lo > col_hi:
            continue
        x0 = tri_fixed[t, 0]
        y0 = tri_fixed[t, 1]
        x1 = tri_fixed[t, 2]
        y1 = tri_fixed[t, 3]
        x2 = tri_fixed[t, 4]
        y2 = tri_fixed[t, 5]
        # edge i is opposite corner i: E_i(p) = A_i (px - a_x) + B_i (py - a_y)
        a0 = y1 - y2
        b0 = x2 - x1
        a1 = y2 - y0
        b1 = x0 - x2
        a2 = y0 - y1
        b2 = x1 - x0
        bias0 = 0 if is_top_left(a0, b0) else -1
        bias1 = 0 if is_top_left(a1, b1) else -1
        bias2 = 0 if is_top_left(a2, b2) else -1
        area = b0 * (y0 - y1) + a0 * (x0 - x1)
        inv_area = 1.0 / area
        q0 = tri_q[t, 0]
        q1 = tri_q[t, 1]
        q2 = tri_q[t, 2]
        source = tri_src[t]
        step0 = a0 * SUBPIXEL
        step1 = a1 * SUBPIXEL
        step2 = a2 * SUBPIXEL
        px = col_lo * SUBPIXEL + HALF_SUBPIXEL
        for row in range(r0, r1 + 1):
            py = row * SUBPIXEL + HALF_SUBPIXEL
            # biased edge values: covered iff all three are >= 0
            e0 = a0 * (px - x1) + b0 * (py - y1) + bias0
            e1 = a1 * (px - x2) + b1 * (py - y2) + bias1
            e2 = a2 * (px - x0) + b2 * (py - y0) + bias2
            local = row - row_offset
            for col in range(col_lo, col_hi + 1):
                if (e0 | e1 | e2) >= 0:
                    if count_only:
                        ids[local, col] += 1
                    else:
                        q = ((e0 - bias0) * q0 + (e1 - bias1) * q1 + (e2 - bias2) * q2) * inv_area
                        best = depth[local, col]
                        if q > best or (q == best and source < ids[local, col]):
                            depth[local, col] = q
                            ids[local, col] = source
                e0 += step0
                e1 += step1
                e2 += step2


@jit_parallel
def rasterize_bands(bins, offsets, band_rows, tri_fixed, tri_q, tri_src, tri_box, depth, ids,
                    count_only):
    """Draw every band into full-size buffers, bands in parallel.

    ``depth`` (H, W) float64 starts at ``-inf`` and ``ids`` (H, W) int32 at
    -1 (or 0 with ``count_only``). Bands own disjoint rows, so no two
    threads write the same sample.
    """
    height = ids.shape[0]
    bands = offsets.shape[0] - 1
    for b in prange(bands):
        row_lo = b * band_rows
        row_hi = min(height, row_lo + band_rows)
        raster_band(bins, offsets[b], offsets[b + 1], tri_fixed, tri_q, tri_src, tri_box,
                    row_lo, row_hi, 0, depth, ids, count_only)
