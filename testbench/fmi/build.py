"""Compile FMU C sources into binary .fmu files with the machine's C compiler.

Built-in models (``models.BUILTIN_MODELS``) are assembled into a source FMU (model
description, ``sources/``) and compiled into ``binaries/<platform>/``, so the result carries
both. ``sources/`` is flat and self-contained: the model's own files and the shared FMI layer
(``models/fmi_common``: fmi2_api.c, fmi3_api.c, model_api.c/.h) side by side, so any tool can
build the FMU from ``sources/`` alone. ``cached_fmu`` keeps one build per source hash (the
shared files included) under the cache directory, so the first run compiles (about a second)
and later runs load at once; any edit of the sources rebuilds.

The compiler is called directly (``cc -O2 -shared -fPIC ... -lm``): no CMake, no build
directory. The FMI headers come from fmpy (``fmpy/c-code``). ``-ffp-contract=off`` keeps
the compiler from fusing multiply-adds, so the binary rounds exactly like the Python twin.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import fmpy
from fmpy.model_description import read_build_description, read_model_description

import models
from testbench.core.errors import ModelError, ScenarioError
from testbench.core.native import cache_dir, find_c_compiler, remembered  # shared with the master's loop
from testbench.core.suggest import did_you_mean
from testbench.fmi.description import read_fmu, read_fmu_kept

CFLAGS: tuple[str, ...] = ("-O2", "-shared", "-fPIC", "-ffp-contract=off")
LIBS: tuple[str, ...] = ("-lm",)
COMPILE_TIMEOUT_S = 120.0
# Bump when the layout of built FMUs changes, so cached builds are not reused.
_BUILD_FORMAT = "2"


class NoCompilerError(ModelError):
    """No C compiler on this machine: callers may fall back to a model's Python twin."""


@dataclass(frozen=True)
class BuildInputs:
    """What one compilation needs, read from a model description / build description."""

    model_identifier: str
    fmi_version: int
    sources: tuple[str, ...]
    """Source files, relative to ``sources/``."""
    include_dirs: tuple[str, ...] = ()
    """Extra include directories, relative to ``sources/``."""
    defines: tuple[str, ...] = ()
    """``-D`` arguments."""


def fmi_header_dir() -> Path:
    """fmpy's copy of the FMI 2/3 headers (fmi2Functions.h, fmi3Functions.h, ...)."""
    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise ModelError(f"{path}: the FMI headers are missing from this fmpy installation; "
                         f"reinstall fmpy")
    return path


def binary_dir_name(fmi_version: int) -> str:
    """Platform folder under ``binaries/``: ``linux64`` for FMI 2, ``x86_64-linux`` for FMI 3."""
    return fmpy.platform if fmi_version < 3 else fmpy.platform_tuple


def _model_spec(model: str):
    known = models.BUILTIN_MODELS
    spec = known.get(model)
    if spec is None:
        raise ScenarioError(f"unknown model {model!r}{did_you_mean(model, known)}; "
                            f"built-in models: {', '.join(known)} (or give an .fmu path)")
    if not spec.has_fmu:
        raise ScenarioError(f"model {model!r} is Python-only: it has no FMU sources to build")
    return spec


def _check_version(spec, fmi_version: int) -> int:
    if fmi_version not in spec.fmi_versions:
        raise ScenarioError(f"model {spec.name!r}: FMI version {fmi_version!r} is not available; "
                            f"use {' or '.join(map(str, spec.fmi_versions))}")
    return int(fmi_version)


def _source_files(spec, fmi_version: int) -> dict[str, Path]:
    """The files of ``sources/`` in the FMU (name -> file): the sources the model description
    lists, every header, and for FMI 3 the buildDescription.xml. A listed source or a header
    is the model's own file if it has one, else the shared FMI layer's."""
    src = spec.source_dir
    md_file = src / f"modelDescription.fmi{fmi_version}.xml"
    inputs = _build_inputs_from_xml(md_file, src / "buildDescription.xml", str(md_file))
    files = {name: src / name if (src / name).is_file() else models.FMI_COMMON_DIR / name
             for name in inputs.sources}
    files.update({p.name: p for p in sorted(models.FMI_COMMON_DIR.glob("*.h"))})
    files.update({p.name: p for p in sorted(src.glob("*.h"))})
    if fmi_version >= 3:
        files["buildDescription.xml"] = src / "buildDescription.xml"
    for name, path in files.items():
        if not path.is_file():
            raise ModelError(f"{path}: listed in {md_file.name} but missing")
    return files


