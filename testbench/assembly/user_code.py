"""A user's own class, named as ``path/to/file.py:ClassName`` or ``package.module:ClassName``.

One loader for controllers (``--ctrl``) and plants (``PLANT``): a file is imported under a
private module name (its directory on ``sys.path`` while it runs, so it may import the
files beside it), a module with ``importlib``. Each file is imported once per process (and
again when it changes), so a scenario and a run see the same class. Every failure is one
``ScenarioError`` line naming the file or module and what to do.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean

if TYPE_CHECKING:  # importlib.metadata costs 10-15 ms; only the entry points need it
    from importlib import metadata

ENTRY_POINT_GROUP = "testbench.controllers"
"""The entry-point group an installed package declares its controllers in."""

_SPEC = re.compile(r"^(?P<where>[^:]+):(?P<name>[A-Za-z_][A-Za-z0-9_.]*)$")
_FILES: dict[Path, tuple[float, ModuleType]] = {}


def is_class_spec(text: str) -> bool:
    """Whether ``text`` names a class as ``file.py:Class`` or ``module:Class``."""
    return _SPEC.match(text) is not None


def load_class(spec: str, what: str) -> type:
    """The class ``spec`` names; ``what`` (``--ctrl``, ``plant``) starts every error."""
    match = _SPEC.match(spec)
    if match is None:
        raise ScenarioError(f"{what} {spec!r}: write it as path/to/file.py:ClassName or "
                            "package.module:ClassName")
    where, name = match["where"], match["name"]
    is_file = where.endswith(".py") or "/" in where or "\\" in where
    module = _import_file(where, what) if is_file else _import_module(where, what)
    target: object = module
    for part in name.split("."):
        found = getattr(target, part, None)
        if found is None:
            classes = sorted(n for n, v in vars(module).items()
                             if isinstance(v, type) and v.__module__ == module.__name__)
            listing = f" (classes in it: {', '.join(classes)})" if classes else " (it has no class)"
            raise ScenarioError(f"{what} {spec!r}: {where} has no class {name!r}"
                                f"{did_you_mean(name, classes)}{listing}")
        target = found
    if not isinstance(target, type):
        raise ScenarioError(f"{what} {spec!r}: {name} in {where} is a "
                            f"{type(target).__name__}, not a class")
    return target


def entry_points() -> dict[str, metadata.EntryPoint]:
    """The installed controllers: entry-point name -> entry point (group ``testbench.controllers``)."""
    from importlib import metadata

    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def load_entry_point(entry: metadata.EntryPoint, what: str) -> type:
    """The class an entry point names, with the loader's one-line errors."""
    dist = getattr(entry.dist, "name", None)
    package = f" (package {dist})" if dist else ""
    if not is_class_spec(entry.value):
        raise ScenarioError(f"{what} {entry.name!r}: the entry point{package} says "
                            f"{entry.value!r}; it must be package.module:ClassName")
    try:
        return load_class(entry.value, what)
    except ScenarioError as error:
        raise ScenarioError(f"{error} (entry point {entry.name!r}{package})") from None


def _import_file(where: str, what: str) -> ModuleType:
    path = Path(where).expanduser()
    if not path.is_file():
        raise ScenarioError(f"{what} '{where}': no such file (looked in {Path.cwd()}); give "
                            "the path of a Python file and a class in it, as file.py:ClassName")
    path = path.resolve()
    mtime = path.stat().st_mtime
    cached = _FILES.get(path)
    if cached is not None and cached[0] == mtime:
        return cached[1]
    import hashlib  # OpenSSL's 2-3 ms, for your own files only

    digest = hashlib.sha1(str(path).encode()).hexdigest()[:10]
    stem = re.sub(r"\W", "_", path.stem)
    name = f"testbench_user_{stem}_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and type hints look their module up here
    sys.path.insert(0, str(path.parent))
    try:
        spec.loader.exec_module(module)
    except Exception as error:  # noqa: BLE001 - the user's file may raise anything
        del sys.modules[name]
        raise ScenarioError(f"{what} '{where}': import failed: {_described(error, path)}; "
                            "fix the file (testbench --debug shows the traceback)") from error
    finally:
        sys.path.remove(str(path.parent))
    _FILES[path] = (mtime, module)
    return module


def _import_module(where: str, what: str) -> ModuleType:
    try:
        return importlib.import_module(where)
    except ModuleNotFoundError as error:
        if error.name and where.startswith(error.name):  # the module itself, not its imports
            raise ScenarioError(f"{what} '{where}': no module {error.name!r}; install its "
                                "package or put its directory on PYTHONPATH (a file is "
                                "written path/to/file.py:ClassName)") from error
        raise ScenarioError(f"{what} '{where}': import failed: {_described(error)}; install "
                            "what it needs") from error
    except Exception as error:  # noqa: BLE001 - the user's module may raise anything
        raise ScenarioError(f"{what} '{where}': import failed: {_described(error)}; fix the "
                            "module (testbench --debug shows the traceback)") from error


def _described(error: BaseException, path: Path | None = None) -> str:
    """``NameError: ... (line 12)``: the error and, for a file, the line of it that raised."""
    text = f"{type(error).__name__}: {error}"
    if isinstance(error, SyntaxError) and error.lineno:
        return f"SyntaxError: {error.msg} (line {error.lineno})"
    if path is not None:
        import traceback  # only when your own code failed to load

        lines = [f.lineno for f in traceback.extract_tb(error.__traceback__)
                 if Path(f.filename) == path]
        if lines:
            text += f" (line {lines[-1]})"
    return text
