"""``envmap warm-up``: compile every kernel the commands use into the on-disk cache.

The first conversion or render after installing compiles envmap's numba
kernels (seconds to a minute); later processes load them from the cache.
``envmap warm-up`` pays that once, for instance on a Dockerfile's ``RUN``
line, by running every kind of conversion and render the commands can ask
for on tiny maps (the kernels compiled depend on the path a call takes,
never on the size of the images).  ``--print-cache-dir`` prints where the
cache is (docs/startup.md).
"""

from __future__ import annotations

import contextlib
import logging
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import click

from . import options

__all__ = ["warm_up", "warm_up_steps", "cache_dirs", "Step", "PARTS"]

log = logging.getLogger("envmap_cli")

PARTS = ("convert", "render", "ibl")
"""What can be warmed: ``convert`` (also ``batch``, ``--mips`` and the conversions
``ball`` makes), ``render`` and ``ibl``."""

SOURCE_LAYOUTS = ("latlong", "hcross", "faces", "mirrorball", "angular")
"""Source layouts: one of each projection kind, and ``faces`` (a 4-d array)."""
TARGET_LAYOUTS = SOURCE_LAYOUTS
QUALITIES = ("fast", "balanced", "best")
SOURCE_WIDTH = 64
"""Width of the lat-long every source is made from (sizes below are the natural sizes)."""
TARGET_SIZES = {"latlong": (16, 256), "hcross": (4, 64), "faces": (4, 64),
                "mirrorball": (8, 128), "angular": (8, 128)}
"""A minifying and a magnifying size per target layout: they take different paths."""
OTHER_FILTERS = ("nearest", "bicubic")
OTHER_NAN_POLICIES = ("zero", "keep")
"""NaN policies besides the default (``error``)."""
RENDER_RESOLUTION = (24, 16)
RENDER_ENV_LAYOUTS = ("latlong", "hcross", "mirrorball", "angular")


@dataclass(frozen=True)
class Step:
    """One call that compiles (or loads) what it needs: a name for the progress bar."""

    name: str
    part: str
    run: Callable[[], Any]


class _Sources:
    """The small source maps, made once, on first use."""

    def __init__(self) -> None:
        self._maps: dict[str, Any] = {}

    def __getitem__(self, layout: str) -> Any:
        if layout not in self._maps:
            import numpy as np

            import envmap

            rows = np.linspace(0.05, 4.0, SOURCE_WIDTH // 2, dtype=np.float32)
            cols = np.linspace(0.5, 1.5, SOURCE_WIDTH, dtype=np.float32)
            image = np.stack([np.outer(rows, cols)] * 3, axis=-1).astype(np.float32)
            latlong = envmap.EnvironmentMap.from_array(image, "latlong")
            self._maps[layout] = (latlong if layout == "latlong"
                                  else envmap.convert(latlong, layout, quality="fast"))
        return self._maps[layout]


def _octahedron() -> tuple[Any, Any]:
    """(6, 3) vertices and (8, 3) outward-wound faces of a small closed mesh."""
    import numpy as np

    vertices = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                        dtype=np.float64)
    faces = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4],
                      [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]], dtype=np.int64)
    return vertices, faces


def _convert(sources: _Sources, source: str, target: str, **settings: Any) -> None:
    import envmap

    envmap.convert(sources[source], target, **settings)


def _render(mesh: Any, sources: _Sources, layout: str, **settings: Any) -> None:
    from envmap.render import render

    render(mesh, sources[layout], resolution=RENDER_RESOLUTION, **settings)


def _write_mips(sources: _Sources, scratch: Path) -> None:
    sources["hcross"].write(scratch / "mips.dds", mips=True, overwrite=True)


