"""``envmap render``: preview a mesh as a mirror under an environment map."""

from __future__ import annotations

import gc
import logging
import math
import signal
import sys
import time
import warnings
from pathlib import Path

import click

from envmap.conventions import FILTER_CODES
from envmap.errors import ArgumentError
from envmap.render.options import (
    BACKFACE_MODES,
    DEFAULT_RESOLUTION,
    MAX_SUPERSAMPLE,
    MODES,
    parse_resolution,
)

from . import options

__all__ = ["render"]

log = logging.getLogger("envmap_cli")

MESH_TYPES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
"""Mesh extensions (kept here so ``--help`` does not import the renderer's modules with numpy
arrays and trimesh behind them)."""



# --- callbacks ----------------------------------------------------------------------


def _floats(value: str, count: tuple[int, ...], what: str) -> tuple[float, ...]:
    parts = [part.strip() for part in value.split(",")]
    try:
        numbers = tuple(float(part) for part in parts)
    except ValueError:
        numbers = ()
    if len(numbers) not in count or not all(math.isfinite(n) for n in numbers):
        raise click.BadParameter(f"expected {what}; got {value!r}")
    return numbers


def _vector(ctx, param, value):
    """Callback: ``X,Y,Z`` -> three floats."""
    if value is None:
        return None
    return _floats(value, (3,), "three finite numbers X,Y,Z (e.g. 0,1,4)")


def _colour(ctx, param, value):
    """Callback: ``R,G,B`` (or one number for grey) -> three floats."""
    if value is None:
        return None
    numbers = _floats(value, (1, 3), "a linear colour R,G,B (e.g. 1,0.8,0.6)")
    return numbers * 3 if len(numbers) == 1 else numbers


def _orbit(ctx, param, value):
    """Callback: ``AZIMUTH,ELEVATION[,DISTANCE]`` -> two or three floats."""
    if value is None:
        return None
    numbers = _floats(value, (2, 3), "AZIMUTH,ELEVATION[,DISTANCE] in degrees (and world "
                                     "units), e.g. 30,20 or 30,20,5")
    if len(numbers) == 3 and numbers[2] <= 0:
        raise click.BadParameter(f"the orbit distance must be positive; got {numbers[2]:g}")
    return numbers


def _deprecated(old: str, new: str) -> None:
    """One line on stderr: ``envmap: warning: OLD is deprecated ...; use NEW``."""
    click.echo(f"{options.PROG}: warning: {old} is deprecated and will be removed in the next "
               f"release; use {new}", err=True)


def _resolution(ctx, param, value):
    """Callback: ``WxH`` (or one number for a square) -> (width, height)."""
    if value is None:
        return None
    try:
        return parse_resolution(value)
    except ArgumentError as error:
        raise click.BadParameter(str(error)) from None


def _spp(ctx, param, value):
    """Callback of the deprecated ``--spp N``: a perfect square k^2 -> k."""
    if value is None:
        return None
    root = math.isqrt(value) if value >= 1 else 0
    if value < 1 or root * root != value:
        lower = max(1, root) ** 2
        raise click.BadParameter(
            f"samples per pixel must be a perfect square k^2 (a k x k grid), such as {lower} "
            f"or {(root + 1) ** 2}; got {value}")
    if root > MAX_SUPERSAMPLE:
        raise click.BadParameter(f"must be at most {MAX_SUPERSAMPLE ** 2} (--supersample "
                                 f"{MAX_SUPERSAMPLE}); got {value}")
    return root


def _background(ctx, param, value):
    """Callback: ``env``, ``transparent`` or ``R,G,B``."""
    if value in ("env", "transparent"):
        return value
    try:
        return _colour(ctx, param, value)
    except click.BadParameter:
        raise click.BadParameter(
            f"expected env, transparent or a linear colour R,G,B; got {value!r}") from None


def _fresnel(ctx, param, value):
    if value is not None and not 0.0 <= value <= 1.0:
        raise click.BadParameter(f"F0 must be between 0 and 1 (e.g. 0.04 glass, 0.9 "
                                 f"silver); got {value:g}")
    return value


# --- checks before any work -----------------------------------------------------------


