"""Regenerate every sample environment map in ``samples/``.

Run ``python samples/make_samples.py`` from anywhere; the files are written
next to this script (or to ``--output-dir``). Every sample comes from an
analytic scene of :mod:`envmap.data.scenes`, so its exact content is known, and
each file records its own description in its ``ImageDescription`` attribute.

Samples
-------
``sky_latlong.exr``
    :func:`envmap.data.scenes.sky_scene` as a 1024 x 512 lat-long, RGB half float,
    zip compression, with OpenEXR's ``envmap = latlong`` attribute. Each texel
    is the mean of the scene over a 4 x 4 stratified grid of points inside
    it (sub-texel centres), which antialiases the small suns. Evaluated
    directly at the directions of those points, not converted from another
    layout.
``sky_mirrorball.exr``
    The same scene seen in a perfect mirror sphere: the independent ray trace
    :func:`envmap.testing.raytrace.render_mirror_sphere` at 512 x 512 with 4 x 4 rays
    per pixel. RGBA half float; alpha is the fraction of rays that hit the
    sphere and colour is premultiplied by it, so pixels outside the disk are
    0.
``sky_hcross.png``
    ``sky_latlong.exr`` read back with :func:`envmap.read` and converted with
    :func:`envmap.convert` to a horizontal cross with 256-pixel faces
    (bilinear, 2 x 2 supersampling), then tone-mapped for display: exposure
    :data:`HCROSS_EXPOSURE` and Reinhard ``x / (1 + x)`` per channel. Written
    as 8-bit sRGB; the six empty cells are black.
``orientation_latlong.png``
    :func:`envmap.data.scenes.orientation_pattern` as a 1024 x 512 lat-long,
    evaluated directly at a 2 x 2 stratified grid of points per texel and
    averaged. The pattern's values are taken as linear and written as 8-bit
    sRGB, so :func:`envmap.read` gives the pattern back.

Every file must stay under :data:`MAX_SAMPLE_BYTES`; the script checks it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import envmap
from envmap.data.scenes import orientation_pattern, sky_scene
from envmap.testing.raytrace import render_mirror_sphere

SAMPLES_DIR = Path(__file__).resolve().parent
"""Default output folder: the folder holding this script."""

MAX_SAMPLE_BYTES = 2 * 1024 * 1024
"""Upper limit on the size of each sample file (2 MiB)."""

LATLONG_WIDTH = 1024
"""Width of the lat-long samples (height is half of it)."""

SKY_LATLONG_SUPERSAMPLE = 4
"""Points per texel along each axis for ``sky_latlong.exr``."""

MIRRORBALL_SIZE = 512
"""Edge of ``sky_mirrorball.exr``, in pixels."""

MIRRORBALL_SUPERSAMPLE = 4
"""Rays per pixel along each axis for ``sky_mirrorball.exr``."""

HCROSS_FACE_SIZE = 256
"""Face edge of ``sky_hcross.png``, in pixels (the cross is 4 x 3 faces)."""

HCROSS_SUPERSAMPLE = 2
"""Samples per output texel along each axis when converting to the cross."""

HCROSS_EXPOSURE = 1.0
"""Factor applied to radiance before the Reinhard curve for ``sky_hcross.png``."""

ORIENTATION_SUPERSAMPLE = 2
"""Points per texel along each axis for ``orientation_latlong.png``."""

GENERATOR = "envmap samples/make_samples.py"
"""Value of the ``Software`` attribute of every sample."""

Scene = Callable[[NDArray[np.float64]], NDArray[np.float32]]


@dataclass(frozen=True)
class Sample:
    """One generated file and the sentence that describes it."""

    path: Path
    description: str


def latlong_texel_means(scene: Scene, width: int, supersample: int) -> NDArray[np.float32]:
    """Mean of `scene` over a k x k stratified grid of points in every lat-long texel.

    Parameters
    ----------
    scene : callable
        Radiance (N, 3) of unit directions (N, 3).
    width : int
        Lat-long width W; the height is W / 2.
    supersample : int
        k: texel (i, j) is sampled at ``u = (i + (a + 0.5) / k) / W``,
        ``v = (j + (b + 0.5) / k) / H`` for a, b in 0 .. k - 1.

    Returns
    -------
    (W / 2, W, 3) float32 ndarray
        Mean radiance per texel.
    """
    projection = envmap.get_projection("latlong")
    height, width = projection.image_shape(width)
    total = np.zeros((height, width, 3), dtype=np.float64)
    columns = np.arange(width, dtype=np.float64)
    rows = np.arange(height, dtype=np.float64)
    for sub_row in range(supersample):
        for sub_col in range(supersample):
            u = (columns + (sub_col + 0.5) / supersample) / width                 # (W,)
            v = (rows + (sub_row + 0.5) / supersample) / height                   # (H,)
            uv = np.stack(np.broadcast_arrays(u[None, :], v[:, None]), axis=-1)   # (H, W, 2)
            dirs, _ = projection.to_direction(uv, (height, width))  # all valid in a lat-long
            total += scene(dirs)
    return (total / supersample**2).astype(np.float32)


def reinhard(radiance: NDArray[np.float32], exposure: float) -> NDArray[np.float32]:
    """Display values in [0, 1): ``x / (1 + x)`` of ``exposure * radiance``, per channel."""
    exposed = np.maximum(radiance, 0.0) * np.float32(exposure)
    return (exposed / (1.0 + exposed)).astype(np.float32)


def write_sky_latlong(folder: Path) -> Sample:
    """Write ``sky_latlong.exr``; return its path and description."""
    description = (
        f"envmap.data.scenes.sky_scene as a {LATLONG_WIDTH}x{LATLONG_WIDTH // 2} lat-long (centre +Z, "
        f"u=0.25 is +X, top row +Y); each texel the mean of {SKY_LATLONG_SUPERSAMPLE}x"
        f"{SKY_LATLONG_SUPERSAMPLE} stratified points; linear RGB, half float"
    )
    pixels = latlong_texel_means(sky_scene, LATLONG_WIDTH, SKY_LATLONG_SUPERSAMPLE)
    path = folder / "sky_latlong.exr"
    env = envmap.EnvironmentMap.from_array(pixels, "latlong", metadata=_metadata(description))
    env.write(path, overwrite=True, dtype="half", compression="zip")
    return Sample(path, description)


def write_sky_mirrorball(folder: Path) -> Sample:
    """Write ``sky_mirrorball.exr``; return its path and description."""
    description = (
        f"envmap.data.scenes.sky_scene in a perfect mirror sphere, ray-traced by "
        f"envmap.testing.raytrace.render_mirror_sphere ({MIRRORBALL_SIZE}x{MIRRORBALL_SIZE}, "
        f"{MIRRORBALL_SUPERSAMPLE}x{MIRRORBALL_SUPERSAMPLE} rays per pixel; orthographic camera "
        f"on +Z looking at -Z, image right +X, up +Y); RGBA half float, alpha = ray coverage, "
        f"colour premultiplied, 0 outside the disk"
    )
    traced = render_mirror_sphere(sky_scene, MIRRORBALL_SIZE, supersample=MIRRORBALL_SUPERSAMPLE)
    rgba = np.concatenate([traced.image, traced.coverage[..., None]], axis=-1)
    path = folder / "sky_mirrorball.exr"
    env = envmap.EnvironmentMap.from_array(
        rgba, "mirrorball", channel_names=("R", "G", "B", "A"), alpha_channel=3,
        metadata=_metadata(description),
    )
    env.write(path, overwrite=True, dtype="half", compression="zip")
    return Sample(path, description)


def write_sky_hcross(folder: Path, latlong_path: Path) -> Sample:
    """Write ``sky_hcross.png`` from the lat-long sample; return its path and description."""
    description = (
        f"{latlong_path.name} converted by envmap.convert to a horizontal cross "
        f"(faces {HCROSS_FACE_SIZE} px, bilinear, {HCROSS_SUPERSAMPLE}x{HCROSS_SUPERSAMPLE} "
        f"supersampling; middle row left, front (+Z), right, back), tone-mapped with exposure "
        f"{HCROSS_EXPOSURE:g} and Reinhard x/(1+x); 8-bit sRGB, empty cells black"
    )
    latlong = envmap.read(latlong_path)
    cross = envmap.convert(
        latlong, "hcross", size=HCROSS_FACE_SIZE, filter="bilinear", supersample=HCROSS_SUPERSAMPLE
    )
    display = reinhard(cross.pixels, HCROSS_EXPOSURE)
    path = folder / "sky_hcross.png"
    env = envmap.EnvironmentMap.from_array(display, "hcross", metadata=_metadata(description))
    env.write(path, overwrite=True, dtype="uint8")
    return Sample(path, description)


def write_orientation_latlong(folder: Path) -> Sample:
    """Write ``orientation_latlong.png``; return its path and description."""
    description = (
        f"envmap.data.scenes.orientation_pattern as a {LATLONG_WIDTH}x{LATLONG_WIDTH // 2} lat-long "
        f"(direction colours, 15-degree graticule, axis labels +X..-Z), each texel the mean of "
        f"{ORIENTATION_SUPERSAMPLE}x{ORIENTATION_SUPERSAMPLE} stratified points; values linear, "
        f"stored 8-bit sRGB"
    )
    pixels = latlong_texel_means(orientation_pattern, LATLONG_WIDTH, ORIENTATION_SUPERSAMPLE)
    path = folder / "orientation_latlong.png"
    env = envmap.EnvironmentMap.from_array(pixels, "latlong", metadata=_metadata(description))
    env.write(path, overwrite=True, dtype="uint8")
    return Sample(path, description)


def _metadata(description: str) -> dict[str, str]:
    """Attributes stored in every sample: what it is and what made it."""
    return {"ImageDescription": description, "Software": GENERATOR}


def check_size(sample: Sample) -> int:
    """Return the sample's size in bytes; raise if it exceeds :data:`MAX_SAMPLE_BYTES`."""
    size = sample.path.stat().st_size
    if size > MAX_SAMPLE_BYTES:
        raise RuntimeError(
            f"{sample.path}: {size} bytes is over the {MAX_SAMPLE_BYTES}-byte limit for samples"
        )
    return size


def make_samples(folder: Path) -> list[Sample]:
    """Write every sample into `folder` and check their sizes; return them in order."""
    folder.mkdir(parents=True, exist_ok=True)
    sky_latlong = write_sky_latlong(folder)
    samples = [
        sky_latlong,
        write_sky_mirrorball(folder),
        write_sky_hcross(folder, sky_latlong.path),
        write_orientation_latlong(folder),
    ]
    for sample in samples:
        check_size(sample)
    return samples


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point: regenerate the samples and list them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--output-dir", type=Path, default=SAMPLES_DIR,
        help=f"folder to write the samples to (default: {SAMPLES_DIR})",
    )
    arguments = parser.parse_args(argv)
    for sample in make_samples(arguments.output_dir):
        kib = sample.path.stat().st_size / 1024
        print(f"{sample.path.name:28s} {kib:8.1f} KiB  {sample.description}")


if __name__ == "__main__":
    main()
