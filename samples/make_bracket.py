"""Make samples/bracket/: a synthetic bracket of JPEG photographs of a mirror ball.

Ray traced by ``envmap.testing.photograph`` (a pinhole camera with a 40 degree field of
view along the longer side, a chrome ball of reflectance 0.8 off the image centre, a
cluttered backdrop, the photographer as a dark disk behind the camera, a sun that clips
in all but the shortest exposure), then exposed, given a little noise, sRGB-encoded and
written with each exposure time in its EXIF.  Run from the repository's root::

    python samples/make_bracket.py

Unwrap it with ``envmap ball samples/bracket/*.jpg -o probe.exr --fov 40``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envmap.io import write_image
from envmap.testing.photograph import Shot, expose, sky, take_photograph, with_photographer

OUT = Path(__file__).resolve().parent / "bracket"
"""Where the photographs go."""

SHOT = Shot(width=640, height=480, fov=40.0, centre=(350.0, 228.0), radius_px=200.0,
            reflectance=0.8)
"""The camera and the ball (the ball's true circle is SHOT.centre, SHOT.radius_px)."""

TIMES = (1.0, 1.0 / 8.0, 1.0 / 64.0, 1.0 / 512.0)
"""Exposure times in seconds, 3 stops apart; the sun clips in all but the last."""

NOISE = 0.002
"""Standard deviation of the noise added to linear values (white = 1)."""

QUALITY = 85

GRAIN = 0.04
"""Per-pixel texture of the backdrop (kept low: noise is what makes JPEG files large)."""
"""JPEG quality."""


def main() -> None:
    OUT.mkdir(exist_ok=True)
    photo = take_photograph(with_photographer(sky, 0.0), SHOT, supersample=3, grain=GRAIN)
    for index, time in enumerate(TIMES):
        codes = expose(photo, time, noise=NOISE, bits=8, seed=index)
        denominator = round(1.0 / time)
        path = OUT / f"ball_1-{denominator}s.jpg"
        # the writer sRGB-encodes float input; give it the linear values the codes decode to
        decoded = codes.astype(np.float64) / 255.0
        linear = np.where(decoded <= 0.04045, decoded / 12.92, ((decoded + 0.055) / 1.055) ** 2.4)
        write_image(path, linear.astype(np.float32), overwrite=True,
                    metadata={"ExposureTime": float(time), "CompressionQuality": QUALITY})
        print(f"{path.relative_to(OUT.parent.parent)}  1/{denominator} s  {path.stat().st_size // 1024} KB")


if __name__ == "__main__":
    main()
