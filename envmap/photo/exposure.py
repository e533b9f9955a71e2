"""Merging a bracket of exposures into linear radiance: :func:`merge_exposures`.

Linear inputs (float arrays from OpenEXR or float TIFF, or 16-bit codes of a linear
TIFF) are divided by their exposure times and averaged with weights proportional to the
square of the time (the inverse variance of ``z / t`` under a sensor's read noise, which
keeps the nearly black short exposures from biasing the result), leaving out every pixel
that is clipped in that exposure (any channel at or above :data:`CLIP_LEVEL` of white) or lost in the
noise (below :data:`NOISE_LEVEL`).  A pixel clipped in every exposure keeps the
shortest one's value, a lower bound, and is counted as saturated.

8-bit inputs (JPEG, PNG codes) are display-encoded: they are linearised by a camera
response recovered from the bracket itself (Debevec and Malik, SIGGRAPH 1997: the
least-squares solution for ``g(z) = ln(E t)`` over sampled pixels with a smoothness
term) or by the sRGB curve.  The recovered curve is known up to a constant, which is
fixed so that mid-grey (code 128) means what the sRGB curve says it means.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..errors import PhotoError

__all__ = ["MergedExposures", "merge_exposures", "recover_response", "srgb_response",
           "RESPONSES", "CLIP_LEVEL", "NOISE_LEVEL"]

CLIP_LEVEL = 0.98
"""Share of white at and above which a value counts as clipped."""

NOISE_LEVEL = 0.002
"""Share of white below which a linear value is noise."""

CODE_CLIP = 250
"""8-bit codes at and above which a value counts as clipped."""

CODE_NOISE = 5
"""8-bit codes at and below which a value counts as noise."""

RESPONSES = ("recover", "srgb")
"""How 8-bit brackets are linearised: a response recovered from the bracket, or the sRGB curve."""

SMOOTHNESS = 200.0
"""Weight of the second-difference term in the response's least squares."""

RESPONSE_SAMPLES = 400
"""Pixels the response is recovered from."""

MID_CODE = 128
"""The code whose meaning the recovered response borrows from the sRGB curve."""

ResponseName = Literal["recover", "srgb"]


@dataclass(frozen=True, eq=False)
class MergedExposures:
    """A merged bracket.

    Attributes
    ----------
    radiance : (H, W, C) float32
        Linear radiance, in the units of an exposure time of 1.
    times : tuple of float
        The exposure times used, in the order given.
    saturated : int
        Pixels clipped in every exposure (their radiance is a lower bound).
    dark : int
        Pixels below the noise level in every exposure.
    response : (256, C) float64 or None
        For 8-bit brackets, the linear value of every code per channel.
    """

    radiance: np.ndarray
    times: tuple[float, ...]
    saturated: int
    dark: int
    response: np.ndarray | None
    response_name: str | None = None

    def summary(self) -> str:
        """One line: exposures, the spread of times, saturated pixels."""
        times = sorted(self.times)
        stops = math.log2(times[-1] / times[0]) if len(times) > 1 else 0.0
        line = f"{len(times)} exposure{'s' if len(times) != 1 else ''} over {stops:.1f} stops"
        if self.response_name is not None:
            line += f", 8-bit through the {self.response_name} response"
        line += f"; {self.saturated} pixel{'s' if self.saturated != 1 else ''} clipped in every exposure"
        return line


def srgb_response() -> np.ndarray:
    """(256,) float64: the linear value of every 8-bit code under the sRGB curve."""
    code = np.arange(256) / 255.0
    return np.where(code <= 0.04045, code / 12.92, ((code + 0.055) / 1.055) ** 2.4)


def _hat(codes: np.ndarray) -> np.ndarray:
    """Debevec and Malik's triangle weight of 8-bit codes, zero at the clipped and noisy ends."""
    z = codes.astype(np.float64)
    w = np.minimum(z - CODE_NOISE, CODE_CLIP - z)
    return np.clip(w, 0.0, None)


def recover_response(images: Sequence[np.ndarray], times: Sequence[float], *,
                     samples: int = RESPONSE_SAMPLES, smoothness: float = SMOOTHNESS,
                     seed: int = 0) -> np.ndarray:
    """The camera's response, recovered from an 8-bit bracket (Debevec and Malik).

    Parameters
    ----------
    images : sequence of (H, W, C) uint8
        The bracket.
    times : sequence of float
        Exposure times in seconds.
    samples : int
        Pixels used (chosen at random among those that change across the bracket).
    smoothness : float
        Weight of the curve's second differences.

    Returns
    -------
    (256, C) float64
        Linear value of every code, per channel; 0 for code 0.
    """
    stack = np.stack([np.asarray(image) for image in images])  # (P, H, W, C)
    count, channels = stack.shape[0], stack.shape[-1]
    flat = stack.reshape(count, -1, channels)
    rng = np.random.default_rng(seed)
    log_t = np.log(np.asarray(times, dtype=np.float64))
    curves = np.zeros((256, channels))
    reference = srgb_response()
    for c in range(channels):
        codes = flat[:, :, c]
        spread = codes.max(axis=0).astype(int) - codes.min(axis=0)
        useful = np.flatnonzero(spread > 2 * CODE_NOISE)
        if useful.size < 8:
            raise PhotoError("the bracket's exposures barely differ; expected a bracket whose "
                             "pixels change with the exposure time to recover a response "
                             "(or use the sRGB curve)")
        chosen = rng.choice(useful, size=min(samples, useful.size), replace=False)
        z = codes[:, chosen]  # (P, N)
        n = z.shape[1]
        rows = count * n + 1 + 254
        a = np.zeros((rows, 256 + n))
        b = np.zeros(rows)
        w = np.sqrt(_hat(z) + 1e-3)
        k = np.arange(count * n)
        zi = z.reshape(-1).astype(int)
        pixel = np.tile(np.arange(n), count)
        a[k, zi] = w.reshape(-1)
        a[k, 256 + pixel] = -w.reshape(-1)
        b[k] = (w * log_t[:, None]).reshape(-1)
        a[count * n, MID_CODE] = 1.0
        b[count * n] = math.log(reference[MID_CODE])
        middle = np.arange(1, 255)
        weight = smoothness * np.sqrt(_hat(middle) + 1.0)
        row = count * n + 1 + np.arange(254)
        a[row, middle - 1] = weight
        a[row, middle] = -2.0 * weight
        a[row, middle + 1] = weight
        # the normal equations: (256 + N) unknowns, far fewer than the rows
        solution = np.linalg.solve(a.T @ a, a.T @ b)
        curve = np.exp(solution[:256])
        curve[0] = 0.0
        curves[:, c] = np.maximum.accumulate(curve)
    return curves


