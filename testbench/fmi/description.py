"""Reading, checking and describing an FMU file, before anything is extracted or loaded.

``read_fmu`` opens a file's model description (a one-line ModelError when it is not a usable
FMU), ``check_binary`` asks for a binary of an interface for this platform, and the
variable checks resolve a plant's signals and parameters to the FMU's variables with the
messages the scenario author sees. ``describe_fmu`` is ``testbench inspect``'s summary.
"""

from __future__ import annotations

import contextlib
import math
import os
import pickle
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import fmpy
from fmpy import read_model_description

from testbench.core.errors import ModelError, ScenarioError
from testbench.core.suggest import did_you_mean

REAL_TYPES = ("Real", "Float64")
"""The FMI 2 and FMI 3 names of a double."""

ARCHIVE_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError)
"""What a damaged archive shows up as, depending on where the damage is."""


@dataclass(frozen=True)
class FmuFile:
    """What is known about an FMU file before it is extracted."""

    path: Path
    description: Any
    """fmpy ModelDescription."""
    names: tuple[str, ...]
    """Entries of the zip archive."""

    @property
    def fmi_major(self) -> int:
        return int(self.description.fmiVersion.split(".")[0])

    @property
    def has_sources(self) -> bool:
        return any(n.startswith("sources/") and n.endswith((".c", ".cpp")) for n in self.names)

    def binary_platforms(self) -> list[str]:
        """Folders under ``binaries/`` that hold a file."""
        found = {n.split("/")[1] for n in self.names
                 if n.startswith("binaries/") and n.count("/") >= 2 and not n.endswith("/")}
        return sorted(found)