def _convert_steps(sources: _Sources, scratch: Path) -> Iterator[Step]:
    for source in SOURCE_LAYOUTS:
        for target in TARGET_LAYOUTS:
            for quality in QUALITIES:
                for size in TARGET_SIZES[target]:
                    yield Step(f"convert {source} -> {target} {size} ({quality})", "convert",
                               partial(_convert, sources, source, target, size=size,
                                       quality=quality))
    for source in ("latlong", "hcross", "mirrorball"):
        for name in OTHER_FILTERS:
            for size in TARGET_SIZES["hcross"]:
                yield Step(f"convert {source} -> hcross {size} ({name})", "convert",
                           partial(_convert, sources, source, "hcross", size=size, filter=name))
    for source in ("latlong", "hcross"):
        for quality in QUALITIES:
            yield Step(f"convert {source} -> latlong, rotated ({quality})", "convert",
                       partial(_convert, sources, source, "latlong", size=32, quality=quality,
                               rotate=(30.0, 10.0, 5.0)))
    for source, target in (("latlong", "hcross"), ("mirrorball", "latlong")):
        for quality in ("fast", "balanced"):
            for nan in OTHER_NAN_POLICIES:
                yield Step(f"convert {source} -> {target} (nan {nan}, {quality})", "convert",
                           partial(_convert, sources, source, target, quality=quality, nan=nan))
        yield Step(f"convert {source} -> {target} (supersample 3)", "convert",
                   partial(_convert, sources, source, target, supersample=3))
    yield Step("mip levels of a cube", "convert", partial(_write_mips, sources, scratch))
    # 16x minification splits source texels among the output's (projections, solid angles)
    for target, size in (("latlong", 4), ("hcross", 1), ("mirrorball", 2), ("angular", 4)):
        yield Step(f"convert latlong -> {target} {size}, 16x smaller", "convert",
                   partial(_convert, sources, "latlong", target, size=size))


def _ibl_steps(sources: _Sources) -> Iterator[Step]:
    import envmap.ibl as ibl

    for quality in QUALITIES:
        yield Step(f"ibl specular ({quality})", "ibl",
                   partial(ibl.specular, sources["latlong"], size=8, levels=3, quality=quality))
        yield Step(f"ibl irradiance ({quality})", "ibl",
                   partial(ibl.irradiance, sources["latlong"], size=4, quality=quality))
    yield Step("ibl spherical harmonics", "ibl",
               partial(ibl.sh_coefficients, sources["latlong"], order=2))
    yield Step("ibl DFG table", "ibl", partial(ibl.dfg_table, size=4, samples=64))


def _render_steps(sources: _Sources) -> Iterator[Step]:
    from envmap.render import Mesh

    mesh = Mesh.from_arrays(*_octahedron(), source="warm-up mesh")
    for layout in RENDER_ENV_LAYOUTS:
        for mode in ("reflect", "spheremap"):
            for supersample in (1, 2):
                yield Step(f"render under a {layout} ({mode}, supersample {supersample})",
                           "render", partial(_render, mesh, sources, layout, mode=mode,
                                             supersample=supersample))
    for name in OTHER_FILTERS:
        yield Step(f"render under a latlong ({name})", "render",
                   partial(_render, mesh, sources, "latlong", filter=name))
    yield Step("render, transparent background, orthographic", "render",
               partial(_render, mesh, sources, "latlong", background="transparent", ortho=1.5,
                       fresnel=0.04))
    yield Step("look-development scene: metal on a shadow and mirror ground", "render",
               partial(_lookdev, sources))


def _lookdev(sources: _Sources) -> None:
    from envmap.lookdev import Ground, Material, Scene, SceneObject, render_scene

    vertices, faces = _octahedron()
    scene = Scene(sources["latlong"],
                  (SceneObject((vertices, faces), Material.parse("metal", roughness=0.5)),),
                  ground=Ground("shadow+mirror"), light=(0.3, 1.0, 0.2))
    render_scene(scene, resolution=RENDER_RESOLUTION, supersample=2)


