"""What trackctl's registries hold, read from the files that define them instead of importing those.

The command line declares and lists names whose modules import MuJoCo and NumPy (half a second, more
than the rest of ``--help`` or ``trackctl list``): the integrators a scenario may name
(:data:`trackctl.scenario.build.INTEGRATORS`), the built-in models (:mod:`trackctl.models`), the
shipped scenarios, each built-in controller's space and summary. Each is read here from its one
definition: the source is parsed (:mod:`ast`), not run (only the parent packages are imported, to
find it). A definition in another form than the one read here (a dict literal with string keys; a
class with its docstring, ``space = "..."`` in its body or inherited along single bases) is imported
instead: a change there can make these reads slower, never different (``tests/test_cli_imports.py``
compares each with the imported value).
"""

from __future__ import annotations

import ast
import functools
import importlib.util
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from trackctl.plugins import ControllerInfo


@functools.cache
def _source(module: str) -> ast.Module | None:
    """The parsed source of ``module``, found without running it; None without a readable .py."""
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    try:
        return ast.parse(Path(spec.origin).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError):
        return None


class _Unreadable(Exception):
    """A definition in another form than the ones read here: import it instead."""


def _binding(body: list[ast.stmt], name: str) -> ast.expr | None:
    """The value of the one statement ``name = ...`` / ``name: T = ...`` of ``body`` (None: there is
    none); :class:`_Unreadable` if another statement (outside function bodies) mentions ``name``."""
    value = None
    for node in body:
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        target, assigned = None, None
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target, assigned = node.targets[0], node.value
        elif isinstance(node, ast.AnnAssign):
            target, assigned = node.target, node.value
        if isinstance(target, ast.Name) and target.id == name:
            if value is not None or assigned is None:
                raise _Unreadable(name)
            value = assigned
        elif any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(node)):
            raise _Unreadable(name)
    return value


def _dict_keys(module: str, name: str) -> tuple[str, ...] | None:
    """The keys of ``module.name``, a dict literal with string keys (None if it is not one)."""
    tree = _source(module)
    try:
        value = None if tree is None else _binding(tree.body, name)
    except _Unreadable:
        return None
    if not isinstance(value, ast.Dict):
        return None
    keys = tuple(k.value for k in value.keys if isinstance(k, ast.Constant) and isinstance(k.value, str))
    return keys if len(keys) == len(value.keys) else None


def integrator_names() -> tuple[str, ...]:
    """The MuJoCo integrators a scenario's ``sim.integrator`` may name, in their order there (the keys
    of :data:`trackctl.scenario.build.INTEGRATORS`)."""
    keys = _dict_keys("trackctl.scenario.build", "INTEGRATORS")
    if keys is None:
        from trackctl.scenario.build import INTEGRATORS

        keys = tuple(INTEGRATORS)
    return keys


def model_names() -> list[str]:
    """:func:`trackctl.models.names`: the built-in models (the keys of its ``_REGISTRY``), sorted."""
    keys = _dict_keys("trackctl.models", "_REGISTRY")
    if keys is None:
        from trackctl import models

        return models.names()
    return sorted(keys)


def scenario_names() -> list[str]:
    """The shipped scenarios (the YAML files of the package ``trackctl.scenarios``, where
    :func:`trackctl.scenario.schema.builtin_scenarios_dir` finds them), sorted."""
    import trackctl.scenarios

    return sorted(p.stem for p in Path(trackctl.scenarios.__file__).parent.glob("*.yaml"))


def _class(module: str, name: str) -> ast.ClassDef:
    """The class statement ``class name`` of ``module`` (one, undecorated, without keywords)."""
    tree = _source(module)
    found = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == name] if tree else []
    if len(found) != 1 or found[0].decorator_list or found[0].keywords:
        raise _Unreadable(f"{module}:{name}")
    return found[0]


def _class_constant(module: str, name: str, attribute: str, depth: int = 0) -> str:
    """``attribute`` of the class ``module:name``: a string constant in its body or, if it has none,
    its single base's (a class of the same module or one imported by ``from M import Base``)."""
    cls = _class(module, name)
    value = _binding(cls.body, attribute)
    if value is not None:
        if isinstance(value, ast.Constant) and isinstance(value.value, str):
            return value.value
        raise _Unreadable(attribute)
    if depth > 8 or len(cls.bases) != 1 or not isinstance(cls.bases[0], ast.Name):
        raise _Unreadable(f"{module}:{name}")
    base = cls.bases[0].id
    tree = _source(module)
    assert tree is not None  # _class found it
    if any(isinstance(n, ast.ClassDef) and n.name == base for n in tree.body):
        return _class_constant(module, base, attribute, depth + 1)
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            for alias in node.names:
                if (alias.asname or alias.name) == base:
                    return _class_constant(node.module, alias.name, attribute, depth + 1)
    raise _Unreadable(f"{module}:{base}")


def _static_row(target: str) -> tuple[str, str] | None:
    """(space, summary) of the controller class ``module:Class``, read from its source (None: import
    it)."""
    module, _, name = target.partition(":")
    try:
        space = _class_constant(module, name, "space")
        doc = ast.get_docstring(_class(module, name), clean=False)
    except _Unreadable:
        return None
    if not doc:
        return space, ""
    lines = doc.strip().splitlines()
    return (space, lines[0]) if lines else None


def controllers() -> list[ControllerInfo]:
    """:func:`trackctl.plugins.available` (the rows of ``trackctl list``), the built-ins read from their
    source; installed plug-ins, and a built-in not in the form read here, imported as there."""
    from trackctl import plugins
    from trackctl.plugins import ControllerInfo

    out = []
    for name, target, origin in plugins.listed():
        static = _static_row(target) if origin == "built-in" else None
        out.append(
            ControllerInfo(name, target, origin, *static)
            if static is not None
            else plugins.imported_info(name, target, origin)
        )
    return out
