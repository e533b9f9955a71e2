"""Draw envmap's layers from its real import graph: docs/images/architecture.png.

Each box is a package or a top-level module of ``envmap`` (and the command
line); an arrow A -> B says that some module of A imports some module of B
(imports made only for type checking left out).  Boxes are placed in rows by
the longest chain of imports below them; arrows implied by a longer chain are
left out, and an arrow that points back up (a package-level circle) is red.

Run: ``python docs/make_architecture.py`` (needs matplotlib, the ``bench``
extra, and grimp, which import-linter brings with the ``test`` extra).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import grimp
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

OUT = Path(__file__).resolve().parent / "images" / "architecture.png"

ROLES = {
    "envmap_cli": "the commands",
    "envmap.pipeline": "batches, recipes, manifests",
    "envmap.lookdev": "look-development scenes",
    "envmap.render": "CPU preview renderer",
    "envmap.ibl": "image-based lighting",
    "envmap.photo": "mirror-ball photographs",
    "envmap.convert": "convert, sample",
    "envmap.sampling": "quality levels, plans, pyramids",
    "envmap.io": "image files, whole-map writes",
    "envmap.io.read_map": "whole-map reads",
    "envmap.environment": "the container",
    "envmap.projections": "layouts, presets, projections",
    "envmap.kernels": "numba kernels",
    "envmap.rotation": "rotations",
    "envmap.limits": "memory and sample limits",
    "envmap.conventions": "named codes",
    "envmap.errors": "every exception",
    "envmap.testing": "references, ground truth",
    "envmap.data": "scenes, meshes",
}
"""The unit each box stands for, and the line under its name."""


def unit_of(module: str) -> str | None:
    """The box a module belongs to (None for the package root ``envmap`` itself)."""
    if module.startswith("envmap_cli"):
        return "envmap_cli"
    if module == "envmap.io.read_map":
        return module                     # above the container, while the rest of io is below
    parts = module.split(".")
    if len(parts) < 2:
        return None
    return ".".join(parts[:2])


def package_graph() -> dict[str, set[str]]:
    graph = grimp.build_graph("envmap", "envmap_cli", include_external_packages=False,
                              exclude_type_checking_imports=True)
    edges: dict[str, set[str]] = defaultdict(set)
    for module in graph.modules:
        source = unit_of(module)
        if source is None:
            continue
        edges.setdefault(source, set())
        for imported in graph.find_modules_directly_imported_by(module):
            target = unit_of(imported)
            if target is not None and target != source:
                edges[source].add(target)
    return dict(edges)


def levels(edges: dict[str, set[str]]) -> dict[str, int]:
    """Row of each box: 0 for boxes that import nothing, else 1 + the highest below."""
    memo: dict[str, int] = {}

    def level(node: str, seen: frozenset[str]) -> int:
        if node in memo:
            return memo[node]
        below = [level(t, seen | {node}) for t in edges.get(node, ()) if t not in seen]
        memo[node] = 1 + max(below) if below else 0
        return memo[node]

    for node in edges:
        level(node, frozenset())
    return memo


def reachable(edges: dict[str, set[str]], start: str, skip: tuple[str, str]) -> set[str]:
    """Boxes reachable from ``start`` without the direct arrow ``skip``."""
    seen: set[str] = set()
    todo = [t for t in edges.get(start, ()) if (start, t) != skip]
    while todo:
        node = todo.pop()
        if node not in seen:
            seen.add(node)
            todo.extend(edges.get(node, ()))
    return seen


def reduced(edges: dict[str, set[str]]) -> dict[str, set[str]]:
    """The arrows not implied by a longer chain (what the picture draws)."""
    return {source: {t for t in targets if t not in reachable(edges, source, (source, t))}
            for source, targets in edges.items()}


def draw(edges: dict[str, set[str]], out: Path) -> None:
    rows = levels(edges)
    edges = reduced(edges)
    by_row: dict[int, list[str]] = defaultdict(list)
    for node, row in rows.items():
        by_row[row].append(node)
    width = max(len(nodes) for nodes in by_row.values())
    fig, ax = plt.subplots(figsize=(2.6 * width, 1.5 * (max(by_row) + 1)), dpi=110)
    place: dict[str, tuple[float, float]] = {}
    for row, nodes in by_row.items():
        nodes.sort()
        offset = (width - len(nodes)) / 2
        if len(nodes) == 1:                       # stagger lone boxes so arrows pass beside them
            offset += 0.55 * (1 if row % 2 else -1)
        for k, node in enumerate(nodes):
            place[node] = (offset + k + 0.5, float(row))
    for source, targets in edges.items():
        for target in targets:
            (x0, y0), (x1, y1) = place[source], place[target]
            upward = y1 >= y0
            bend = 0.08 if abs(y1 - y0) <= 1 else 0.45 * (1 if x1 >= x0 else -1)
            ax.add_patch(FancyArrowPatch((x0, y0 - 0.22), (x1, y1 + 0.22), arrowstyle="-|>",
                                         mutation_scale=9, lw=0.6, alpha=0.55,
                                         color="#c0392b" if upward else "#555555",
                                         connectionstyle=f"arc3,rad={bend}"))
    for node, (x, y) in place.items():
        testing = node in ("envmap.testing", "envmap.data")
        ax.add_patch(FancyBboxPatch((x - 0.45, y - 0.2), 0.9, 0.4,
                                    boxstyle="round,pad=0.02", lw=0.8,
                                    fc="#eef3f8" if not testing else "#f4f1e8", ec="#34495e"))
        ax.text(x, y + 0.06, node.replace("envmap.", ""), ha="center", va="center", fontsize=9,
                weight="bold")
        ax.text(x, y - 0.1, ROLES.get(node, ""), ha="center", va="center", fontsize=7)
    ax.set_xlim(0, width)
    ax.set_ylim(-0.5, max(by_row) + 0.5)
    ax.axis("off")
    ax.set_title("envmap's layers, from its imports: importer -> imported, arrows implied by a "
                 "longer chain left out; red: an arrow back up", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)


def main() -> None:
    edges = package_graph()
    draw(edges, OUT)
    for source in sorted(edges, key=lambda n: -levels(edges)[n]):
        print(f"{source:22} -> {', '.join(sorted(edges[source])) or '-'}")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
