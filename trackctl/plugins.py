"""Controllers found by name: built-in, from a file beside the scenario, from a module, or installed.

``controller.type`` in a scenario is one of

* a registered name: a built-in (:data:`trackctl.controllers.BUILTIN`, e.g. ``pd``) or the name of an
  entry point in the group ``trackctl.controllers`` of an installed package (``trackctl list`` shows
  both); a built-in wins over an entry point of the same name;
* ``path/to/file.py:ClassName``: a class in a Python file, the path relative to the scenario file
  (``./my_law.py:MyLaw``; absolute paths too);
* ``package.module:ClassName``: a class in a module Python can import.

A plug-in is Python code: naming one in a scenario runs that code, with your permissions, when the
scenario is loaded. Run scenarios from others only if you would run their Python.

The reference is checked for its form before anything is imported. Every failure is a
:class:`~trackctl.errors.PluginError` (exit 2) naming the scenario field and the plug-in: a missing
file, an import that fails, no such class, a class that is not a :class:`~trackctl.controller.Controller`
or writes no law. :func:`build` parses the ``controller:`` mapping into the class's ``Params`` and
configures it; errors name the field (``controller.kp``), or, for a nested controller, its path
(``controller.inner.kp``).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import os
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from trackctl.errors import ConfigError, PluginError

# The controller contract (MuJoCo, NumPy), the config parser (YAML) and importlib.metadata are imported
# where they are used: `trackctl list` and `--no-plugins` need this module without them.
if TYPE_CHECKING:
    from trackctl.controller import Controller, Plant

ENTRY_POINT_GROUP = "trackctl.controllers"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_MODULE_REF = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*\Z")
_FILE_REF = re.compile(r".+\.py:[A-Za-z_]\w*\Z", re.DOTALL)
_FORMS = "a registered name (trackctl list), 'path/to/file.py:ClassName' or 'package.module:ClassName'"


@dataclass(frozen=True)
class ControllerInfo:
    """One row of ``trackctl list``."""

    name: str
    target: str  # "module:Class"
    origin: str  # "built-in" or the distribution of an entry point
    space: str = ""
    summary: str = ""


def _builtin() -> Mapping[str, str]:
    from trackctl.controllers import BUILTIN

    return BUILTIN


def entry_points() -> dict[str, tuple[str, str]]:
    """Installed plug-ins: name -> (``module:Class``, distribution)."""
    import importlib.metadata

    out: dict[str, tuple[str, str]] = {}
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else "?"
        out.setdefault(ep.name, (ep.value, dist))
    return out


def names() -> list[str]:
    """Every registered name: built-ins and installed plug-ins."""
    return sorted({*_builtin(), *entry_points()})


def _short(text: object, limit: int = 80) -> str:
    shown = repr(text)
    return shown if len(shown) <= limit else shown[: limit - 3] + "..."


def _load_file(file: Path, path: str, ref: str) -> Any:
    import hashlib

    resolved = file.resolve()
    key = hashlib.sha1(str(resolved).encode()).hexdigest()[:12]
    stem = re.sub(r"\W", "_", resolved.stem)
    module_name = f"trackctl_plugin_{stem}_{key}"
    stamp = resolved.stat().st_mtime_ns
    cached = sys.modules.get(module_name)
    if cached is not None and getattr(cached, "__trackctl_mtime__", None) == stamp:
        return cached
    spec = importlib.util.spec_from_file_location(module_name, resolved)
    if spec is None or spec.loader is None:
        raise PluginError(path, f"cannot load {resolved} as Python (from {ref!r})")
    module = importlib.util.module_from_spec(spec)
    module.__trackctl_mtime__ = stamp  # type: ignore[attr-defined]
    sys.modules[module_name] = module  # so that pickling a case (sweep workers) finds the module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[module_name]
        raise PluginError(path, f"plug-in {ref!r} failed to import: {_one_line(exc)}") from None
    return module


def _one_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0] if lines else ''}".rstrip(": ")


def _import(module_name: str, path: str, ref: str) -> Any:
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name and module_name.startswith(exc.name):
            message = f"no module {module_name!r} to import (from {ref!r}); {_FORMS}"
            raise PluginError(path, message) from None
        raise PluginError(path, f"plug-in {ref!r} failed to import: {_one_line(exc)}") from None
    except Exception as exc:
        raise PluginError(path, f"plug-in {ref!r} failed to import: {_one_line(exc)}") from None


def _check_contract(cls: object, path: str, ref: str) -> type[Controller]:
    from trackctl.controller import Controller

    if not isinstance(cls, type) or not issubclass(cls, Controller):
        raise PluginError(
            path,
            f"{ref!r} is not a controller: derive it from trackctl.controller.Controller "
            "(docs/controllers.md)",
        )
    if cls.update is Controller.update and cls.start is Controller.start:
        raise PluginError(
            path, f"{ref!r} writes no law: define update(self, state, ref, out) or start(self, run)"
        )
    params = cls.Params
    if not (dataclasses.is_dataclass(params) and params.__dataclass_params__.frozen):  # type: ignore[attr-defined]
        raise PluginError(path, f"{ref!r}: Params must be a @dataclass(frozen=True), got {params!r}")
    return cls


#: Set (to anything but "" or "0") to refuse controllers given as a file or a module by a scenario:
#: ``trackctl run --no-plugins``, for scenarios from others (a plug-in reference runs that Python code).
#: Built-ins and installed plug-ins (entry points: code the user installed) are still allowed. An
#: environment variable, so that a sweep's worker processes inherit it.
NO_PLUGINS_ENV = "TRACKCTL_NO_PLUGINS"


def plugins_refused() -> bool:
    """True when scenario-named code is refused (:data:`NO_PLUGINS_ENV`)."""
    return os.environ.get(NO_PLUGINS_ENV, "") not in ("", "0")


def resolve(ref: str, base_dir: Path | None = None, path: str = "controller.type") -> type[Controller]:
    """The controller class ``ref`` names (module docstring); ``base_dir``: the scenario file's folder
    (relative plug-in files are found there; None: the working directory). The reference's form is
    checked before anything is imported; a file or module is refused under :func:`plugins_refused`."""
    if not isinstance(ref, str) or not ref.strip():
        raise PluginError(path, f"expected {_FORMS}, got {_short(ref)}")
    builtin = _builtin()
    if ref in builtin:
        module_name, _, class_name = builtin[ref].partition(":")
        return _check_contract(getattr(_import(module_name, path, ref), class_name), path, ref)
    installed = entry_points()
    if _NAME.match(ref):
        if ref not in installed:
            raise PluginError(
                path, f"unknown controller {ref!r}; registered: {', '.join(names())}; or {_FORMS}"
            )
        target, dist = installed[ref]
        module_name, _, class_name = target.partition(":")
        module = _import(module_name, path, f"{ref} (entry point of {dist}: {target})")
    elif plugins_refused() and (_FILE_REF.match(ref) or _MODULE_REF.match(ref)):
        raise PluginError(
            path,
            f"{_short(ref)} names Python code to run (a plug-in), and plug-ins are refused here "
            f"(--no-plugins / {NO_PLUGINS_ENV}); built-in and installed controllers: {', '.join(names())}",
        )
    elif _FILE_REF.match(ref):
        file_part, _, class_name = ref.rpartition(":")
        file = Path(file_part)
        if not file.is_absolute():
            file = (base_dir if base_dir is not None else Path.cwd()) / file
        if not file.is_file():
            raise PluginError(path, f"plug-in file not found: {file} (from {ref!r})")
        module = _load_file(file, path, ref)
    elif _MODULE_REF.match(ref):
        module_name, _, class_name = ref.partition(":")
        module = _import(module_name, path, ref)
    else:
        raise PluginError(path, f"expected {_FORMS}, got {_short(ref)}")
    cls = getattr(module, class_name, None)
    if cls is None:
        from trackctl.controller import Controller

        found = sorted(
            k for k, v in vars(module).items() if isinstance(v, type) and issubclass(v, Controller)
        )
        where = ", ".join(found) if found else "none"
        raise PluginError(path, f"{ref!r}: no class {class_name!r} there (controllers there: {where})")
    return _check_contract(cls, path, ref)


def absolute(ref: str, base_dir: Path | None) -> str:
    """``ref`` with a relative plug-in file made absolute (for ``scenario.resolved.yaml``, which must
    work from the run directory); other references unchanged."""
    if ref in _builtin() or _NAME.match(ref) or not _FILE_REF.match(ref):
        return ref
    file_part, _, class_name = ref.rpartition(":")
    file = Path(file_part)
    if not file.is_absolute():
        file = (base_dir if base_dir is not None else Path.cwd()) / file
    return f"{file.resolve()}:{class_name}"


def build(
    cls: type[Controller], raw: Mapping[str, Any], plant: Plant, path: str = "controller"
) -> Controller:
    """Parse ``raw`` (the ``controller:`` mapping without ``type``) into ``cls.Params`` and configure
    ``cls`` on ``plant``; a ConfigError names the field under ``path``."""
    from trackctl.config import parse_dataclass

    try:
        params: Any = parse_dataclass(cls.Params, raw, "controller", n_joints=plant.n_joints)
        return cls(params, plant)
    except ConfigError as exc:
        field = exc.field
        if path != "controller" and (field == "controller" or field.startswith("controller.")):
            field = path + field[len("controller") :]
        raise type(exc)(field, exc.message) from None
    except Exception as exc:  # the plug-in's own code failing while it configures
        raise PluginError(join_type(path), f"{cls.name} failed to configure: {_one_line(exc)}") from None


def join_type(path: str) -> str:
    """The ``type`` field of the controller at ``path``."""
    return f"{path}.type"


def listed() -> list[tuple[str, str, str]]:
    """The names ``trackctl list`` shows, sorted: (name, ``module:Class``, origin) of the built-ins
    (origin ``built-in``) and of the installed plug-ins not shadowing one (origin: their package)."""
    builtin = _builtin()
    rows = [(name, target, "built-in") for name, target in builtin.items()]
    rows += [(name, target, dist) for name, (target, dist) in entry_points().items() if name not in builtin]
    return sorted(rows)


def imported_info(name: str, target: str, origin: str) -> ControllerInfo:
    """One row of ``trackctl list`` from the imported class (its space and its docstring's first line),
    or the reason it cannot be loaded."""
    try:
        cls = resolve(name)
    except ConfigError as exc:
        return ControllerInfo(name, target, origin, "", f"(cannot load: {exc.message})")
    summary = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
    return ControllerInfo(name, target, origin, cls.space, summary)


def available() -> list[ControllerInfo]:
    """Built-in and installed controllers with their space and summary (``trackctl list``)."""
    return [imported_info(*row) for row in listed()]