def _check_camera_options(ctx, eye, target, up, orbit, fov, ortho) -> None:
    if orbit is not None and (eye is not None or up is not None):
        given = " and ".join(f for f, v in (("--eye", eye), ("--up", up)) if v is not None)
        raise click.UsageError(f"--orbit places the camera, so it cannot be combined with "
                               f"{given}; use --eye/--target/--up or --orbit", ctx=ctx)
    if eye is not None and target is None:
        raise click.UsageError("--eye needs --target (the point the camera looks at)", ctx=ctx)
    if up is not None and eye is None:
        raise click.UsageError("--up is used only with --eye and --target", ctx=ctx)
    if target is not None and eye is None and orbit is None:
        raise click.UsageError("--target alone does not place the camera; add --eye, or "
                               "--orbit to orbit the target", ctx=ctx)
    if fov is not None and ortho is not None:
        raise click.UsageError("--fov (perspective) and --ortho (orthographic) exclude each "
                               "other; give one", ctx=ctx)


def _check_mesh_path(mesh_path: str) -> None:
    path = Path(mesh_path)
    if not path.exists():
        raise options.CliError(f"{mesh_path}: no such mesh file")
    if path.suffix.lower() not in MESH_TYPES:
        found = f"extension {path.suffix!r}" if path.suffix else "no extension"
        raise options.CliError(f"{mesh_path}: unsupported mesh type ({found}); expected one of "
                               f"{', '.join(MESH_TYPES)}")


def _output_targets(out_path: str, turntable: int | None, background: str) -> list[Path]:
    """The files the command will write, checked for format and alpha support."""
    from envmap.render.output import animation_path, check_output, frame_paths

    if turntable is None:
        from envmap.render.output import FRAME_TOKEN

        if FRAME_TOKEN in out_path:
            raise options.CliError(f"{out_path}: a {FRAME_TOKEN} token is for --turntable "
                                   "output; give a plain file name or add --turntable FRAMES")
        targets = [Path(out_path)]
    else:
        targets = frame_paths(out_path, turntable)
    check_output(targets[0], transparent=background == "transparent")
    if turntable is not None:
        targets.append(animation_path(out_path))
    return targets


# --- the command -----------------------------------------------------------------------


MATERIAL_NAMES = ("mirror", "metal", "plastic", "diffuse")
"""``--material`` choices (kept here so ``--help`` does not import the look-development modules)."""

GROUND_NAMES = ("none", "shadow", "mirror", "shadow+mirror")
"""``--ground`` choices."""

WRAP_NAMES = ("repeat", "clamp", "mirror")
"""``--wrap`` choices."""

TEXTURE_SLOT_NAMES = ("base", "roughness", "normal")
"""``--texture SLOT=PATH`` slots."""


def _textures(ctx, param, value):
    """Callback: ``SLOT=PATH`` items -> {slot: path}."""
    out = {}
    for item in value or ():
        slot, sep, path = item.partition("=")
        slot = slot.strip()
        if not sep or not path.strip():
            raise click.BadParameter(f"expected SLOT=PATH (e.g. base=wood.png); got {item!r}")
        if slot not in TEXTURE_SLOT_NAMES:
            raise click.BadParameter(f"unknown slot {slot!r}; expected one of "
                                     f"{', '.join(TEXTURE_SLOT_NAMES)}")
        out[slot] = path.strip()
    return out


def _unit_interval(ctx, param, value):
    if value is not None and not 0.0 <= value <= 1.0:
        raise click.BadParameter(f"must be between 0 and 1; got {value:g}")
    return value


@click.command(short_help="Preview a mesh or a scene under an environment map.")
@options.verbosity_options
@click.argument("mesh_path", metavar="MESH", required=False)
@click.argument("env_path", metavar="ENV", required=False)
@click.option("--scene", "scene_path", default=None, metavar="SCENE.toml",
              help="Render a scene file (meshes, materials, billboards, ground, camera) "
                   "instead of MESH and ENV.")
@click.option("-o", "--output", "out_path", required=True, metavar="OUT",
              help="Output image. .exr gets linear values; .png/.jpg a tone-mapped sRGB "
                   "preview. With --turntable, a name with a {frame} token (or ###).")
@options.from_opt
@options.from_preset_opt
@click.option("--resolution", default=None, metavar="WxH", callback=_resolution,
              help="Image size in pixels.  [default: 512x512]")
@click.option("--size", "old_size", default=None, metavar="WxH", callback=_resolution,
              help="Deprecated name of --resolution.")
@click.option("--eye", callback=_vector, metavar="X,Y,Z", help="Camera position.")
@click.option("--target", callback=_vector, metavar="X,Y,Z",
              help="Point the camera looks at (with --eye), or orbits (with --orbit).")
@click.option("--up", callback=_vector, metavar="X,Y,Z",
              help="Up direction with --eye (default 0,1,0); image right is forward x up.")
