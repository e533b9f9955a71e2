"""The structure the code promises: layers, no circles, private modules, honest dependencies.

The layering contracts live in pyproject.toml ([tool.importlinter]); these
tests run them and check what import-linter has no contract type for.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"envmap": ROOT / "envmap", "envmap_cli": ROOT / "cli"}

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return grimp.build_graph("envmap", "envmap_cli", include_external_packages=False,
                             exclude_type_checking_imports=True)


def test_the_import_contracts_are_kept():
    lint = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint), "--no-cache"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "broken" in done.stdout and " 0 broken" in done.stdout


def _cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = 0
    for root in sorted(graph.modules):
        if root in index:
            continue
        work = [(root, iter(sorted(graph.find_modules_directly_imported_by(root))))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.find_modules_directly_imported_by(
                        child)))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_cycle_finder_finds_a_cycle():
    fake = grimp.ImportGraph()
    for name in ("p", "p.a", "p.b", "p.c"):
        fake.add_module(name)
    fake.add_import(importer="p.a", imported="p.b")
    fake.add_import(importer="p.b", imported="p.c")
    fake.add_import(importer="p.c", imported="p.a")
    assert _cycles(fake) == [["p.a", "p.b", "p.c"]]


def test_no_module_imports_itself_back(graph):
    assert _cycles(graph) == []


def test_private_modules_are_imported_only_inside_their_package(graph):
    offences = []
    for module in sorted(graph.modules):
        leaf = module.rsplit(".", 1)[-1]
        if not leaf.startswith("_") or leaf.startswith("__"):
            continue
        package = module.rsplit(".", 1)[0]
        for importer in sorted(graph.find_modules_that_directly_import(module)):
            if importer != package and not importer.startswith(package + "."):
                offences.append(f"{importer} -> {module}")
    assert offences == []


def test_every_core_module_is_under_the_testing_contract():
    contract = next(c for c in PYPROJECT["tool"]["importlinter"]["contracts"]
                    if c["name"] == "nothing outside testing and data imports them")
    named = set(contract["source_modules"])
    top = {f"envmap.{p.stem}" for p in (ROOT / "envmap").glob("*.py") if p.stem != "__init__"}
    top |= {f"envmap.{p.name}" for p in (ROOT / "envmap").iterdir()
            if (p / "__init__.py").exists()}
    assert top - {"envmap.testing", "envmap.data"} <= named, "a new top-level module is missing"


# --- dependencies ---------------------------------------------------------------------


def _imported_top_levels() -> set[str]:
    """Top-level names of every module imported anywhere in the package and the CLI."""
    names: set[str] = set()
    for folder in PACKAGES.values():
        for path in folder.rglob("*.py"):
            tree = ast.parse(path.read_text(), str(path))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names.update(alias.name.split(".")[0] for alias in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split(".")[0])
    return names


def _third_party(names: set[str]) -> set[str]:
    return {name for name in names
            if name not in sys.stdlib_module_names and name not in PACKAGES}


def _distribution(requirement: str) -> str:
    return re.split(r"[\s<>=!~;\[]", requirement, maxsplit=1)[0].lower().replace("_", "-")


RUNTIME_EXTRAS = ("dask",)
"""Optional extras that the package imports when asked to (not the test or bench tools)."""


def _declared(extras: tuple[str, ...] = ()) -> dict[str, str]:
    """Runtime requirement -> its text, from pyproject.toml (with the named extras)."""
    requirements = list(PYPROJECT["project"]["dependencies"])
    for extra in extras:
        requirements += PYPROJECT["project"]["optional-dependencies"][extra]
    return {_distribution(r): r for r in requirements}


def _modules_of(distribution: str) -> set[str]:
    owners = importlib.metadata.packages_distributions()
    return {module for module, dists in owners.items()
            if distribution in {d.lower().replace("_", "-") for d in dists}}


def test_every_imported_third_party_module_is_declared():
    declared = _declared(RUNTIME_EXTRAS)
    owners = importlib.metadata.packages_distributions()
    missing = []
    for module in sorted(_third_party(_imported_top_levels())):
        distributions = {d.lower().replace("_", "-") for d in owners.get(module, [module])}
        if not distributions & set(declared):
            missing.append(f"{module} (from {', '.join(sorted(distributions))})")
    assert missing == []


NEEDED_BY_A_DEPENDENCY = {
    "networkx": "trimesh repairs a mesh's face winding with it (envmap.render.mesh), and "
                "trimesh does not declare it",
}
"""Declared runtime dependencies envmap does not import itself, and why they are declared."""


def test_every_declared_runtime_dependency_is_imported():
    imported = _third_party(_imported_top_levels())
    unused = [name for name, requirement in _declared().items()
              if "python_version" not in requirement  # backports are imported on old Pythons
              and name not in NEEDED_BY_A_DEPENDENCY
              and not _modules_of(name) & imported]
    assert unused == []
