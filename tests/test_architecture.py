"""The package's shape: no import circles, imports only downwards, no controller probed or named outside
``controllers/`` (README "Architecture")."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from trackctl.controllers import BUILTIN

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {
    "trackctl": ROOT / "trackctl",
    "trackctl.controllers": ROOT / "controllers",
    "trackctl.models": ROOT / "models",
}

#: Layers, bottom first: a module may import its own layer and those below, never one above.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("trackctl.errors", "trackctl.environment", "trackctl.yamlfile", "trackctl.config"),
    ("trackctl.chapter.design",),
    ("trackctl.sim.drive", "trackctl.sim.robot", "trackctl.sim.plant", "trackctl.sim.arena",
     "trackctl.sim.poses", "trackctl.sim.log", "trackctl.sim.hooks", "trackctl.sim.dynamics",
     "trackctl.sim.taskspace", "trackctl.sim.disturbance", "trackctl.models"),
    ("trackctl.controller",),
    ("trackctl.scenario", "trackctl.chapter.lyapunov", "trackctl.sim.loop"),
    ("trackctl.controllers", "trackctl.plugins"),
    ("trackctl.output.metrics", "trackctl.output.recording", "trackctl.output.progress",
     "trackctl.output.figures", "trackctl.output.tables", "trackctl.output.scale", "trackctl.output.style",
     "trackctl.output.live", "trackctl.output.rundir", "trackctl.output.stream"),
    ("trackctl.run",),
    ("trackctl.output", "trackctl.chapter", "trackctl.sweep", "trackctl"),
    ("trackctl.bench", "trackctl.cli", "trackctl.__main__"),
)  # fmt: skip


def modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for prefix, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = [p for p in path.relative_to(folder).with_suffix("").parts if p != "__init__"]
            if prefix == "trackctl" and parts and parts[0] in ("controllers", "models"):
                continue
            out[".".join([prefix, *parts])] = path
    return out


def imports(path: Path, known: set[str]) -> set[str]:
    """Every trackctl module ``path`` imports: top level, in functions and under TYPE_CHECKING."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                name = f"{node.module}.{alias.name}"
                found.add(name if name in known else node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {m for m in found if m in known}


def layer(module: str) -> int:
    best, rank = -1, -1
    for i, group in enumerate(LAYERS):
        for prefix in group:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), i
    assert rank >= 0, f"{module} is in no layer of LAYERS"
    return rank


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    mods = modules()
    return {name: imports(path, set(mods)) - {name} for name, path in mods.items()}


def test_no_import_circles(graph):
    seen: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        seen[node] = 1
        stack.append(node)
        for dep in sorted(graph[node]):
            if seen.get(dep) == 1:
                raise AssertionError("import circle: " + " -> ".join([*stack[stack.index(dep) :], dep]))
            if dep not in seen:
                visit(dep)
        stack.pop()
        seen[node] = 2

    for node in sorted(graph):
        if node not in seen:
            visit(node)


def test_imports_go_down_the_layers(graph):
    upward = [
        f"{m} (layer {layer(m)}) imports {d} (layer {layer(d)})"
        for m, deps in graph.items()
        for d in deps
        if layer(d) > layer(m)
    ]
    assert not upward, "\n".join(upward)


def test_only_the_loop_of_the_simulator_knows_the_controller_contract(graph):
    for module, deps in graph.items():
        if module.startswith("trackctl.sim.") and module != "trackctl.sim.loop":
            assert "trackctl.controller" not in deps, module
    users = {m for m, deps in graph.items() if any(d.startswith("trackctl.controllers") for d in deps)}
    assert users <= {"trackctl.plugins"} | {
        m for m in graph if m.startswith(("trackctl.controllers", "trackctl.bench"))
    }


#: getattr/hasattr calls that remain, each reading something other than a controller's capabilities.
ALLOWED_GETATTR = {
    "trackctl/__init__.py": 1,  # the lazy public API
    "trackctl/config.py": 2,  # dataclass fields and numpy scalars (to_plain)
    "trackctl/plugins.py": 3,  # a plug-in module's class by the name the scenario gives; the module's stamp
    "trackctl/sim/arena.py": 4,  # MjData arrays by name
    "trackctl/sim/drive.py": 1,  # DriveConfig fields by name (validation)
    "trackctl/output/progress.py": 2,  # the output stream's isatty/encoding
    "trackctl/chapter/gains.py": 4,  # argparse namespace fields
    "trackctl/scenario/trajectory.py": 2,  # trajectory dataclass fields
    "trackctl/scenario/schema.py": 1,  # SimConfig fields
    "trackctl/yamlfile.py": 2,  # YAML error marks
    "trackctl/sweep/cases.py": 1,  # numpy scalars' item()
    "trackctl/bench/loop.py": 1,  # os.sched_getaffinity
    "trackctl/bench/sweep.py": 3,  # os.sched_getaffinity; the fork server's private stop
    "controllers/partitioned.py": 3,  # its own Params fields by key
    "controllers/ik_joint.py": 1,  # its own Params fields (IKOptions)
    "controllers/cartesian_pd.py": 1,  # its own Params fields
    "controllers/cartesian_decoupled.py": 1,  # its own Params fields
}


def test_no_capability_of_a_controller_is_probed():
    """Every capability is declared in trackctl.controller.Controller: a new getattr/hasattr must be
    reviewed (and listed above with what it reads) or go."""
    counts: dict[str, int] = {}
    for folder in ("trackctl", "controllers"):
        for path in (ROOT / folder).rglob("*.py"):
            n = sum(
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("getattr", "hasattr")
                for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
            )
            if n:
                counts[str(path.relative_to(ROOT))] = n
    assert counts == ALLOWED_GETATTR


def test_no_module_outside_controllers_knows_a_controller_by_name():
    names = set(BUILTIN)
    hits = []
    for path in (ROOT / "trackctl").rglob("*.py"):
        if "bench" in path.parts:  # the benchmark's case table names its cases
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        docstrings = {
            id(node.body[0].value)
            for node in ast.walk(tree)
            if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef) and node.body
            and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)
        }  # fmt: skip
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and node.value in names and id(node) not in docstrings:
                hits.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    # the export of a bare built-in model builds a scenario that needs some controller; it is never built
    assert [h.split(":")[0] + h.split(":")[2] for h in hits] == ["trackctl/output/export.py 'pd'"], hits