def warm_up_steps(parts: tuple[str, ...], scratch: Path) -> list[Step]:
    """The calls :func:`warm_up` makes, in order.

    Parameters
    ----------
    parts : tuple of str
        Some of :data:`PARTS`.
    scratch : Path
        A directory for the files a step writes.
    """
    sources = _Sources()
    steps: list[Step] = []
    if "convert" in parts:
        steps += list(_convert_steps(sources, scratch))
    if "render" in parts:
        steps += list(_render_steps(sources))
    if "ibl" in parts:
        steps += list(_ibl_steps(sources))
    return steps


def warm_up(parts: tuple[str, ...] = PARTS,
            progress: Callable[[int, int, str], None] | None = None) -> int:
    """Run every step of :func:`warm_up_steps`; returns how many ran.

    Parameters
    ----------
    parts : tuple of str
        Some of :data:`PARTS`.
    progress : callable, optional
        ``progress(done, total, name)`` after each step.
    """
    with _scratch() as scratch:
        steps = warm_up_steps(parts, scratch)
        _run(steps, progress)
    return len(steps)


@contextlib.contextmanager
def _scratch() -> Iterator[Path]:
    """A temporary directory for the files the steps write, removed afterwards."""
    scratch = Path(tempfile.mkdtemp(prefix="envmap-warm-up-"))
    try:
        yield scratch
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _run(steps: list[Step], progress: Callable[[int, int, str], None] | None) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # the tiny maps are not what the user sees
        for done, step in enumerate(steps, 1):
            step.run()
            if progress is not None:
                progress(done, len(steps), step.name)


def cache_dirs(parts: tuple[str, ...] = PARTS) -> list[Path]:
    """The directories numba caches the kernels of ``parts`` in (asked of numba)."""
    from envmap.kernels.jit import cache_path
    from envmap.kernels.resample import resample

    kernels: list[Any] = [resample]
    if "render" in parts:
        from envmap.render.renderer import render_kernel

        kernels.append(render_kernel())
    places = [cache_path(kernel) for kernel in kernels]
    return list(dict.fromkeys(place for place in places if place is not None))


@click.command("warm-up", short_help="Compile the kernels into the cache (for a container image).")
@options.verbosity_options
@click.option("--only", "parts", type=click.Choice(PARTS), multiple=True,
              help="Compile only what these commands use (repeatable); default: all. "
                   "convert also covers batch and --mips.")
@click.option("--print-cache-dir", "print_cache_dir", is_flag=True, default=False,
              help="Print the directories the compiled kernels are cached in, one a line, "
                   "and exit.")
@click.pass_context
def warm_up_command(ctx, parts, print_cache_dir):
    """Compile every kernel the commands use into numba's on-disk cache, so that
    the first conversion or render of a fresh container (or after installing)
    loads them instead of compiling.

    The cache lives in NUMBA_CACHE_DIR when it is set, else beside envmap's
    sources, else in $XDG_CACHE_HOME/envmap/numba (see docs/startup.md).  Run
    it as the user that will run envmap, or make the cache directory writable
    for that user: numba does not use a cache directory it cannot write to.

    \b
    Examples:
      envmap warm-up
      envmap warm-up --only convert
      envmap warm-up --print-cache-dir
    In a Dockerfile:
      ENV NUMBA_CACHE_DIR=/opt/envmap-cache
      RUN envmap warm-up
    """
    parts = tuple(parts) or PARTS
    if print_cache_dir:
        for place in cache_dirs(parts):
            click.echo(str(place))
        return
    verbosity = (ctx.obj or {}).get("verbosity", 0)
    start = time.perf_counter()
    with _scratch() as scratch:
        steps = warm_up_steps(parts, scratch)
        with click.progressbar(length=len(steps), label="compiling kernels", file=sys.stderr,
                               show_pos=True, hidden=verbosity < 0,
                               item_show_func=lambda name: name) as bar:
            _run(steps, lambda done, total, name: bar.update(done - bar.pos, name))
    log.info("%d calls compiled or loaded their kernels in %.1f s; cached in %s", len(steps),
             time.perf_counter() - start, ", ".join(str(p) for p in cache_dirs(parts)))
