"""SSP 1.0 files (System Structure and Parameterization) as a system description.

An .ssp is a zip with ``SystemStructure.ssd`` and the FMUs under ``resources/``. Reading
(with ``fmpy.ssp.ssd.read_ssd``, schema-validated) gives the same ``SystemSpec`` as a
scenario's ``[system]`` table:

- each ``ssd:Component`` (an FMU) is a component with model = the extracted FMU; the
  component named ``plant`` is the ego plant instead (the scenario's plant.model and its
  parameters are replaced);
- each ``ssd:Connection`` is a connection; one that starts at a connector of the system
  itself (no ``startElement``; the system's inputs) comes from the run's blocks:
  ``controller.<connector>``. Direction follows the connector kinds, as SSP says, not the
  start/end names; connections to the system's own outputs are dropped (every signal is on
  the bus anyway); linear transformations are refused (not supported);
- ``ssd:ParameterBindings`` (inline ``ssd:ParameterValues`` or an ``.ssv`` file, optionally
  with a ``prefix``) become the component's parameters (Real, Integer and Boolean values);
- a testbench annotation (type ``org.testbench.component``) carries what SSP 1.0 has no
  element for: the component's period and its ``signals`` renames.

``write_ssp`` packs a scenario's ego plant and system, with the built FMUs inside, so the
same run can be made from the TOML scenario or from the .ssp (``ssp_scenario``).
"""

from __future__ import annotations

import dataclasses
import math
import shutil
import tempfile
import weakref
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from models import BUILTIN_MODELS
from testbench.config.system import LEAD_MODELS, Component, Connection, SystemSpec, lead_defaults
from testbench.core.errors import ModelError, ScenarioError
from testbench.fmi.build import cached_fmu
from testbench.fmi.description import read_fmu

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
TB_NS = "https://testbench.invalid/ssp/annotations"
ANNOTATION = "org.testbench.component"
EGO = "plant"

for _prefix, _uri in (*NS.items(), ("tb", TB_NS)):
    ET.register_namespace(_prefix, _uri)


@dataclass
class SspSystem:
    """What an .ssp describes, its FMUs extracted to ``directory`` (kept while referenced)."""

    system: SystemSpec
    plant_model: str | None = None
    """The ego plant's extracted FMU, if the SSP has a component named 'plant'."""
    plant_parameters: dict[str, float] = field(default_factory=dict)
    plant_period: float | None = None
    directory: Path | None = None

    def apply(self, scenario: Any) -> Any:
        """``scenario`` with its ego plant taken from the SSP (if it has one)."""
        if self.plant_model is None:
            return dataclasses.replace(scenario, system=self.system)
        plant = dataclasses.replace(scenario.plant, model=self.plant_model,
                                    parameters=dict(self.plant_parameters))
        if self.plant_period is not None:
            plant.period = self.plant_period
        return dataclasses.replace(scenario, plant=plant, system=self.system)


# --- reading ---------------------------------------------------------------------------------

def _value(parameter: Any, where: str) -> float:
    text = parameter.value
    if parameter.type == "Boolean":
        return 1.0 if str(text).lower() in ("true", "1") else 0.0
    if parameter.type not in ("Real", "Integer"):
        raise ScenarioError(f"{where}: parameter {parameter.name!r} is {parameter.type}; only "
                            f"Real, Integer and Boolean parameters can be set")
    try:
        return float(text)
    except (TypeError, ValueError):
        raise ScenarioError(f"{where}: parameter {parameter.name!r} = {text!r} is not a "
                            f"number") from None


def _annotations(path: Path) -> dict[str, dict[str, str]]:
    """Component name -> attributes of its testbench annotation (period, signal.<var>)."""
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    found = {}
    for c in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        for a in c.iterfind("ssd:Annotations/ssc:Annotation", NS):
            if a.get("type") == ANNOTATION:
                item = a.find(f"{{{TB_NS}}}Component")
                if item is not None:
                    found[c.get("name", "")] = dict(item.attrib)
    return found


