"""Vehicle FMUs "from another tool": the kinematic bicycle under foreign names.

Outputs ``pos_x``, ``pos_y``, ``yaw`` (their start values may be set before initialization:
``initial="exact"``), input ``steer``, parameters ``speed``, ``wheelbase`` and
``integration_step``: nothing the testbench's roles are called. Two exporters:

- ``c_vehicle_fmu``: C sources written here on the shared FMI layer of
  ``models/fmi_common`` (FMI 2.0 or 3.0 Co-Simulation), compiled by
  ``testbench.fmi.build.compile_source_fmu``. Its start values differ from the scenario's
  (``pos_y`` starts at 0), so a role that is not passed on shows in the trajectory.
- ``pythonfmu_vehicle_fmu``: a Python class exported by pythonfmu (FMI 2.0 CS), a real
  foreign exporter. Its initial state is held by parameters ``x_init``, ``y_init``,
  ``yaw_init`` (the other way roles reach an FMU: ``--map y0=y_init``).

Both integrate eq. (2a-c) as ``models/kinematic_bicycle/model.c`` does, operation by
operation (n = ceil(dt / h - 1e-9) equal classic RK4 substeps with the input held), so a
closed loop on them reproduces the built-in plant's.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import textwrap
import zipfile
from pathlib import Path

from models import FMI_COMMON_DIR

GUID = "{3b0e6a51-0c1d-4f7e-9a77-f0e1a2b3c4d5}"

MODEL_H = """\
#ifndef FOREIGN_VEHICLE_MODEL_H
#define FOREIGN_VEHICLE_MODEL_H
#define MODEL_IDENTIFIER "foreign_vehicle"
#define MODEL_TOKEN "%(guid)s"
typedef enum {
    VR_TIME = 0, VR_POS_X = 1, VR_POS_Y = 2, VR_YAW = 3, VR_STEER = 4, VR_SPEED = 5,
    VR_WHEELBASE = 6, VR_INTEGRATION_STEP = 7, VR_COUNT = 8
} ValueReference;
#include "model_api.h"
#endif
""" % {"guid": GUID}

MODEL_C = """\
/* The kinematic bicycle of models/kinematic_bicycle/model.c under foreign names; its states
 * are their own start values (initial="exact"), set by the importer before initialization. */
#include "model.h"
#include <math.h>

const ModelVariable model_variables[VR_COUNT] = {
    {"time", 0.0, VAR_CALCULATED},
    {"pos_x", 0.0, VAR_FIXED},
    {"pos_y", 0.0, VAR_FIXED},
    {"yaw", 0.0, VAR_FIXED},
    {"steer", 0.0, VAR_INPUT},
    {"speed", 10.0, VAR_FIXED},
    {"wheelbase", 2.5, VAR_FIXED},
    {"integration_step", 0.001, VAR_FIXED},
};

static void rhs(double v, double omega, double theta, double d[3]) {
    d[0] = v * cos(theta);
    d[1] = v * sin(theta);
    d[2] = omega;
}

void model_apply_start(Model *m) { (void)m; }

double model_value(const Model *m, unsigned int vr) { return m->values[vr]; }

ModelStatus model_check_parameters(Model *m) {
    if (!(m->values[VR_WHEELBASE] > 0.0)) {
        model_log_error(m, "wheelbase must be > 0");
        return MODEL_ERROR;
    }
    return MODEL_OK;
}

