"""Regenerate the figure of ``docs/ibl.md``: balls lit by every IBL output, from the outputs.

Run ``python docs/make_ibl_figures.py`` from anywhere. It runs
``envmap ibl samples/sky_latlong.exr`` (preset ``gltf``, KTX2, 128^2 faces,
6 levels) into a temporary directory, reads the files back, and shades
orthographic unit spheres seen from +Z with them alone (the split sum):

* a chrome ball: specular level 0 read along the reflected view r;
* metal balls (F0 = 0.9) of each level's roughness: LD of that level along r
  times ``F0 scale + bias`` from the DFG table at (n.v, roughness);
* a diffuse ball (albedo 0.8): the irradiance cube (E/pi) along n.

Writes ``docs/images/ibl_balls.png``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
SKY = REPO / "samples" / "sky_latlong.exr"
BALL = 160
"""Pixels across one ball."""
F0 = 0.9
ALBEDO = 0.8


def _sphere(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normals, reflected view directions and the mask of an orthographic sphere from +Z."""
    x = (np.arange(size) + 0.5) / size * 2 - 1
    gx, gy = np.meshgrid(x, -x)
    inside = gx ** 2 + gy ** 2 < 1
    gz = np.sqrt(np.clip(1 - gx ** 2 - gy ** 2, 0, None))
    n = np.stack([gx, gy, gz], axis=-1)
    view = np.array([0.0, 0.0, 1.0])
    r = 2 * (n @ view)[..., None] * n - view
    return n, r, inside


def _dfg_lookup(table: np.ndarray, cos_v: np.ndarray, roughness: float) -> np.ndarray:
    """Bilinear look-up of the (scale, bias) table at texel-centre coordinates."""
    size = table.shape[0]
    x = np.clip(cos_v * size - 0.5, 0, size - 1)
    y = float(np.clip(roughness * size - 0.5, 0, size - 1))
    i0 = np.floor(x).astype(int)
    j0 = int(np.floor(y))
    i1 = np.minimum(i0 + 1, size - 1)
    j1 = min(j0 + 1, size - 1)
    fx = (x - i0)[..., None]
    fy = y - j0
    row0 = table[j0, i0] * (1 - fx) + table[j0, i1] * fx
    row1 = table[j1, i0] * (1 - fx) + table[j1, i1] * fx
    return row0 * (1 - fy) + row1 * fy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output-dir", type=Path, default=REPO / "docs" / "images")
    args = parser.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from click.testing import CliRunner
    from envmap_cli.main import cli

    import envmap
    from envmap.io.ktx2 import read_ktx2
    from envmap.render.tonemap import display

    with tempfile.TemporaryDirectory() as work:
        out = Path(work)
        result = CliRunner().invoke(cli, ["ibl", str(SKY), "-o", str(out), "--preset", "gltf",
                                          "--format", "ktx2", "--size", "128", "--levels", "6"])
        if result.exit_code:
            raise SystemExit(result.output)
        record = json.loads((out / "ibl.json").read_text())
        specular = read_ktx2(out / "specular.ktx2").levels
        irradiance = read_ktx2(out / "irradiance.ktx2").levels[0]
        table = envmap.io.read_image(out / "dfg.exr").pixels[..., :2]

    n, r, inside = _sphere(BALL)
    cos_v = np.clip(n[..., 2], 0, 1)
    balls, titles = [], []
    for k, faces in enumerate(specular):
        level = envmap.EnvironmentMap.from_array(faces[..., :3], "faces", preset="gltf")
        radiance = envmap.sample(level, r)
        rho = record["specular"]["levels"][k]["roughness"]
        if k == 0:
            shade = radiance
            titles.append("chrome (level 0)")
        else:
            dfg = _dfg_lookup(table, cos_v, rho)
            shade = radiance * (F0 * dfg[..., :1] + dfg[..., 1:2])
            titles.append(f"metal, level {k}\nroughness {rho:.2f}")
        balls.append(np.where(inside[..., None], shade, 0))
    cube = envmap.EnvironmentMap.from_array(irradiance[..., :3], "faces", preset="gltf")
    balls.append(np.where(inside[..., None], ALBEDO * envmap.sample(cube, n), 0))
    titles.append("diffuse\n(irradiance cube)")

    fig, axes = plt.subplots(1, len(balls), figsize=(2.0 * len(balls), 2.5))
    for ax, ball, title in zip(axes, balls, titles):
        shown = display(ball.astype(np.float32), -1.0) ** (1 / 2.2)
        ax.imshow(np.clip(shown, 0, 1))
        ax.set_title(title, fontsize=8)
        ax.axis("off")
    fig.suptitle("samples/sky_latlong.exr through `envmap ibl --preset gltf --format ktx2`: "
                 "each ball shaded from the written files alone", fontsize=9)
    fig.tight_layout()
    args.output_dir.mkdir(parents=True, exist_ok=True)
    path = args.output_dir / "ibl_balls.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