def read_ssp(path: str | Path, directory: str | Path | None = None) -> SspSystem:
    """Read an .ssp into the system description the scenario's [system] table gives.

    The FMUs are extracted to ``directory`` (default: a temporary directory removed when
    the returned object is collected). Errors are one line naming the file and the element.
    """
    path = Path(path)
    source = str(path)
    ssd, names = _read_ssd(path, source)
    extra = _annotations(path)
    directory, owned = _extraction_directory(directory)
    top = ssd.system
    system = SystemSpec(source=source)
    result = SspSystem(system, directory=directory)
    if owned:
        weakref.finalize(result, shutil.rmtree, directory, True)
    kinds: dict[tuple[str | None, str], str] = {(None, c.name): c.kind for c in top.connectors}
    with zipfile.ZipFile(path) as zf:
        for element in top.elements:
            where = _check_element(element, names, source)
            target = directory / f"{element.name}.fmu"
            with zf.open(str(element.source or "")) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst)
            for c in element.connectors:
                kinds[(element.name, c.name)] = c.kind
            parameters = _bound_parameters(element, where)
            note = extra.get(element.name, {})
            period = float(note["period"]) if "period" in note else None
            signals = {k[len("signal."):]: v for k, v in note.items() if k.startswith("signal.")}
            if element.name == EGO:
                result.plant_model = str(target)
                result.plant_parameters = parameters
                result.plant_period = period
                continue
            system.components.append(Component(element.name, str(target), period, parameters,
                                               signals=signals))
    system.connections.extend(_connections(top.connections, kinds, source))
    return result


def _read_ssd(path: Path, source: str) -> tuple[Any, set[str]]:
    """The schema-validated SystemStructure.ssd of the archive, and the archive's entries."""
    from fmpy.ssp.ssd import read_ssd  # deferred: lxml and the SSP schemas load only for SSPs

    if not path.is_file():
        raise ScenarioError(f"{source}: no such SSP file")
    if not zipfile.is_zipfile(path):
        raise ScenarioError(f"{source}: not an SSP file (a zip archive with SystemStructure.ssd)")
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    if "SystemStructure.ssd" not in names:
        raise ScenarioError(f"{source}: the archive has no SystemStructure.ssd")
    try:
        return read_ssd(str(path), validate=True), names
    except Exception as error:  # fmpy raises plain Exception for schema violations
        lines = [line.strip() for line in str(error).splitlines() if line.strip()]
        first = next((line for line in lines if line.startswith("ERROR")),
                     lines[0] if lines else type(error).__name__)
        raise ScenarioError(f"{source}: SystemStructure.ssd is not valid SSP 1.0: {first}") from None


def _extraction_directory(directory: str | Path | None) -> tuple[Path, bool]:
    """Where the FMUs go, and whether it is a temporary directory of our own."""
    if directory is None:
        return Path(tempfile.mkdtemp(prefix="testbench-ssp-")), True
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return directory, False


def _check_element(element: Any, names: set[str], source: str) -> str:
    """An FMU component whose file is in the archive; returns the name for its errors."""
    if element.__class__.__name__ != "Component":
        raise ScenarioError(f"{source}: element {element.name!r} is a "
                            f"{element.__class__.__name__}; only FMU components are "
                            f"supported (no nested systems or signal dictionaries)")
    where = f"{source}: component '{element.name}'"
    if element.type not in (None, "application/x-fmu-sharedlibrary"):
        raise ScenarioError(f"{where}: type {element.type!r}; only FMUs are supported")
    entry = str(element.source or "")
    if entry not in names:
        resources = ', '.join(sorted(n for n in names if n.startswith('resources/'))) or 'none'
        raise ScenarioError(f"{where}: source {entry!r} is not in the archive "
                            f"(resources: {resources})")
    return where


def _bound_parameters(element: Any, where: str) -> dict[str, float]:
    """The component's ParameterBindings as FMU parameter name -> value."""
    parameters: dict[str, float] = {}
    for binding in element.parameterBindings:
        if binding.parameterMapping:
            raise ScenarioError(f"{where}: parameter mappings (ssm) are not supported; "
                                f"bind the parameters by their FMU names")
        prefix = binding.prefix or ""
        for parameter_set in binding.parameterValues:
            for p in parameter_set.parameters:
                name = p.name[len(prefix):] if prefix and p.name.startswith(prefix) else p.name
                parameters[name] = _value(p, where)
    return parameters


