"""The package's layout is the pipeline: no import cycle, and no stage importing a later one.

Every ``import`` of every module is read with ``ast``, those inside functions included (only
those under ``if TYPE_CHECKING:`` are skipped: they never run), and resolved to the module of
``polyshade_cli`` it names (``from polyshade_cli.x import y`` names ``x.y`` if that is a
module, else ``x``) and to the packages above it, whose ``__init__`` runs first (except the
importer's own packages, already running when it is imported).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "polyshade_cli"

COMMANDS = ("render", "batch", "info", "compare", "study")
"""The commands of ``polyshade``, each defined in ``cli/<name>.py``."""

STAGES = (
    # the shared helpers and the numeric limits of every input, which every stage may use
    ("polyshade_cli", "polyshade_cli.errors", "polyshade_cli.conventions", "polyshade_cli.files",
     "polyshade_cli.shapes", "polyshade_cli.limits"),
    ("polyshade_cli.scene",),
    ("polyshade_cli.io",),
    # a module of pipeline/ not listed below belongs here, the earliest of its stages
    ("polyshade_cli.pipeline", "polyshade_cli.pipeline.prepare",
     "polyshade_cli.pipeline.transform", "polyshade_cli.pipeline.topology",
     "polyshade_cli.pipeline.normals"),
    ("polyshade_cli.pipeline.camera",),
    ("polyshade_cli.pipeline.clip",),
    ("polyshade_cli.pipeline.raster",),
    ("polyshade_cli.pipeline.interpolate",),
    ("polyshade_cli.pipeline.composite",),
    ("polyshade_cli.shading",),
    ("polyshade_cli.library",),
    ("polyshade_cli.study",),
    # what the commands share: options, planning, guards, rendering a plan, reports
    tuple(f"polyshade_cli.cli.{name}" for name in (
        "params", "plan", "guards", "rendering", "reports", "compare_report", "progress",
        "depfile", "record", "distributed", "contact_sheet")),
    # one module for each command
    tuple(f"polyshade_cli.cli.{name}" for name in COMMANDS),
    # the entry point gathering them (a module of cli/ not listed above belongs here)
    ("polyshade_cli.cli", "polyshade_cli.__main__"),
)
"""The stages, each importing only its own and earlier ones: the scene model and its
settings (``scene``); the loaders and writers (``io``), which take their limits from
``limits``, not from the scene; the pipeline, whose stages hand data on in the order they are
listed (prepare -> camera -> clip -> raster -> interpolate) and end with ``composite``, which
makes images of colours it is given: no module of ``pipeline/`` imports ``shading/``; the
shading methods on the pipeline; the library (``compose`` runs the stages and the methods for
a scene; ``render``, ``Renderer``, ``Image``) on them, and the study and the command line
last: the modules the commands share, a module for each command, and the entry point that
gathers them (``cli.entry``; ``cli/__init__`` re-exports its ``main``). A module belongs to
the stage of its longest matching prefix."""


def module_name(path: Path) -> str:
    """The dotted name of the module at ``path``."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def is_type_checking(node: ast.If) -> bool:
    """Whether ``node`` is ``if TYPE_CHECKING:``."""
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def imported_names(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Absolute names of what ``module`` imports, anywhere but under TYPE_CHECKING."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[:len(base) - node.level + 1]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            found.update(f"{prefix}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def packages_above(name: str) -> set[str]:
    """The packages ``polyshade_cli.a.b.c`` lies in: ``polyshade_cli``, ``polyshade_cli.a``,
    ``polyshade_cli.a.b``."""
    parts = name.split(".")
    return {".".join(parts[:k]) for k in range(1, len(parts))}


def dependencies(module: str, names: set[str], modules: set[str]) -> set[str]:
    """The modules of ``modules`` that importing ``names`` from ``module`` runs: each named
    module (``from x import y``: the module x.y, or x itself if y is a name in it) and the
    packages above it, but not ``module`` itself nor the packages it lies in."""
    targets = {name if name in modules else name.rpartition(".")[0] for name in names}
    targets |= {p for t in targets for p in packages_above(t)}
    return (targets & modules) - packages_above(module) - {module}


def import_graph() -> dict[str, set[str]]:
    """Each module of the package and the modules of the package it imports."""
    graph = {}
    for module, path in MODULES.items():
        names = imported_names(ast.parse(path.read_text()), module, path.name == "__init__.py")
        graph[module] = dependencies(module, names, set(MODULES))
    return graph


GRAPH = import_graph()


def stage(module: str) -> int:
    """The rank (in ``STAGES``) of ``module``'s stage."""
    best, rank = -1, None
    for k, members in enumerate(STAGES):
        for prefix in members:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), k
    if rank is None:
        raise AssertionError(f"{module} belongs to no stage: add it to STAGES")
    return rank


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            connect(v)
    return found