def one_line(error: BaseException) -> str:
    """The first line of an exception's text (fmpy and zlib messages may span lines)."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _not_a_zip(path: Path) -> ModelError:
    """Why a file that is not a zip archive is not an FMU."""
    try:
        with open(path, "rb") as handle:
            zip_magic = handle.read(4) == b"PK\x03\x04"
    except OSError as error:
        return ModelError(f"{path}: cannot read the file: {error.strerror}")
    if zip_magic:  # a zip that lost its end (an interrupted download or copy)
        return ModelError(f"{path}: damaged FMU: the zip archive is truncated or corrupted; "
                          f"copy, download or export the FMU again")
    return ModelError(f"{path}: not an FMU (an FMU is a zip archive with "
                      f"modelDescription.xml); check the path, or export the model as an FMU")


def _archive(path: Path) -> tuple[tuple[str, ...], bytes]:
    """The entries of the archive and its modelDescription.xml."""
    try:
        with zipfile.ZipFile(path) as zf:
            names = tuple(zf.namelist())
            if "modelDescription.xml" not in names:
                raise ModelError(f"{path}: not an FMU: the archive has no modelDescription.xml; "
                                 f"export the model as an FMU again")
            return names, zf.read("modelDescription.xml")
    except OSError as error:
        raise ModelError(f"{path}: cannot read the file: {error.strerror or error}") from None
    except ARCHIVE_ERRORS as error:
        raise ModelError(f"{path}: damaged FMU: cannot read modelDescription.xml from the zip "
                         f"archive ({one_line(error)}); copy, download or export the FMU "
                         f"again") from None


_READ: dict[tuple, tuple[Any, tuple[str, ...]]] = {}
"""Parsed model descriptions by path and stat (inode, mtime, ctime, size): a run reads its
FMU two to four times (roles, plant, controller checks), a sweep worker once per point;
each parse is 1-5 ms."""


def _memo_key(path: Path) -> tuple | None:
    try:
        stat = path.stat()
    except OSError:
        return None
    return str(path.resolve()), stat.st_ino, stat.st_mtime_ns, stat.st_ctime_ns, stat.st_size


def read_fmu(path: str | Path) -> FmuFile:
    """Open an FMU's model description; one-line ModelError when it is not a usable FMU file.
    An unchanged file (same path and stat) is parsed once per process."""
    path = Path(path)
    key = _memo_key(path)
    if key in _READ:
        description, names = _READ[key]
        return FmuFile(path, description, names)
    info = _read_fmu(path)
    if key is not None:  # _read_fmu raised for anything but a readable FMU
        if len(_READ) >= 64:
            _READ.clear()
        _READ[key] = (info.description, info.names)
    return info


def read_fmu_kept(path: Path, store: Path) -> FmuFile:
    """``read_fmu`` of an FMU only this program writes (a built-in model's cached build),
    its parsed description kept in ``store`` for the next process: a run's start then needs
    neither the zip nor the XML parsers (lxml alone is 10 ms). ``store`` is used only while
    the FMU's stat and fmpy's version are those it was written for."""
    key = _memo_key(path)
    if key is not None and key not in _READ:
        with contextlib.suppress(OSError, EOFError, pickle.UnpicklingError, AttributeError,
                                 ImportError, TypeError, ValueError):
            stamp, description, names = pickle.loads(store.read_bytes())
            if stamp == (key[1:], fmpy.__version__):
                _READ[key] = (description, names)
    if key in _READ:
        return FmuFile(path, *_READ[key])
    info = read_fmu(path)
    temporary = store.with_name(f".{store.name}.{os.getpid()}")
    with contextlib.suppress(OSError, pickle.PicklingError, TypeError, AttributeError):
        temporary.write_bytes(pickle.dumps(((key[1:], fmpy.__version__), info.description,
                                            info.names)))
        os.replace(temporary, store)  # atomic: several sweep workers may write it at once
    return info


def _read_fmu(path: Path) -> FmuFile:
    import xml.etree.ElementTree as ET  # not loaded by a run whose description is kept

    if path.is_dir():
        raise ModelError(f"{path}: is a directory, not an FMU file; give the path of the .fmu "
                         f"(zip) file")
    if not path.is_file():
        raise ModelError(f"{path}: no such FMU file")
    if not zipfile.is_zipfile(path):
        raise _not_a_zip(path) from None
    names, xml = _archive(path)
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as error:
        raise ModelError(f"{path}: modelDescription.xml is not valid XML: {error}; fix the "
                         f"file or export the FMU again") from None
    version = root.get("fmiVersion", "")
    if version != "2.0" and not version.startswith("3."):
        raise ModelError(f"{path}: FMI version {version or '(missing)'} is not supported; use an "
                         f"FMI 2.0 or 3.0 FMU")
    try:
        description = read_model_description(str(path), validate=False)
    except Exception as error:  # fmpy raises plain Exception for malformed descriptions
        raise ModelError(f"{path}: cannot read modelDescription.xml: {one_line(error)}; fix "
                         f"the file or export the FMU again") from None
    return FmuFile(path, description, names)


def library_entry(info: FmuFile, part: str = "coSimulation") -> str:
    """The archive entry of the shared library of interface ``part`` (``"coSimulation"`` or
    ``"modelExchange"``, as fmpy's ModelDescription names them) for this platform."""
    platform = fmpy.platform if info.fmi_major < 3 else fmpy.platform_tuple
    identifier = getattr(info.description, part).modelIdentifier
    return f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"


def check_binary(info: FmuFile, part: str) -> None:
    """A binary of interface ``part`` for this platform, or a one-line ModelError."""
    entry = library_entry(info, part)
    if entry not in info.names:
        have = ", ".join(info.binary_platforms()) or "none"
        hint = (f"it carries C sources: build one with `testbench fmu build {info.path}`"
                if info.has_sources else "and it carries no sources to build one from: "
                "export the FMU for this platform or with its C sources")
        raise ModelError(f"{info.path}: no binary for this platform ({entry} missing; binaries "
                         f"for: {have}); {hint}")


# --- signals and parameters ------------------------------------------------------------------

NO_INPUTS_HINT = "run it open loop with --ctrl none, which records its outputs"
"""What to do with an FMU that has no inputs: no controller can steer it."""


def own_signals(info: FmuFile) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """An FMU with no inputs (a free-running model, as VanDerPol of the Reference FMUs) runs
    as it is: no inputs and its own scalar Real outputs. None for an FMU with inputs."""
    variables = info.description.modelVariables
    if any(v.causality == "input" for v in variables):
        return None
    return (), tuple(v.name for v in variables if v.causality == "output"
                     and v.type in REAL_TYPES and not getattr(v, "dimensions", None))

class FmuVariables:
    """An FMU's variables by name, and the checks that resolve a plant's signals (through
    its ``mapping``: signal -> variable) and parameters to them; ``label`` starts every
    message."""

    def __init__(self, info: FmuFile, label: str, mapping: Mapping[str, str]) -> None:
        self.by_name = {v.name: v for v in info.description.modelVariables}
        self.label = label
        self.mapping = mapping
        self._real = "Float64" if info.fmi_major >= 3 else "Real"

    def _suggest(self, name: str, causalities: tuple[str, ...]) -> str:
        """A close name among the variables of the wanted causality, else their list."""
        pool = [v.name for v in self.by_name.values()
                if v.causality in causalities and v.name != name]
        hint = did_you_mean(name, pool)
        if hint or not pool:
            return hint
        shown = ", ".join(pool[:8]) + (", ..." if len(pool) > 8 else "")
        return f" (FMU variables with causality {'/'.join(causalities)}: {shown})"

    def signal(self, signal: str, role: str) -> Any:
        """The variable of ``role`` (``"input"`` / ``"output"``) signal ``signal``."""
        label, name = self.label, self.mapping.get(signal, signal)
        allowed = ("input",) if role == "input" else ("output", "local")
        variable = self.by_name.get(name)
        if role == "input" and not any(v.causality == "input" for v in self.by_name.values()):
            raise ScenarioError(f"{label}: the FMU has no inputs, so nothing can feed input "
                                f"signal {signal!r}; {NO_INPUTS_HINT}")
        if variable is None:
            if signal in self.mapping:
                raise ScenarioError(
                    f"{label}: {role} signal {signal!r} is mapped to FMU variable "
                    f"{name!r}, which does not exist{self._suggest(name, allowed)}")
            raise ScenarioError(
                f"{label}: no FMU variable {name!r} for {role} signal {signal!r}"
                f"{self._suggest(name, allowed)}; map the signal to the FMU's variable "
                f"(plant.map.{signal} = \"<variable>\")")
        if variable.causality not in allowed:
            need = "causality 'input'" if role == "input" else "causality 'output' or 'local'"
            raise ModelError(
                f"{label}: FMU variable {name!r} (for {role} signal {signal!r}) has "
                f"causality {variable.causality!r}; an {role} needs {need}"
                f"{self._suggest(name, allowed)}: map the signal to such a variable "
                f"(plant.map.{signal} = \"<variable>\")")
        if variable.type not in REAL_TYPES:
            raise ModelError(
                f"{label}: FMU variable {name!r} (for {role} signal {signal!r}) has "
                f"type {variable.type}; signals must be {self._real}: "
                f"map the signal to one (plant.map.{signal} = \"<variable>\")")
        if getattr(variable, "shape", None) or getattr(variable, "dimensions", None):
            raise ModelError(f"{label}: FMU variable {name!r} is an array; signals "
                             f"must be scalars")
        return variable

    def parameter(self, name: str, value: float) -> Any:
        """The variable of parameter ``name`` (or of a start value that may be set, see
        ``settable_start``), checked to take ``value``."""
        variable = self.by_name.get(name)
        if variable is None:
            known = [v.name for v in self.by_name.values() if v.causality == "parameter"]
            raise ScenarioError(
                f"{self.label}: unknown parameter {name!r}{did_you_mean(name, known)}; "
                f"parameters of this FMU: {', '.join(known) or 'none'}")
        if not settable_start(variable):
            raise ScenarioError(
                f"{self.label}: {name!r} is not a parameter (causality {variable.causality!r}); "
                f"only variables with causality 'parameter' can be set"
                f"{self._suggest(name, ('parameter',))}")
        if variable.type not in (*REAL_TYPES, "Integer", "Int32", "Boolean"):
            raise ModelError(f"{self.label}: parameter {name!r} has type {variable.type}, which "
                             f"cannot be set from a number")
        if variable.type not in REAL_TYPES and not (math.isfinite(value) and value == int(value)):
            raise ScenarioError(f"{self.label}: parameter {name!r} is {variable.type}; "
                                f"{value!r} is not a whole number")
        return variable


def settable_start(variable: Any) -> bool:
    """A parameter, or a variable whose start value may be set before initialization (FMI 2
    and 3: ``initial`` "exact" or "approx", not an input, not a constant): what a plant's
    parameters may name, e.g. the start of a state output ``pos_y``."""
    if variable.causality == "parameter":
        return True
    return (variable.causality in ("output", "local") and variable.variability != "constant"
            and variable.initial in ("exact", "approx"))


# --- `testbench inspect` ---------------------------------------------------------------------

def _interfaces(md: Any) -> list[str]:
    found = []
    if md.coSimulation is not None:
        found.append(f"Co-Simulation (modelIdentifier {md.coSimulation.modelIdentifier})")
    if md.modelExchange is not None:
        found.append(f"Model Exchange (modelIdentifier {md.modelExchange.modelIdentifier}; "
                     f"{md.numberOfContinuousStates} states, "
                     f"{md.numberOfEventIndicators} event indicators)")
    if md.scheduledExecution is not None:
        found.append("Scheduled Execution (not supported)")
    return found


def _variable_table(md: Any) -> list[str]:
    rows = [("name", "causality", "variability", "type", "start", "unit", "description")]
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        rows.append((v.name, v.causality or "", v.variability or "", v.type or "",
                     "" if v.start is None else str(v.start), unit or "", v.description or ""))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    lines = [f"  variables ({len(md.modelVariables)})"]
    for row in rows:
        cells = [c.ljust(w) for c, w in zip(row[:-1], widths)]
        lines.append(("    " + "  ".join(cells) + "  " + row[-1]).rstrip())
    return lines


def _default_experiment(de: Any) -> str:
    """The DefaultExperiment attributes the FMU gives ("start 0, stop 10"), absent ones
    left out; "" without any."""
    if de is None:
        return ""
    given = [(word, getattr(de, attribute, None)) for word, attribute in
             (("start", "startTime"), ("stop", "stopTime"), ("step", "stepSize"),
              ("tolerance", "tolerance"))]
    return ", ".join(f"{word} {value}" for word, value in given if value not in (None, ""))


def describe_fmu(path: str | Path) -> str:
    """Human-readable summary: version, model, interfaces, binaries, sources, variables."""
    info = read_fmu(path)
    md = info.description
    here = fmpy.platform if info.fmi_major < 3 else fmpy.platform_tuple
    platforms = info.binary_platforms()
    binaries = ", ".join(platforms) if platforms else "none"
    usable = "yes" if md.coSimulation is not None and library_entry(info) in info.names else "no"
    source_files = sorted(n[len("sources/"):] for n in info.names
                          if n.startswith("sources/") and not n.endswith("/"))
    sources = (f"yes ({', '.join(source_files)})" if info.has_sources else "no")
    lines = [
        f"{info.path}",
        f"  FMI version   {md.fmiVersion}",
        f"  model name    {md.modelName}",
    ]
    if md.description:
        lines.append(f"  description   {md.description}")
    lines += [
        f"  interfaces    {'; '.join(_interfaces(md)) or 'none'}",
        f"  binaries      {binaries} (this platform, {here}: {usable})",
        f"  sources       {sources}",
    ]
    experiment = _default_experiment(md.defaultExperiment)
    if experiment:
        lines.append(f"  default exp.  {experiment}")
    return "\n".join(lines + _variable_table(md))