ModelStatus model_do_step(Model *m, double t, double dt) {
    double *s = m->values;
    const double v = s[VR_SPEED];
    double x = s[VR_POS_X], y = s[VR_POS_Y], theta = s[VR_YAW];
    double omega, hs, half, sixth, k1[3], k2[3], k3[3], k4[3];
    long n, i;
    n = model_rk4_substeps(m, t, dt, s[VR_INTEGRATION_STEP], -1.0);
    if (n == 0) return MODEL_ERROR;
    hs = dt / (double)n;
    half = 0.5 * hs;
    sixth = hs / 6.0;
    omega = s[VR_SPEED] / s[VR_WHEELBASE] * tan(s[VR_STEER]);
    for (i = 0; i < n; i++) {
        rhs(v, omega, theta, k1);
        rhs(v, omega, theta + half * k1[2], k2);
        rhs(v, omega, theta + half * k2[2], k3);
        rhs(v, omega, theta + hs * k3[2], k4);
        x = x + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
        y = y + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        theta = theta + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
    }
    s[VR_POS_X] = x;
    s[VR_POS_Y] = y;
    s[VR_YAW] = theta;
    s[VR_TIME] = t + dt;
    return MODEL_OK;
}
"""

# name, value reference, causality, variability, initial, start
VARIABLES = [
    ("time", 0, "independent", "continuous", None, None),
    ("pos_x", 1, "output", "continuous", "exact", "0"),
    ("pos_y", 2, "output", "continuous", "exact", "0"),
    ("yaw", 3, "output", "continuous", "exact", "0"),
    ("steer", 4, "input", "continuous", None, "0"),
    ("speed", 5, "parameter", "fixed", "exact", "10"),
    ("wheelbase", 6, "parameter", "fixed", "exact", "2.5"),
    ("integration_step", 7, "parameter", "fixed", "exact", "0.001"),
]
SOURCES = ("model.c", "model_api.c")


def _attributes(causality: str, variability: str, initial: str | None) -> str:
    text = f'causality="{causality}" variability="{variability}"'
    return text + (f' initial="{initial}"' if initial else "")


def _fmi2_description() -> str:
    files = "".join(f'<File name="{f}"/>' for f in (*SOURCES, "fmi2_api.c"))
    rows = []
    for name, vr, causality, variability, initial, start in VARIABLES:
        real = "<Real/>" if start is None else f'<Real start="{start}"/>'
        rows.append(f'<ScalarVariable name="{name}" valueReference="{vr}" '
                    f'{_attributes(causality, variability, initial)}>{real}</ScalarVariable>')
    return textwrap.dedent(f"""\
        <?xml version="1.0" encoding="UTF-8"?>
        <fmiModelDescription fmiVersion="2.0" modelName="foreign_vehicle" guid="{GUID}"
          generationTool="another tool" variableNamingConvention="flat" numberOfEventIndicators="0">
          <CoSimulation modelIdentifier="foreign_vehicle" canHandleVariableCommunicationStepSize="true">
            <SourceFiles>{files}</SourceFiles>
          </CoSimulation>
          <ModelVariables>{''.join(rows)}</ModelVariables>
          <ModelStructure>
            <Outputs><Unknown index="2" dependencies=""/><Unknown index="3" dependencies=""/>
            <Unknown index="4" dependencies=""/></Outputs>
          </ModelStructure>
        </fmiModelDescription>
        """)


def _fmi3_description() -> str:
    rows = []
    for name, vr, causality, variability, initial, start in VARIABLES:
        start_text = "" if start is None else f' start="{start}"'
        rows.append(f'<Float64 name="{name}" valueReference="{vr}" '
                    f'{_attributes(causality, variability, initial)}{start_text}/>')
    return textwrap.dedent(f"""\
        <?xml version="1.0" encoding="UTF-8"?>
        <fmiModelDescription fmiVersion="3.0" modelName="foreign_vehicle"
          instantiationToken="{GUID}" generationTool="another tool" variableNamingConvention="flat">
          <CoSimulation modelIdentifier="foreign_vehicle" canHandleVariableCommunicationStepSize="true"/>
          <ModelVariables>{''.join(rows)}</ModelVariables>
          <ModelStructure>
            <Output valueReference="1" dependencies=""/><Output valueReference="2" dependencies=""/>
            <Output valueReference="3" dependencies=""/>
          </ModelStructure>
        </fmiModelDescription>
        """)


BUILD_DESCRIPTION = """\
<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="foreign_vehicle">
    <SourceFileSet language="C99">
      <SourceFile name="model.c"/><SourceFile name="model_api.c"/><SourceFile name="fmi3_api.c"/>
    </SourceFileSet>
    <Library name="m"/>
  </BuildConfiguration>