def _times(images: Sequence[np.ndarray], times: Sequence[float] | None) -> tuple[float, ...]:
    if times is None:
        raise PhotoError(f"a bracket of {len(images)} exposures needs their exposure times; "
                         "expected them in the files' EXIF or given")
    values = tuple(float(t) for t in times)
    if len(values) != len(images):
        raise PhotoError(f"expected one exposure time per image ({len(images)}); got {len(values)}")
    if not all(math.isfinite(t) and t > 0 for t in values):
        raise PhotoError(f"exposure times must be seconds > 0; got {list(values)}")
    return values


def merge_exposures(images: Sequence[np.ndarray], times: Sequence[float] | None = None, *,
                    response: ResponseName | np.ndarray = "recover", white: float = 1.0) -> MergedExposures:
    """Merge a bracket of exposures of one scene into linear radiance.

    Parameters
    ----------
    images : sequence of (H, W, C) arrays, all the same shape
        uint8 codes (display-encoded: JPEG, PNG), or linear values: float
        arrays or uint16 codes of a linear TIFF (scaled by 1/65535).
    times : sequence of float, optional
        Exposure times in seconds (needed for more than one image).
    response : {"recover", "srgb"} or (256, C) array
        For 8-bit images: recover the response from the bracket, use the sRGB
        curve, or use a given table (linear value per code and channel).
    white : float
        The clipping level of linear float inputs.

    Returns
    -------
    MergedExposures

    Raises
    ------
    PhotoError
        For images of different shapes or kinds, missing or bad times.
    """
    if len(images) == 0:
        raise PhotoError("expected at least one exposure; got none")
    arrays = [np.asarray(image) for image in images]
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1:
        raise PhotoError(f"the exposures differ in size ({', '.join(map(str, sorted(shapes)))}); "
                         "expected one size")
    kinds = {a.dtype.kind == "u" and a.dtype.itemsize == 1 for a in arrays}
    if len(kinds) != 1:
        raise PhotoError("expected a bracket of one kind: all 8-bit, or all linear")
    times_ = (1.0,) if len(arrays) == 1 and times is None else _times(arrays, times)
    stack = np.stack([a if a.ndim == 3 else a[..., None] for a in arrays])
    eight_bit = kinds == {True}
    curve: np.ndarray | None = None
    response_name: str | None = None
    if eight_bit:
        if isinstance(response, str):
            if response not in RESPONSES:
                raise PhotoError(f"unknown response {response!r}; expected one of {', '.join(RESPONSES)}")
            use_srgb = response == "srgb" or len(arrays) < 2
            response_name = "sRGB" if use_srgb else "recovered"
            channels = stack.shape[-1]
            curve = (np.repeat(srgb_response()[:, None], channels, axis=1) if use_srgb
                     else recover_response(list(stack), times_))
        else:
            curve = np.asarray(response, dtype=np.float64)
            response_name = "given"
            if curve.ndim == 1:
                curve = np.repeat(curve[:, None], stack.shape[-1], axis=1)
            if curve.shape != (256, stack.shape[-1]):
                raise PhotoError(f"a response table must have shape (256, {stack.shape[-1]}); "
                                 f"got {curve.shape}")
        clipped = stack.max(axis=-1) >= CODE_CLIP
        linear = curve[stack.astype(np.intp), np.arange(stack.shape[-1])]
        weight = _hat(stack)  # per channel: zero at the noisy and clipped ends
    else:
        scale = 65535.0 if stack.dtype == np.uint16 else 1.0
        linear = stack.astype(np.float64) / scale
        level = white if scale == 1.0 else 1.0
        clipped = linear.max(axis=-1) >= CLIP_LEVEL * level
        weight = (linear > NOISE_LEVEL * level).astype(np.float64)
    # a pixel clipped in any channel is left out of that exposure, so colours stay true
    t = np.asarray(times_, dtype=np.float64).reshape(-1, 1, 1, 1)
    weight = np.where(clipped[..., None], 0.0, weight * (t if eight_bit else t * t))
    total = weight.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        merged = (weight * linear / t).sum(axis=0) / total
    none = total <= 0
    all_clipped = clipped.all(axis=0)
    # no usable exposure: the longest unclipped one (noisy), else the shortest (a lower bound)
    order = np.argsort(np.asarray(times_))
    pick = np.full(all_clipped.shape, order[0])
    for index in order[1:]:
        pick = np.where(clipped[index], pick, index)
    fallback = np.take_along_axis(linear / t, pick[None, ..., None], axis=0)[0]
    merged = np.where(none, fallback, merged)
    dark = none.all(axis=-1) & ~clipped.any(axis=0)
    return MergedExposures(np.ascontiguousarray(merged, dtype=np.float32), times_,
                           int(all_clipped.sum()), int(dark.sum()), curve, response_name)