def source_hash(model: str = "kinematic-bicycle", fmi_version: int = 3) -> str:
    """Hash of everything a build depends on: sources, model description, flags, platform."""
    import hashlib  # OpenSSL's 2-3 ms: a run whose sources are stamped needs no hashing

    spec = _model_spec(model)
    fmi_version = _check_version(spec, fmi_version)
    digest = hashlib.sha256()
    md_file = spec.source_dir / f"modelDescription.fmi{fmi_version}.xml"
    parts = [("modelDescription.xml", md_file), *sorted(_source_files(spec, fmi_version).items())]
    for name, path in parts:
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(repr((_BUILD_FORMAT, CFLAGS, LIBS, fmi_version, binary_dir_name(fmi_version),
                        fmpy.__version__, sys.platform)).encode())
    return digest.hexdigest()


def build_fmu(model: str = "kinematic-bicycle", fmi_version: int = 3,
              out_dir: Path | None = None) -> Path:
    """Compile a built-in model into ``out_dir/<model>-fmi<version>.fmu`` and return its path.

    ``model`` may also be the path of a source .fmu (a third-party FMU that carries
    ``sources/``): then the binary for this platform is added, written to ``out_dir`` under
    the same file name (default: beside the input, replacing it), and ``fmi_version`` is
    read from the FMU. Raises ModelError without a C compiler or when compilation fails.
    """
    if model.lower().endswith(".fmu") or os.sep in model or "/" in model:
        source = Path(model)
        target = (Path(out_dir) if out_dir is not None else source.parent) / source.name
        return compile_source_fmu(source, target)
    spec = _model_spec(model)
    fmi_version = _check_version(spec, fmi_version)
    out_dir = Path(out_dir) if out_dir is not None else Path.cwd()
    target = out_dir / f"{spec.name}-fmi{fmi_version}.fmu"
    _build_builtin(spec, fmi_version, target)
    return target


_HASHES: dict[str, str] = {}
"""Source hashes by the stat of every file they may come from and the build settings (see
``_known_hash``)."""


def _source_stamp(spec) -> tuple:
    """(name, mtime, size) of the files a build of ``spec`` may read: a change to any of
    them (or a file added) hashes the sources again."""
    files = sorted([*spec.source_dir.iterdir(), *models.FMI_COMMON_DIR.iterdir()])
    return tuple((str(p), st.st_mtime_ns, st.st_size) for p in files for st in [p.stat()])


def cached_fmu(model: str = "kinematic-bicycle", fmi_version: int = 3) -> Path:
    """The built FMU of a built-in model, compiled on first use into the cache directory.

    The file name carries the source hash, so an edit of the sources builds a new file and
    an unchanged model never recompiles (nor needs a compiler). Safe to call from several
    processes at once: each writes a temporary file and renames it into place.
    """
    spec = _model_spec(model)
    fmi_version = _check_version(spec, fmi_version)
    folder = cache_dir() / "fmu"
    key = _known_hash(spec, fmi_version, folder / f"{spec.name}-fmi{fmi_version}.stamps")
    target = folder / f"{spec.name}-fmi{fmi_version}-{key}.fmu"
    if not target.is_file():
        _build_builtin(spec, fmi_version, target)
    read_fmu_kept(target, target.with_name(target.name + ".description"))
    return target


