"""The layering of ``agents/`` and ``crane_env/``: no import circle between their modules, no module
over 600 lines, and in ``crane_env/`` data flowing one way (physics -> tasks -> core -> shells).

The graph is read with :mod:`ast`, not by importing: every ``import`` / ``from ... import`` of a
module of ``agents``, at the top of a file and inside functions alike (a function-local import
still ties the two modules together; it only postpones the circle to the first call). Importing a
module first runs its packages' ``__init__`` files, so an import of ``agents.rl.config`` is also
an edge to ``agents.rl`` (unless the importer is itself inside that package, which Python has then
already started).
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "agents"
#: The longest a module of ``agents/`` may be, in lines.
MAX_LINES = 600


def module_files(package: str = PACKAGE) -> dict[str, Path]:
    """Every module of ``package`` by dotted name (``agents.rl`` for ``agents/rl/__init__.py``)."""
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imported(node: ast.AST, name: str, is_package: bool, modules: dict[str, Path]) -> set[str]:
    """The modules of ``modules`` that one import statement in module ``name`` names."""
    if isinstance(node, ast.Import):
        return {alias.name for alias in node.names}
    assert isinstance(node, ast.ImportFrom)
    if node.level:
        base = name.split(".") if is_package else name.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        source = ".".join(base + ([node.module] if node.module else []))
    else:
        source = node.module or ""
    # "from pkg import mod" names the module pkg.mod; "from mod import func" names mod
    return {f"{source}.{a.name}" if f"{source}.{a.name}" in modules else source for a in node.names}


def import_graph(package: str = PACKAGE) -> dict[str, set[str]]:
    """``{module: the modules of package it imports}``, with the packages those imports start."""
    modules = module_files(package)
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        # a module-level __getattr__ is a lazy re-export under an old name (crane_env.vector_env's
        # SlewCraneSB3VecEnv), not a dependency of the module
        tree.body = [n for n in tree.body if not (isinstance(n, ast.FunctionDef) and n.name == "__getattr__")]
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target in _imported(node, name, is_package, modules):
                    parts = target.split(".")
                    for k in range(1, len(parts) + 1):  # the module and the packages above it
                        prefix = ".".join(parts[:k])
                        started = name == prefix or name.startswith(prefix + ".")
                        if prefix in modules and not started:
                            targets.add(prefix)
        graph[name] = targets - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph`` as ``[a, b, ..., a]``, or ``None`` if it has none."""
    WHITE, GREY, BLACK = 0, 1, 2
    colour = dict.fromkeys(graph, WHITE)
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        colour[node] = GREY
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if colour.get(nxt) == GREY:
                return [*stack[stack.index(nxt) :], nxt]
            if colour.get(nxt) == WHITE:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        colour[node] = BLACK
        return None

    for start in sorted(graph):
        if colour[start] == WHITE:
            found = visit(start)
            if found:
                return found
    return None


def test_the_graph_sees_imports_of_every_form():
    graph = import_graph()
    assert "agents.baselines.observer" in graph["agents.baselines"]  # from .observer import ...
    assert "agents.base" in graph["agents.baselines"]  # from ..base import ...
    assert "agents.evaluation" in graph["agents.video"]  # from agents.evaluation import ...
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


@pytest.mark.parametrize("package", ["agents", "crane_env"])
def test_no_import_circle(package):
    cycle = find_cycle(import_graph(package))
    assert cycle is None, f"import circle in {package}/: " + " -> ".join(cycle)


@pytest.mark.parametrize("package", ["agents", "crane_env"])
def test_no_module_is_over_600_lines(package):
    lines = {name: len(path.read_text().splitlines()) for name, path in module_files(package).items()}
    long = {name: n for name, n in lines.items() if n > MAX_LINES}
    assert not long, f"modules of {package}/ over {MAX_LINES} lines: {long}"


def test_crane_env_data_flows_one_way():
    """Nothing below imports anything above it (physics -> tasks -> limit -> core -> shells):
    crane_env never imports agents; the tasks never import the LP limit, the core or the shells; the
    LP limit (``crane_env.limit``) never imports the core or a shell; the core never imports a shell
    (env, vector_env, sb3_vec_env)."""
    graph = import_graph("crane_env")
    shells = {"crane_env.env", "crane_env.vector_env", "crane_env.sb3_vec_env"}
    within = lambda targets, package: {t for t in targets if t == package or t.startswith(package + ".")}  # noqa: E731
    for name, targets in graph.items():
        text = module_files("crane_env")[name].read_text()
        assert "import agents" not in text and "from agents" not in text, name
        if name.startswith("crane_env.tasks"):
            above = (
                within(targets, "crane_env.limit") | within(targets, "crane_env.core") | (targets & shells)
            )
            assert not above, (name, above)
        if name.startswith("crane_env.limit"):
            assert not within(targets, "crane_env.core") | (targets & shells), name
        if name.startswith("crane_env.core"):
            assert not targets & shells, (name, targets & shells)


def test_the_graph_sees_the_lp_limit():
    """The rule above reads crane_env.limit's imports (relative ones, of physics and tasks)."""
    graph = import_graph("crane_env")
    assert "crane_env.tasks" in graph["crane_env.limit.lp"]
    assert "crane_env.simulate" in graph["crane_env.limit.linear"]
    assert "crane_env.limit.lp" in graph["crane_env.limit.search"]


def test_every_module_of_agents_imports_first_in_a_fresh_interpreter():
    """What the graph stands for: each module imports on its own, before any other of ``agents``."""
    script = (
        "import importlib, sys\n"
        "for name in sys.argv[1:]:\n"
        "    for loaded in [m for m in sys.modules if m == 'agents' or m.startswith('agents.')]:\n"
        "        del sys.modules[loaded]\n"
        "    importlib.import_module(name)\n"
    )
    names = sorted(module_files())
    proc = subprocess.run(
        [sys.executable, "-c", script, *names], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_agents_rl_has_every_name_it_exports():
    import agents.rl as rl

    for name, module in rl._MODULE_OF.items():
        assert getattr(rl, name) is getattr(importlib.import_module(f"agents.rl.{module}"), name), name
    assert set(rl.__all__) <= set(dir(rl))
    # what tests, bench scripts and docs use
    for name in (
        "TrainConfig",
        "train",
        "build",
        "optimize",
        "make_vec_env",
        "algorithms",
        "load_hyperparams",
        "TARGET_OVER_LP",
        "on_target_case",
        "eval_plants",
        "selection_score",
        "gym",
        "_activation",
    ):
        assert hasattr(rl, name), name
