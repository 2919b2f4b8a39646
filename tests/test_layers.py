"""The package's import graph runs one way: every module imports only from its own layer or
the layers below it, and no chain of imports comes back to where it started.

Every import counts: at module level, inside functions (lazy imports, e.g. to keep
`revo-lite --help` fast) and under `if TYPE_CHECKING:`.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[1] / "revo_lite"

# Bottom to top. A module may import from its own layer and from the layers listed before it.
LAYERS = (
    ("core", "revo_lite.core"),  # checks, files, palette, progress, version: no revo_lite imports
    ("sim", "revo_lite.sim"),  # the vehicle on a path
    ("vod", "revo_lite.vod"),  # the model-based controller: limits, profile, controller
    ("figures", "revo_lite.figures"),  # plots, vod_plots: matplotlib on core, sim and vod only
    ("env", "revo_lite.env"),  # the Gymnasium environment and the four methods
    ("ddpg", "revo_lite.ddpg"),  # the learner (it needs only core)
    ("experiments", "revo_lite.experiments"),  # protocol, run directories, report
    ("teaching", "revo_lite.teaching"),  # demo, exercises
    ("cli", "revo_lite.cli"),  # the revo-lite command
    ("front", "revo_lite"),  # revo_lite/__init__.py: the public front
)


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> int:
    if module == "revo_lite":
        return len(LAYERS) - 1
    for i, (_, prefix) in enumerate(LAYERS[:-1]):
        if module == prefix or module.startswith(prefix + "."):
            return i
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS")


def imports_of(path: Path, modules: set[str]) -> set[str]:
    """The revo_lite modules that `path` imports (`from revo_lite.x import y` counts as
    revo_lite.x.y when that is a module, else as revo_lite.x)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "revo_lite"}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] != "revo_lite":
                continue
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in modules else node.module)
    return found


def graph() -> dict[str, set[str]]:
    files = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    return {m: imports_of(p, set(files)) - {m} for m, p in files.items()}


def test_every_module_belongs_to_a_layer():
    for module in graph():
        layer_of(module)


def test_no_module_imports_from_a_layer_above_its_own():
    upward = [
        f"{m} ({LAYERS[layer_of(m)][0]}) imports {d} ({LAYERS[layer_of(d)][0]})"
        for m, deps in graph().items()
        for d in deps
        if layer_of(d) > layer_of(m)
    ]
    assert not upward, "\n".join(upward)


def test_the_import_graph_has_no_cycle():
    edges = graph()
    state: dict[str, int] = {}  # 1 = on the current path, 2 = done

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in sorted(edges.get(m, ())):
            if state.get(d) == 1:
                cycle = path[path.index(d) :] + [d] if d in path else [m, d]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d, path + [d])
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])


def test_a_subpackage_module_never_imports_its_own_front():
    """Inside a subpackage, modules import each other directly: the front (`__init__`)
    imports them, so importing it back is a cycle in waiting."""
    bad = [
        f"{m} imports {d}"
        for m, deps in graph().items()
        for d in deps
        if m.startswith(d + ".") and d != "revo_lite"
    ]
    assert not bad, "\n".join(bad)


def test_the_learner_column_imports_nothing_but_core():
    """The architecture has two columns joined in experiments: {sim -> vod -> env} and
    {ddpg}. The DDPG knows nothing of the vehicle: it needs only revo_lite.core."""
    for module, deps in graph().items():
        if module == "revo_lite.ddpg" or module.startswith("revo_lite.ddpg."):
            outside = {d for d in deps if not d.startswith(("revo_lite.core", "revo_lite.ddpg"))}
            assert not outside, f"{module} imports {sorted(outside)}"