def _known_hash(spec, fmi_version: int, stamps: Path) -> str:
    """The source hash (16 digits) of ``spec``'s build, remembered by the stat of its files
    in this process and in ``stamps`` for the next: hashing parses the model description
    and reads every source, 5-10 ms of a run's start and of every point of a sweep."""
    stamp = repr((_source_stamp(spec), fmi_version, _BUILD_FORMAT, CFLAGS, LIBS,
                  fmpy.__version__, sys.platform))
    return remembered(stamp, stamps, _HASHES, lambda: source_hash(spec.name, fmi_version)[:16])


def _require_compiler() -> str:
    cc = find_c_compiler()
    if cc is None:
        raise NoCompilerError("no C compiler found (tried $CC, cc, gcc, clang): install one "
                              "(e.g. apt-get install gcc) to build FMUs")
    return cc


def _build_builtin(spec, fmi_version: int, target: Path) -> None:
    """Assemble the source FMU of a built-in model in a temp dir, compile it, zip to target."""
    cc = _require_compiler()
    with tempfile.TemporaryDirectory(prefix="testbench-fmu-") as tmp:
        root = Path(tmp)
        shutil.copyfile(spec.source_dir / f"modelDescription.fmi{fmi_version}.xml",
                        root / "modelDescription.xml")
        (root / "sources").mkdir()
        for name, path in _source_files(spec, fmi_version).items():
            shutil.copyfile(path, root / "sources" / name)
        inputs = _build_inputs(root, str(spec.source_dir))
        # Compiler messages name the original source directory, not the temp copy.
        _compile(root, inputs, cc, origin=str(spec.source_dir), label=f"{spec.name} (FMI "
                 f"{fmi_version})")
        _zip_tree(root, target)


def compile_source_fmu(fmu: Path, target: Path | None = None) -> Path:
    """Add this platform's binary to a source FMU; write it to ``target`` (default: in place)."""
    fmu = Path(fmu)
    target = Path(target) if target is not None else fmu
    read_fmu(fmu)  # the same file checks (zip, modelDescription.xml, FMI version) as loading
    cc = _require_compiler()
    with tempfile.TemporaryDirectory(prefix="testbench-fmu-") as tmp:
        root = Path(tmp)
        with zipfile.ZipFile(fmu) as zf:
            _safe_extract(zf, root, fmu)
        inputs = _build_inputs(root, str(fmu))
        _compile(root, inputs, cc, origin=f"{fmu}!sources", label=str(fmu))
        _zip_tree(root, target)
    return target


def _safe_extract(zf: zipfile.ZipFile, root: Path, fmu: Path) -> None:
    """Extract, refusing entries that would land outside ``root``."""
    base = root.resolve()
    for info in zf.infolist():
        dest = (root / info.filename).resolve()
        if dest != base and base not in dest.parents:
            raise ModelError(f"{fmu}: archive entry {info.filename!r} points outside the FMU")
    try:
        zf.extractall(root)
    except (zipfile.BadZipFile, zlib.error, EOFError) as error:
        raise ModelError(f"{fmu}: damaged FMU: cannot extract the zip archive ({error}); copy, "
                         f"download or export the FMU again") from None


def _build_inputs(root: Path, where: str) -> BuildInputs:
    return _build_inputs_from_xml(root / "modelDescription.xml",
                                  root / "sources" / "buildDescription.xml", where)