def test_the_graph_is_read():
    """Non-vacuity: known edges are found, those inside functions included."""
    assert "polyshade_cli.pipeline.raster.setup" in GRAPH["polyshade_cli.pipeline.raster.coverage"]
    assert "polyshade_cli.shading.registry" in GRAPH["polyshade_cli.shading.basic"]
    assert "polyshade_cli.shading" in GRAPH["polyshade_cli.library.compose"]
    tree = ast.parse("def f():\n    from polyshade_cli.study import plots\n"
                     "if TYPE_CHECKING:\n    import polyshade_cli.cli\n")
    assert imported_names(tree, "polyshade_cli.x", False) == {"polyshade_cli.study.plots"}


def test_no_import_cycle():
    assert cycles(GRAPH) == []


def test_a_cycle_through_a_package_init_is_found():
    """A package whose ``__init__`` imports a module that imports back into the package's
    modules: importing them runs the ``__init__`` first, a real cycle."""
    modules = {"p", "p.pipeline", "p.pipeline.camera", "p.pipeline.render", "p.shading"}
    graph = {"p": set(), "p.pipeline.camera": set(),
             "p.pipeline": dependencies("p.pipeline", {"p.pipeline.render.render"}, modules),
             "p.pipeline.render": dependencies("p.pipeline.render", {"p.shading.METHODS"},
                                               modules),
             "p.shading": dependencies("p.shading", {"p.pipeline.camera.Camera"}, modules)}
    assert graph["p.shading"] == {"p.pipeline", "p.pipeline.camera"}
    assert cycles(graph) == [["p.pipeline", "p.pipeline.render", "p.shading"]]


def test_cycles_are_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("module", sorted(set(MODULES) - {"polyshade_cli"}))
def test_no_stage_imports_a_later_one(module):
    late = sorted(t for t in GRAPH[module] if stage(t) > stage(module))
    assert not late, f"{module} (stage {stage(module)}) imports later stages: {late}"


def test_the_package_imports_the_library_on_first_use_only():
    """``polyshade_cli/__init__.py`` imports nothing of the package where it runs, and the
    library inside ``__getattr__`` (PEP 562): its public names resolve on first use."""
    tree = ast.parse(MODULES["polyshade_cli"].read_text())
    at_load = {f"{n.module}" for n in tree.body if isinstance(n, ast.ImportFrom)}
    assert at_load <= {"typing"}, at_load
    assert GRAPH["polyshade_cli"] == {"polyshade_cli.library"}


@pytest.mark.parametrize("module", sorted(m for m in MODULES
                                          if m.startswith(("polyshade_cli.cli",
                                                           "polyshade_cli.__main__"))))
def test_the_command_line_renders_through_the_library(module):
    """The command line is a client of the library, as f3d of libf3d: it imports no
    pipeline stage and no shading module itself."""
    stages = sorted(t for t in GRAPH[module]
                    if t.startswith(("polyshade_cli.pipeline", "polyshade_cli.shading")))
    assert not stages, f"{module} imports {stages}: use polyshade_cli.library's names"


def test_the_pipeline_lies_below_shading():
    """No module of ``pipeline/`` ranks after the shading methods (``STAGES`` states it; this
    keeps a module added to ``STAGES`` from breaking it unseen)."""
    assert all(stage(m) < stage("polyshade_cli.shading")
               for m in MODULES if m.startswith("polyshade_cli.pipeline"))


def test_io_takes_no_constant_of_the_scene():
    """The loaders and writers take their limits and defaults from ``limits``: no module of
    ``io/`` imports ``scene.model``, the scene's vocabulary."""
    assert not [m for m in MODULES if m.startswith("polyshade_cli.io")
                and "polyshade_cli.scene.model" in GRAPH[m]]


def test_each_command_is_defined_in_its_own_module():
    """``polyshade``'s commands are ``COMMANDS``, each defined in the module of its name
    (the entry point only gathers them)."""
    from polyshade_cli.cli.entry import cli

    assert sorted(cli.commands) == sorted(COMMANDS)
    for name, command in cli.commands.items():
        assert command.callback.__module__ == f"polyshade_cli.cli.{name}", name


def test_few_modules_at_the_top_level():
    """Only the entry points and the shared helpers of the first stage (errors, conventions,
    limits, files, shapes) sit at the top; everything else is in a stage's package."""
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(top) <= 7, top