@click.option("--orbit", callback=_orbit, metavar="AZ,EL[,DIST]",
              help="Orbit the target (default: the mesh's centre): azimuth from +Z towards "
                   "+X and elevation, in degrees; distance in world units (default: frame "
                   "the mesh). Without any camera option: 30,20, framed.")
@click.option("--fov", type=click.FloatRange(min=0, max=180, min_open=True, max_open=True),
              default=None, metavar="DEG", help="Vertical field of view (default 40).")
@click.option("--ortho", type=click.FloatRange(min=0, min_open=True), default=None,
              metavar="HALF_HEIGHT",
              help="Orthographic camera showing HALF_HEIGHT world units above the centre.")
@click.option("--supersample", type=click.IntRange(min=1, max=MAX_SUPERSAMPLE), default=None,
              metavar="K", help="Average KxK samples per pixel on a regular grid, box-filtered."
                                "  [default: 1]")
@click.option("--spp", type=int, default=None, callback=_spp, metavar="N",
              help="Deprecated: samples per pixel, a perfect square k^2; use --supersample K.")
@click.option("--mode", type=click.Choice(MODES), default="reflect",
              show_default=True,
              help="reflect: per-pixel reflection vector in the map's own layout; "
                   "spheremap: per-vertex (1+n)/2 coordinates in a mirror ball.")
@click.option("--background", default="env", show_default=True, callback=_background,
              metavar="env|transparent|R,G,B", help="What the mesh stands in front of.")
@click.option("--material", type=click.Choice(MATERIAL_NAMES), default="mirror",
              show_default=True,
              help="mirror; metal and plastic (GGX, image-based); diffuse (irradiance).")
@click.option("--base-colour", "base_colour", callback=_colour, default=None, metavar="R,G,B",
              help="Linear base colour: the mirror's tint, a metal's F0 colour, the albedo "
                   "of plastic and diffuse.")
@click.option("--tint", callback=_colour, default=None, metavar="R,G,B",
              help="Deprecated name of --base-colour.")
@click.option("--roughness", type=float, default=None, callback=_unit_interval, metavar="R",
              help="Perceptual roughness of metal and plastic (0..1).  [default: metal 0.3, "
                   "plastic 0.5]")
@click.option("--metalness", type=float, default=None, callback=_unit_interval, metavar="M",
              help="Metalness of metal and plastic (0..1).")
@click.option("--fresnel", type=float, default=None, callback=_fresnel, metavar="F0",
              help="Schlick Fresnel with reflectance F0 at normal incidence (a dielectric's "
                   "F0 for plastic; default 0.04).")
@click.option("--texture", "textures", multiple=True, callback=_textures, metavar="SLOT=PATH",
              help="A texture for the mesh: base (sRGB colour), roughness or normal; "
                   "repeatable.")
@click.option("--texture-matrix", "texture_matrix", default=None, metavar="MATRIX",
              help="4x4 texture matrix, 16 numbers row by row, or scale=SX,SY;offset=OX,OY;"
                   "rotate=DEG.")
@click.option("--wrap", type=click.Choice(WRAP_NAMES), default=None,
              help="How textures repeat outside 0..1.  [default: repeat]")
@click.option("--ground", "ground_mode", type=click.Choice(GROUND_NAMES), default=None,
              help="A ground plane under the mesh that catches its shadow, mirrors it, or "
                   "both.  [default: none]")
@click.option("--ground-height", type=float, default=None, metavar="Y",
              help="Height of the ground (default: the lowest point of the meshes and "
                   "billboards).")
@click.option("--ground-colour", callback=_colour, default=None, metavar="R,G,B",
              help="Linear albedo of the ground.  [default: 0.5]")
@click.option("--ground-texture", default=None, metavar="PATH",
              help="Colour texture of the ground, one repeat per world unit.")
@click.option("--ground-reflectance", type=float, default=None, callback=_unit_interval,
              metavar="R", help="How much of the mirror image the ground shows.  [default: 0.5]")
@click.option("--light", callback=_vector, default=None, metavar="X,Y,Z",
              help="Direction towards the light that casts the ground's shadow (default: the "
                   "map's dominant light, see envmap info --lights).")
@click.option("--exposure", type=float, default=0.0, show_default=True, metavar="EV",
              help="Exposure of .png/.jpg previews, in stops.")
@click.option("--backfaces", type=click.Choice(BACKFACE_MODES), default="shade",
              show_default=True,
              help="Triangles seen from behind: the inside of the mirror, or skipped.")