def _connections(connections: Any, kinds: dict[tuple[str | None, str], str], source: str
                 ) -> list[Connection]:
    """The system's connections, directed by the connector kinds; those to the system's own
    outputs are dropped, linear transformations refused."""
    found = []
    for conn in connections:
        if getattr(conn, "linearTransformation", None) is not None:
            raise ScenarioError(f"{source}: connection {conn.startElement}.{conn.startConnector}"
                                f" -> {conn.endElement}.{conn.endConnector}: linear "
                                f"transformations are not supported")
        start = (conn.startElement, conn.startConnector)
        end = (conn.endElement, conn.endConnector)
        if not _is_source(start, kinds) and _is_source(end, kinds):
            start, end = end, start
        if end[0] is None:
            continue  # to the system's own output: the signal is on the bus already
        writer = "controller" if start[0] is None else start[0]
        found.append(Connection(f"{writer}.{start[1]}", f"{end[0]}.{end[1]}"))
    return found


def _is_source(end: tuple[str | None, str], kinds: dict[tuple[str | None, str], str]) -> bool:
    kind = kinds.get(end)
    return kind in ("input", "parameter") if end[0] is None else kind in ("output",
                                                                          "calculatedParameter")


def ssp_scenario(scenario: Any, path: str | Path) -> tuple[Any, SspSystem]:
    """(scenario with the SSP's ego plant and system, the SspSystem to keep alive: its
    directory holds the extracted FMUs until the run ends)."""
    ssp = read_ssp(path)
    return ssp.apply(scenario), ssp


# --- writing ---------------------------------------------------------------------------------

def _fmu_file(model: str, fmi_version: int, where: str) -> Path:
    spec = BUILTIN_MODELS.get(model)
    if spec is None:
        path = Path(model)
        if not path.is_file():
            raise ScenarioError(f"{where}: model {model!r}: no such FMU file")
        return path
    if not spec.has_fmu:
        raise ScenarioError(f"{where}: model {model!r} is Python-only; an SSP holds FMUs")
    return Path(cached_fmu(model, fmi_version))


def _text(value: float) -> str:
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(float(value))


def _sub(parent: ET.Element, tag: str, **attrib: str) -> ET.Element:
    prefix, _, name = tag.partition(":")
    uri = TB_NS if prefix == "tb" else NS[prefix]
    return ET.SubElement(parent, f"{{{uri}}}{name}", attrib)


def _model_io(fmu: Path) -> tuple[dict[str, str], list[str]]:
    """Variable name -> 'input'/'output' of an FMU's scalar Reals, and its parameters."""
    md = read_fmu(fmu).description
    io = {v.name: v.causality for v in md.modelVariables
          if v.causality in ("input", "output") and v.type in ("Real", "Float64")}
    return io, [v.name for v in md.modelVariables if v.causality == "parameter"]


@dataclass
class _Entry:
    """One FMU of the SSP to write: the ego plant or a component."""

    name: str
    fmu: Path
    parameters: dict[str, float]
    period: float | None
    signals: dict[str, str]


SsdConnection = tuple[str | None, str, str, str]
"""(start element or None for a system input, its connector, end element, its connector)."""


def write_ssp(scenario: Any, system: SystemSpec, path: str | Path, name: str | None = None
              ) -> Path:
    """Pack the ego plant (component 'plant') and the system's components into an .ssp.

    Built-in models are built (cached) for the scenario's FMI version and copied into
    ``resources/``; parameters go inline as ParameterValues; periods and signal renames as a
    testbench annotation. Connections from blocks (``controller.x``, ``<block>.x``) start at a
    system input connector of that signal's name.
    """
    path = Path(path)
    entries = [_ego_entry(scenario), *_component_entries(scenario, system)]
    root = ET.Element(f"{{{NS['ssd']}}}SystemStructureDescription",
                      {"version": "1.0", "name": name or scenario.name,
                       "generationTool": "testbench"})
    top = _sub(root, "ssd:System", name=name or scenario.name)
    io = {e.name: _model_io(e.fmu) for e in entries}
    system_inputs, connections = _ssd_connections(system, io)
    if system_inputs:
        connectors = _sub(top, "ssd:Connectors")
        for s in system_inputs:
            _sub(_sub(connectors, "ssd:Connector", name=s, kind="input"), "ssc:Real")
    elements = _sub(top, "ssd:Elements")
    for entry in entries:
        _component_element(elements, entry, io[entry.name][0])
    if connections:
        block = _sub(top, "ssd:Connections")
        for start, s_var, end, e_var in connections:
            attrib = {"startConnector": s_var, "endElement": end, "endConnector": e_var}
            if start is not None:
                attrib["startElement"] = start
            _sub(block, "ssd:Connection", **attrib)
    ET.indent(root)
    _write_archive(path, ET.tostring(root, encoding="utf-8", xml_declaration=True), entries)
    return path


