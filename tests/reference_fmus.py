"""Small C FMUs after the Modelica Reference FMUs (Feedthrough, Stair, VanDerPol), for the
tests of those cases (tests/test_reference_fmus.py).

Each model is a model.h / model.c under tests/fmus/reference/<name>/ on the shared FMI layer
of models/fmi_common (the one the built-in models use); ``build(name, version, out)``
writes its model description for FMI 2 or 3 from ``MODELS`` below, compiles it with the
flags of ``testbench.fmi.build`` and zips a binary FMU.
"""

from __future__ import annotations

import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy

import models
from testbench.fmi import build as fmu_build

SOURCES = Path(__file__).parent / "fmus" / "reference"


@dataclass(frozen=True)
class Variable:
    name: str
    causality: str          # independent, input, output, parameter, local
    variability: str = "continuous"
    start: float | None = None
    depends_on: tuple[str, ...] = ()
    """Outputs: the inputs it depends on at the same instant (ModelStructure)."""


@dataclass(frozen=True)
class Model:
    identifier: str
    token: str
    variables: tuple[Variable, ...]
    """In value-reference order (0 = time), as model.h numbers them."""
    model_exchange: bool = False
    stop_time: float | None = None
    """DefaultExperiment stopTime (the only attribute given: the others are absent)."""


def _time() -> Variable:
    return Variable("time", "independent")


MODELS = {
    "feedthrough": Model("feedthrough", "{5d0b8a4e-1c3f-4e2a-9b7d-feedthrough01}", (
        _time(), Variable("x", "output"), Variable("y", "output"),
        Variable("theta", "output", depends_on=("delta",)),
        Variable("delta", "input", start=0.0),
        Variable("v", "parameter", "fixed", 30.0))),
    "stair": Model("stair", "{8c2f4e1a-7b3d-4a5e-9f6c-stair00000001}", (
        _time(), Variable("counter", "output", "discrete"),
        Variable("interval", "parameter", "fixed", 1.0),
        Variable("counter_max", "parameter", "fixed", 10.0)), model_exchange=True,
        stop_time=10.0),
    "vanderpol": Model("vanderpol", "{2e9d7c5b-3a1f-4b6e-8d0c-vanderpol0001}", (
        _time(), Variable("x0", "output"), Variable("x1", "output"),
        Variable("mu", "parameter", "fixed", 1.0),
        Variable("integration_step", "parameter", "fixed", 1e-3)), stop_time=20.0),
}


def _attributes(v: Variable, vr: int) -> str:
    text = (f'name="{v.name}" valueReference="{vr}" causality="{v.causality}" '
            f'variability="{v.variability}"')
    if v.causality in ("output", "local"):
        text += ' initial="exact"' if v.start is not None else ' initial="calculated"'
    return text


def model_description(name: str, version: int) -> str:
    """The modelDescription.xml of model ``name`` for FMI ``version`` (2 or 3)."""
    m = MODELS[name]
    index = {v.name: i + 1 for i, v in enumerate(m.variables)}  # FMI 2: 1-based
    start = lambda v: "" if v.start is None else f' start="{v.start!r}"'  # noqa: E731
    outputs = [(i, v) for i, v in enumerate(m.variables) if v.causality == "output"]
    experiment = ("" if m.stop_time is None
                  else f'  <DefaultExperiment stopTime="{m.stop_time!r}"/>\n')
    interfaces = (f'  <ModelExchange modelIdentifier="{m.identifier}"/>\n'
                  if m.model_exchange else "")
    interfaces += f'  <CoSimulation modelIdentifier="{m.identifier}"/>\n'
    if version == 2:
        variables = "".join(f"    <ScalarVariable {_attributes(v, i)}><Real{start(v)}/>"
                            f"</ScalarVariable>\n" for i, v in enumerate(m.variables))
        unknowns = "".join(
            f'      <Unknown index="{index[v.name]}" dependencies='
            f'{quoteattr(" ".join(str(index[d]) for d in v.depends_on))}/>\n'
            for _, v in outputs)
        structure = f"    <Outputs>\n{unknowns}    </Outputs>\n"
        head = (f'<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{m.token}" '
                f'numberOfEventIndicators="0">\n')
    else:
        variables = "".join(f"    <Float64 {_attributes(v, i)}{start(v)}/>\n"
                            for i, v in enumerate(m.variables))
        vr = {v.name: i for i, v in enumerate(m.variables)}
        structure = "".join(
            f'    <Output valueReference="{i}" dependencies='
            f'{quoteattr(" ".join(str(vr[d]) for d in v.depends_on))}/>\n' for i, v in outputs)
        head = (f'<fmiModelDescription fmiVersion="3.0" modelName="{name}" '
                f'instantiationToken="{m.token}">\n')
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n{head}{interfaces}{experiment}'
            f"  <ModelVariables>\n{variables}  </ModelVariables>\n"
            f"  <ModelStructure>\n{structure}  </ModelStructure>\n</fmiModelDescription>\n")


def build(name: str, version: int, out: Path) -> Path:
    """Compile model ``name`` for FMI ``version`` into ``out/<name>-fmi<version>.fmu``."""
    m = MODELS[name]
    out.mkdir(parents=True, exist_ok=True)
    work = out / f"{name}-fmi{version}-build"
    work.mkdir(exist_ok=True)
    library = work / f"{m.identifier}{fmpy.sharedLibraryExtension}"
    api = models.FMI_COMMON_DIR
    command = [fmu_build.find_c_compiler(), *fmu_build.CFLAGS,
               f"-I{fmu_build.fmi_header_dir()}", f"-I{SOURCES / name}", f"-I{api}",
               "-o", str(library), str(SOURCES / name / "model.c"), str(api / "model_api.c"),
               str(api / f"fmi{version}_api.c"), *fmu_build.LIBS]
    subprocess.run(command, check=True, capture_output=True, text=True)
    fmu = out / f"{name}-fmi{version}.fmu"
    platform = fmu_build.binary_dir_name(version)
    with zipfile.ZipFile(fmu, "w") as zf:
        zf.writestr("modelDescription.xml", model_description(name, version))
        zf.write(library, f"binaries/{platform}/{m.identifier}{fmpy.sharedLibraryExtension}")
    return fmu