@click.option("--filter", "filter_name", type=click.Choice(tuple(FILTER_CODES)),
              default="bilinear", show_default=True, help="Environment filter.")
@click.option("--turntable", type=click.IntRange(min=1), default=None, metavar="FRAMES",
              help="Render FRAMES views turning about +Y, and an animated GIF.")
@options.overwrite_opt
@click.pass_context
def render(ctx, mesh_path, env_path, scene_path, out_path, from_layout, from_preset, resolution,
           old_size, eye, target, up, orbit, fov, ortho, supersample, spp, mode, background,
           material, base_colour, tint, roughness, metalness, fresnel, textures, texture_matrix,
           wrap, ground_mode, ground_height, ground_colour, ground_texture, ground_reflectance,
           light, exposure, backfaces, filter_name, turntable, overwrite):
    """Render MESH (OBJ, PLY, STL, OFF, glTF/GLB) under the environment map ENV
    and write the image OUT; or render a whole scene with --scene.

    The environment can be in any layout (read from the file or its aspect
    ratio; square images need --from mirrorball or --from angular).  Without
    a camera option, the camera frames the mesh.  Environment mapping shows
    no self-reflections: rays that would hit the mesh again see the map.

    A mirror without ground or textures takes the fast mirror renderer;
    other materials, textures, a ground or a scene take the look-development
    renderer (docs/lookdev.md).

    \b
    Examples:
      envmap render samples/torus_knot.ply samples/sky_latlong.exr -o preview.png
      envmap render bunny.obj probe.exr --from mirrorball -o bunny.exr --supersample 4
      envmap render knot.glb sky.exr -o turn_{frame}.png --turntable 36 --orbit 0,15
      envmap render samples/torus_knot.ply samples/sky_latlong.exr -o metal.png \\
          --material metal --roughness 0.3 --ground shadow+mirror --supersample 2
      envmap render --scene samples/scene.toml -o preview.png
    """
    if spp is not None:
        if supersample is not None:
            raise click.UsageError("give --supersample K or the deprecated --spp N (N = K^2), "
                                   "not both", ctx=ctx)
        _deprecated("--spp N", f"--supersample {spp} (K x K samples per pixel, N = K^2)")
        supersample = spp
    if old_size is not None:
        if resolution is not None:
            raise click.UsageError("give --resolution WxH or the deprecated --size WxH, not both",
                                   ctx=ctx)
        _deprecated("--size", f"--resolution {old_size[0]}x{old_size[1]}")
        resolution = old_size
    if tint is not None:
        if base_colour is not None:
            raise click.UsageError("give --base-colour or the deprecated --tint, not both",
                                   ctx=ctx)
        _deprecated("--tint", "--base-colour")
        base_colour = tint
    lookdev = dict(material=material, base_colour=base_colour, roughness=roughness,
                   metalness=metalness, fresnel=fresnel, textures=textures,
                   texture_matrix=texture_matrix, wrap=wrap, ground_mode=ground_mode,
                   ground_height=ground_height, ground_colour=ground_colour,
                   ground_texture=ground_texture, ground_reflectance=ground_reflectance,
                   light=light)
    wants_lookdev = (scene_path is not None or material != "mirror" or bool(textures)
                     or (ground_mode not in (None, "none")) or texture_matrix is not None
                     or wrap is not None)
    try:
        if wants_lookdev:
            _check_lookdev_options(ctx, mode, backfaces, filter_name, ctx.params)
            _render_lookdev(ctx, mesh_path, env_path, scene_path, out_path, from_layout,
                            from_preset, resolution, eye, target, up, orbit, fov, ortho,
                            supersample, background, exposure, turntable, overwrite, lookdev)
            return
        if mesh_path is None or env_path is None:
            raise click.UsageError("give MESH and ENV, or --scene SCENE.toml", ctx=ctx)
        if roughness is not None or metalness is not None:
            raise click.UsageError("--roughness and --metalness are for --material metal or "
                                   "plastic; a mirror has neither", ctx=ctx)
        resolution = DEFAULT_RESOLUTION if resolution is None else resolution
        supersample = 1 if supersample is None else supersample
        _render(ctx, mesh_path, env_path, out_path, from_layout, from_preset, resolution, eye,
                target, up, orbit, fov, ortho, supersample, mode, background, base_colour,
                fresnel, exposure, backfaces, filter_name, turntable, overwrite)
    except KeyboardInterrupt as error:
        # Ctrl-C (or a SIGTERM the command group raises as an interrupt): one line and
        # 128 + the signal's number; on the way out the atomic writers have removed their
        # temporary files, so no output is left half written
        status = 128 + int(getattr(error, "signum", signal.SIGINT))
        name = signal.Signals(status - 128).name
        _release_quietly(error)
        click.echo(f"{options.PROG}: interrupted ({name})", err=True)
        ctx.exit(status)


