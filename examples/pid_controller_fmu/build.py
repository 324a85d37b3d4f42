"""Build the example PID controller FMU (FMI 2.0 and 3.0 Co-Simulation) from its C sources.

    python examples/pid_controller_fmu/build.py [--fmi 2] [--fmi 3] [--out DIR]

writes DIR/pid_controller-fmi2.fmu and DIR/pid_controller-fmi3.fmu (default: the current
directory). Each is a source FMU (modelDescription.xml, sources/: this folder's model files
and the shared FMI layer of models/fmi_common) compiled for this platform by testbench's own
builder, as `testbench fmu build SOURCE.fmu` does.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(ROOT))  # run from a checkout without installing

from models import FMI_COMMON_DIR  # noqa: E402
from testbench.fmi.build import compile_source_fmu  # noqa: E402


def source_files(fmi_version: int) -> dict[str, Path]:
    """sources/ of the FMU: the model's files and the shared layer (name -> file)."""
    files = {name: HERE / name for name in ("model.c", "model.h")}
    for name in ("model_api.c", "model_api.h", f"fmi{fmi_version}_api.c"):
        files[name] = FMI_COMMON_DIR / name
    if fmi_version == 3:
        files["buildDescription.xml"] = HERE / "buildDescription.xml"
    return files


def build(fmi_version: int, out_dir: Path) -> Path:
    """Compile the FMU of ``fmi_version`` into ``out_dir`` and return its path."""
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"pid_controller-fmi{fmi_version}.fmu"
    with tempfile.TemporaryDirectory(prefix="pid-controller-") as tmp:
        source = Path(tmp) / target.name
        with zipfile.ZipFile(source, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(HERE / f"modelDescription.fmi{fmi_version}.xml", "modelDescription.xml")
            for name, path in source_files(fmi_version).items():
                zf.write(path, f"sources/{name}")
        return compile_source_fmu(source, target)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmi", type=int, choices=[2, 3], action="append",
                        help="FMI version (repeatable; default: both)")
    parser.add_argument("--out", default=".", help="directory for the .fmu files")
    args = parser.parse_args(argv)
    for version in args.fmi or [2, 3]:
        print(build(version, Path(args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