def _build_inputs_from_xml(md_file: Path, build_description: Path, where: str) -> BuildInputs:
    """Sources, include directories and defines of the Co-Simulation build configuration.

    FMI 2 lists sources in ``<CoSimulation><SourceFiles>``; FMI 3 in
    ``sources/buildDescription.xml``. fmpy reads both into ``buildConfigurations``.
    """
    try:
        md = read_model_description(str(md_file), validate=False)
    except Exception as error:  # fmpy raises plain Exception for unreadable XML
        raise ModelError(f"{where}: cannot read the model description: {error}") from None
    major = int(md.fmiVersion.split(".")[0]) if md.fmiVersion else 0
    if major not in (2, 3):
        raise ModelError(f"{where}: FMI version {md.fmiVersion} cannot be built; use FMI 2.0 "
                         f"or 3.0")
    if md.coSimulation is None:
        raise ModelError(f"{where}: no Co-Simulation interface (Model Exchange is not supported "
                         f"yet)")
    identifier = md.coSimulation.modelIdentifier
    configs = md.buildConfigurations
    if major >= 3:
        try:
            configs = read_build_description(str(build_description)) \
                if build_description.is_file() else []
        except Exception as error:  # fmpy raises plain Exception on schema problems
            raise ModelError(f"{where}: bad sources/buildDescription.xml: "
                             f"{str(error).splitlines()[0]}") from None
    chosen = [c for c in configs if c.modelIdentifier == identifier] or list(configs)
    if not chosen or not chosen[0].sourceFileSets:
        raise ModelError(f"{where}: the FMU carries no source file list (FMI 2: "
                         f"<SourceFiles>, FMI 3: sources/buildDescription.xml), so it cannot "
                         f"be compiled")
    sources: list[str] = []
    includes: list[str] = []
    defines: list[str] = []
    for file_set in chosen[0].sourceFileSets:
        if file_set.language and file_set.language.upper().startswith("C++"):
            raise ModelError(f"{where}: {file_set.language} sources are not supported (C only)")
        sources += file_set.sourceFiles
        includes += file_set.includeDirectories
        for definition in file_set.preprocessorDefinitions:
            if definition.optional:
                continue
            defines.append(f"-D{definition.name}" + (f"={definition.value}"
                                                     if definition.value is not None else ""))
    return BuildInputs(identifier, major, tuple(sources), tuple(includes), tuple(defines))


def _compile(root: Path, inputs: BuildInputs, cc: str, origin: str, label: str) -> Path:
    """Compile ``root/sources`` into ``root/binaries/<platform>/<id>.<ext>``."""
    sources_dir = root / "sources"
    for name in inputs.sources:
        if not (sources_dir / name).is_file():
            raise ModelError(f"{origin}/{name}: listed as a source file but missing")
    out_dir = root / "binaries" / binary_dir_name(inputs.fmi_version)
    out_dir.mkdir(parents=True, exist_ok=True)
    library = out_dir / (inputs.model_identifier + fmpy.sharedLibraryExtension)
    command = [
        cc, *CFLAGS,
        f"-I{fmi_header_dir()}", f"-I{sources_dir}",
        *(f"-I{sources_dir / d}" for d in inputs.include_dirs),
        *inputs.defines,
        "-o", str(library),
        *inputs.sources,
        *LIBS,
    ]
    try:
        result = subprocess.run(command, cwd=sources_dir, capture_output=True, text=True,
                                timeout=COMPILE_TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        raise ModelError(f"{label}: the C compiler took longer than {COMPILE_TIMEOUT_S:g} s") \
            from None
    except OSError as error:
        raise ModelError(f"{label}: cannot run the C compiler {cc}: {error}") from None
    if result.returncode != 0 or not library.is_file():
        raise ModelError(f"cannot compile {label}: {_first_error(result.stderr, origin)}")
    return library


_ERROR_LINE = re.compile(r"\berror\b|undefined reference|undefined symbol", re.IGNORECASE)


def _first_error(stderr: str, origin: str) -> str:
    """The compiler's first error line, with the file named by its origin directory."""
    lines = [line.strip() for line in stderr.splitlines() if line.strip()]
    line = next((x for x in lines if _ERROR_LINE.search(x)), lines[0] if lines else
                "the compiler failed without a message")
    # "model.c:12:5: error: ..." -> "<origin>/model.c:12:5: error: ..."
    if re.match(r"^[\w.\-/]+\.(c|h|cpp|hpp):\d+", line) and not line.startswith("/"):
        line = f"{origin}/{line}"
    return line


def _zip_tree(root: Path, target: Path) -> None:
    """Zip ``root`` into ``target`` atomically (temp file in the same directory, then rename)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle, zipfile.ZipFile(handle, "w",
                                                            zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(root.rglob("*")):
                if path.is_file():
                    zf.write(path, path.relative_to(root).as_posix())
        os.chmod(tmp_name, 0o644)  # mkstemp creates 0600; an .fmu is an ordinary artifact
        os.replace(tmp_name, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
        raise