def _check_lookdev_options(ctx, mode, backfaces, filter_name, params) -> None:
    """Refuse the mirror renderer's own options on the look-development path."""
    source = ctx.get_parameter_source
    for name, flag in (("mode", "--mode"), ("backfaces", "--backfaces"),
                       ("filter_name", "--filter")):
        if source(name) == click.core.ParameterSource.COMMANDLINE:
            raise click.UsageError(f"{flag} belongs to the mirror renderer; materials, "
                                   "textures, grounds and scenes are drawn by the "
                                   "look-development renderer, which has no such option",
                                   ctx=ctx)


def _lookdev_scene(ctx, mesh_path, env_path, scene_path, from_layout, from_preset, lookdev):
    """The Scene to draw: the scene file, with the command line's overrides, or MESH and ENV."""
    import envmap
    from envmap.lookdev import Ground, Material, Scene, SceneObject, load_scene, parse_texture_matrix

    ground_options = {key: value for key, value in (
        ("mode", lookdev["ground_mode"]), ("height", lookdev["ground_height"]),
        ("colour", lookdev["ground_colour"]), ("texture", lookdev["ground_texture"]),
        ("reflectance", lookdev["ground_reflectance"])) if value is not None}
    environment = env_path
    if env_path is not None and from_preset is not None:
        environment = envmap.read(env_path, layout=from_layout, preset=from_preset)
    if scene_path is not None:
        if mesh_path is not None:
            raise click.UsageError("with --scene, give no MESH or ENV argument (the scene file "
                                   "names its meshes and map)", ctx=ctx)
        material_options = [flag for flag, given in (
            ("--material", lookdev["material"] != "mirror"),
            ("--base-colour", lookdev["base_colour"] is not None),
            ("--roughness", lookdev["roughness"] is not None),
            ("--metalness", lookdev["metalness"] is not None),
            ("--fresnel", lookdev["fresnel"] is not None),
            ("--texture", bool(lookdev["textures"])),
            ("--texture-matrix", lookdev["texture_matrix"] is not None),
            ("--wrap", lookdev["wrap"] is not None)) if given]
        if material_options:
            raise click.UsageError(f"{', '.join(material_options)} describe(s) MESH; with "
                                   "--scene every mesh's material comes from the scene file",
                                   ctx=ctx)
        scene = load_scene(scene_path)
        overrides: dict = {}
        if ground_options:
            import dataclasses

            overrides["ground"] = dataclasses.replace(scene.ground, **ground_options)
        if lookdev["light"] is not None:
            overrides["light"] = lookdev["light"]
        if overrides:
            import dataclasses

            scene = dataclasses.replace(scene, **overrides)
        return scene
    if mesh_path is None or env_path is None:
        raise click.UsageError("give MESH and ENV, or --scene SCENE.toml", ctx=ctx)
    _check_mesh_path(mesh_path)
    material = Material.parse(
        lookdev["material"], base_colour=lookdev["base_colour"], roughness=lookdev["roughness"],
        metalness=lookdev["metalness"], f0=lookdev["fresnel"],
        textures={slot: path for slot, path in lookdev["textures"].items()} or None,
        texture_matrix=(None if lookdev["texture_matrix"] is None
                        else parse_texture_matrix(lookdev["texture_matrix"])),
        wrap=lookdev["wrap"])
    return Scene(environment, (SceneObject(mesh_path, material),), ground=Ground(**ground_options),
                 light=lookdev["light"], layout=from_layout, source=mesh_path)