def _ego_entry(scenario: Any) -> _Entry:
    """The ego plant as component 'plant': an FMU without actuator or map."""
    plant = scenario.plant
    if plant.implementation != "fmu" or plant.actuator is not None:
        raise ScenarioError(f"{scenario.source}: an SSP holds FMUs: the ego plant must be an "
                            f"FMU without [plant.actuator] (use a steering-actuator component)")
    if plant.map:
        raise ScenarioError(f"{scenario.source}: plant.map is not carried into an SSP; "
                            f"connect to the FMU's own variable names")
    spec = BUILTIN_MODELS.get(plant.model)
    parameters = {k: v for k, v in plant.parameters.items()
                  if spec is None or k not in spec.ignored_parameters}
    return _Entry(EGO, _fmu_file(plant.model, plant.fmi_version, f"{scenario.source}: plant"),
                  parameters, plant.period, {})


def _component_entries(scenario: Any, system: SystemSpec) -> list[_Entry]:
    """The system's components, each an FMU (built-in models built for their FMI version)."""
    entries = []
    for c in system.components:
        where = f"{system.source}: component '{c.name}'"
        if c.implementation != "fmu":
            raise ScenarioError(f"{where}: implementation {c.implementation!r}; an SSP holds "
                                f"FMUs")
        parameters = dict(c.parameters)
        if c.model in LEAD_MODELS:
            parameters = {**lead_defaults(scenario), **parameters}
        fmu = _fmu_file(c.model, c.fmi_version or scenario.plant.fmi_version, where)
        entries.append(_Entry(c.name, fmu, parameters, c.period, dict(c.signals)))
    return entries


def _ssd_connections(system: SystemSpec, io: dict[str, tuple[dict[str, str], list[str]]]
                     ) -> tuple[list[str], list[SsdConnection]]:
    """The system input connectors (signals from blocks) and the connections."""
    system_inputs: list[str] = []
    connections: list[SsdConnection] = []
    for conn in system.connections:
        w, _, w_var = conn.source.partition(".")
        r, _, r_var = conn.target.partition(".")
        start = w if w in io else None
        if start is None and w_var not in system_inputs:
            system_inputs.append(w_var)
        if r not in io:
            raise ScenarioError(f"{system.source}: connection {conn}: {r!r} is not an FMU of "
                                f"the system; an SSP connects FMUs")
        connections.append((start, w_var, r, r_var))
    return system_inputs, connections


def _component_element(elements: ET.Element, entry: _Entry, variables: dict[str, str]) -> None:
    """An ssd:Component with its connectors, parameter values and testbench annotation."""
    n = entry.name
    component = _sub(elements, "ssd:Component", name=n, source=f"resources/{n}.fmu")
    # every input and output: a reader sees the component's whole interface
    if variables:
        connectors = _sub(component, "ssd:Connectors")
        for v, kind in variables.items():
            _sub(_sub(connectors, "ssd:Connector", name=v, kind=kind), "ssc:Real")
    if entry.parameters:
        bindings = _sub(component, "ssd:ParameterBindings")
        values = _sub(_sub(bindings, "ssd:ParameterBinding"), "ssd:ParameterValues")
        pset = _sub(values, "ssv:ParameterSet", version="1.0", name=f"{n}-parameters")
        plist = _sub(pset, "ssv:Parameters")
        for key, value in entry.parameters.items():
            _sub(_sub(plist, "ssv:Parameter", name=key), "ssv:Real", value=_text(value))
    note = {}
    if entry.period is not None:
        note["period"] = _text(entry.period)
    note.update({f"signal.{k}": v for k, v in entry.signals.items()})
    if note:
        annotation = _sub(_sub(component, "ssd:Annotations"), "ssc:Annotation", type=ANNOTATION)
        _sub(annotation, "tb:Component", **note)


def _write_archive(path: Path, xml: bytes, entries: list[_Entry]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml)
            for entry in entries:
                zf.write(entry.fmu, f"resources/{entry.name}.fmu")
    except OSError as error:
        raise ModelError(f"{path}: cannot write the SSP file: {error}") from None


__all__ = ["SspSystem", "read_ssp", "ssp_scenario", "write_ssp"]