</fmiBuildDescription>
"""


def c_vehicle_fmu(target: Path, fmi_version: int = 2) -> Path:
    """Write the C vehicle as a source FMU and compile it for this platform into ``target``."""
    from testbench.fmi.build import compile_source_fmu

    with tempfile.TemporaryDirectory(prefix="foreign-vehicle-") as tmp:
        source = Path(tmp) / "source.fmu"
        with zipfile.ZipFile(source, "w") as zf:
            zf.writestr("modelDescription.xml",
                        _fmi2_description() if fmi_version == 2 else _fmi3_description())
            zf.writestr("sources/model.h", MODEL_H)
            zf.writestr("sources/model.c", MODEL_C)
            for name in ("model_api.c", "model_api.h", f"fmi{fmi_version}_api.c"):
                zf.write(FMI_COMMON_DIR / name, f"sources/{name}")
            if fmi_version == 3:
                zf.writestr("sources/buildDescription.xml", BUILD_DESCRIPTION)
        return compile_source_fmu(source, target)


PYTHONFMU_SLAVE = '''\
"""The kinematic bicycle as a pythonfmu slave, under foreign names (see tests/foreign_vehicle.py)."""
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class ForeignBicycle(Fmi2Slave):
    author = "another tool"
    description = "kinematic bicycle, foreign names, RK4 as models/kinematic_bicycle/model.c"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.pos_x = 0.0
        self.pos_y = 0.0
        self.yaw = 0.0
        self.steer = 0.0
        self.speed = 10.0
        self.wheelbase = 2.5
        self.x_init = 0.0
        self.y_init = 0.0
        self.yaw_init = 0.0
        self.integration_step = 0.001
        self._started = False
        for name in ("pos_x", "pos_y", "yaw"):
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.calculated))
        self.register_variable(Real("steer", causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous))
        for name in ("speed", "wheelbase", "x_init", "y_init", "yaw_init", "integration_step"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))

    def exit_initialization_mode(self):
        self.pos_x, self.pos_y, self.yaw = self.x_init, self.y_init, self.yaw_init

    def do_step(self, current_time, step_size):
        v = self.speed
        n = max(math.ceil(step_size / self.integration_step - 1e-9), 1)
        hs = step_size / n
        half = 0.5 * hs
        sixth = hs / 6.0
        omega = self.speed / self.wheelbase * math.tan(self.steer)
        x, y, theta = self.pos_x, self.pos_y, self.yaw
        cos, sin = math.cos, math.sin
        for _ in range(n):
            k1x = v * cos(theta)
            k1y = v * sin(theta)
            th = theta + half * omega
            k2x = v * cos(th)
            k2y = v * sin(th)
            th = theta + half * omega
            k3x = v * cos(th)
            k3y = v * sin(th)
            th = theta + hs * omega
            k4x = v * cos(th)
            k4y = v * sin(th)
            x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            theta = theta + sixth * (omega + 2.0 * omega + 2.0 * omega + omega)
        self.pos_x, self.pos_y, self.yaw = x, y, theta
        return True
'''


def pythonfmu_vehicle_fmu(target: Path) -> Path:
    """Export ``PYTHONFMU_SLAVE`` with pythonfmu into ``target`` (an FMI 2.0 CS FMU)."""
    with tempfile.TemporaryDirectory(prefix="pythonfmu-vehicle-") as tmp:
        script = Path(tmp) / "foreign_bicycle.py"
        script.write_text(PYTHONFMU_SLAVE)
        done = subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                               "-d", tmp], capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"pythonfmu build failed: {done.stderr.strip() or done.stdout}")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(Path(tmp) / "ForeignBicycle.fmu", target)
    return target