def _render_lookdev(ctx, mesh_path, env_path, scene_path, out_path, from_layout, from_preset,
                    resolution, eye, target, up, orbit, fov, ortho, supersample, background,
                    exposure, turntable, overwrite, lookdev) -> None:
    """``envmap render`` through the look-development renderer."""
    _check_camera_options(ctx, eye, target, up, orbit, fov, ortho)
    source = ctx.get_parameter_source
    if source("background") != click.core.ParameterSource.COMMANDLINE:
        background = None                       # the scene's, else env
    if source("exposure") != click.core.ParameterSource.COMMANDLINE:
        exposure = None                         # the scene's, else 0
    scene = _lookdev_scene(ctx, mesh_path, env_path, scene_path, from_layout, from_preset, lookdev)
    shown_background = background or scene.camera.get("background", "env")
    targets = _output_targets(out_path, turntable, shown_background)
    options.check_output_targets(targets, overwrite)

    from envmap.lookdev.output import render_scene_file, render_scene_turntable

    view = dict(resolution=resolution, eye=eye, target=target, up=up, orbit=orbit, fov=fov,
                ortho=ortho, supersample=supersample, background=background)
    start = time.perf_counter()
    name = scene_path or mesh_path
    if turntable is None:
        result = render_scene_file(scene, out_path, exposure=exposure, overwrite=overwrite, **view)
        log.info("%s -> %s (%dx%d, supersample %d) in %.2f s", name, out_path,
                 result.camera.width, result.camera.height, result.supersample,
                 time.perf_counter() - start)
        return
    verbosity = (ctx.obj or {}).get("verbosity", 0)
    with click.progressbar(length=turntable, label="rendering", file=sys.stderr, show_pos=True,
                           show_eta=True, hidden=verbosity < 0) as bar:
        report = render_scene_turntable(scene, out_path, turntable, exposure=exposure,
                                        overwrite=overwrite,
                                        progress=lambda done, total: bar.update(done - bar.pos),
                                        **view)
    log.info("%s -> %d frames %s ... %s and %s in %.2f s (%.3f s per frame)", name, turntable,
             report["frames"][0], report["frames"][-1], report["gif"],
             time.perf_counter() - start, report["seconds_per_frame"])


def _release_quietly(error: BaseException) -> None:
    """Free what the interrupted frames held, without their ResourceWarnings.

    A Ctrl-C in the middle of an import leaves the module file it was
    reading open in the frame; freeing the traceback closes it, with an
    "unclosed file" warning that would otherwise be the command's second
    line of output.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResourceWarning)
        seen: BaseException | None = error
        while seen is not None:
            seen.__traceback__ = None
            seen = seen.__context__
        gc.collect()


def _render(ctx, mesh_path, env_path, out_path, from_layout, from_preset, resolution, eye,
            target, up, orbit, fov, ortho, supersample, mode, background, tint, fresnel,
            exposure, backfaces, filter_name, turntable, overwrite) -> None:
    """The command's work, with its options resolved (see :func:`render`)."""
    _check_camera_options(ctx, eye, target, up, orbit, fov, ortho)
    _check_mesh_path(mesh_path)
    targets = _output_targets(out_path, turntable, background)
    options.check_output_targets(targets, overwrite)

    from envmap.kernels.jit import cache_is_warm
    from envmap.render.output import render_file, render_turntable
    from envmap.render.renderer import render_kernel

    if not cache_is_warm(render_kernel()):
        log.info(options.FIRST_COMPILE_MESSAGE)
    start = time.perf_counter()
    common = dict(layout=from_layout, exposure=exposure, overwrite=overwrite,
                  resolution=resolution, eye=eye, target=target, up=up, orbit=orbit, fov=fov,
                  ortho=ortho, supersample=supersample, mode=mode, background=background,
                  tint=(1.0, 1.0, 1.0) if tint is None else tint, fresnel=fresnel,
                  backfaces=backfaces, filter=filter_name)
    env_source = env_path
    if from_preset is not None:
        import envmap

        env_source = envmap.read(env_path, layout=from_layout, preset=from_preset)
        common["layout"] = None
    if turntable is None:
        result = render_file(mesh_path, env_source, out_path, **common)
        log.info("%s under %s -> %s (%dx%d, %s, supersample %d) in %.2f s", mesh_path,
                 env_path, out_path, resolution[0], resolution[1], mode, supersample,
                 time.perf_counter() - start)
        log.debug("camera: %r", result.camera)
        return
    verbosity = (ctx.obj or {}).get("verbosity", 0)
    with click.progressbar(length=turntable, label="rendering", file=sys.stderr, show_pos=True,
                           show_eta=True, hidden=verbosity < 0) as bar:
        report = render_turntable(mesh_path, env_source, out_path, turntable,
                                  progress=lambda done, total: bar.update(done - bar.pos),
                                  **common)
    log.info("%s under %s -> %d frames %s ... %s and %s in %.2f s (%.3f s per frame)",
             mesh_path, env_path, turntable, report["frames"][0], report["frames"][-1],
             report["gif"], time.perf_counter() - start, report["seconds_per_frame"])
