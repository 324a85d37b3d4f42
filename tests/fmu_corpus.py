"""Broken FMUs, made from a good built FMU, for the "fails well" tests.

Every function takes the path of a good FMU built by ``testbench.fmi.build.build_fmu``
(FMI 2 or 3) and writes one broken variant to ``target``; the file-level ones need no
source FMU at all. The run-time variants (``discard_build``, ``nan_build``) are the real C
FMU with one small patch to its sources, recompiled with ``compile_source_fmu``, so what
fails is a genuine binary returning a genuine status, not a mock.

The edits look for exact strings of the model's sources and description and raise
``CorpusError`` when one is gone, so a change of the model shows up here as a clear
failure instead of a corpus FMU that is silently not broken any more.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path

MODEL_DESCRIPTION = "modelDescription.xml"


class CorpusError(AssertionError):
    """An edit did not apply: the model's sources or description changed."""


def _fmi_major(source: Path) -> int:
    with zipfile.ZipFile(source) as zf:
        text = zf.read(MODEL_DESCRIPTION).decode()
    version = re.search(r'fmiVersion="([^"]*)"', text)
    if version is None:
        raise CorpusError(f"{source}: no fmiVersion in {MODEL_DESCRIPTION}")
    return int(version.group(1).split(".")[0])


def _replace(text: str, old: str, new: str, where: str, count: int = 1) -> str:
    """``text`` with ``old`` replaced ``count`` times; CorpusError if it occurs otherwise."""
    found = text.count(old)
    if found != count:
        raise CorpusError(f"{where}: expected {count} occurrence(s) of {old!r}, found {found}")
    return text.replace(old, new)


def _sub(pattern: str, repl: str, text: str, where: str) -> str:
    """``re.sub`` that must match exactly once (DOTALL)."""
    result, n = re.subn(pattern, repl, text, flags=re.S)
    if n != 1:
        raise CorpusError(f"{where}: pattern {pattern!r} matched {n} times, expected once")
    return result


def rewrite(
    source: Path,
    target: Path,
    edit_xml: Callable[[str], str] | None = None,
    drop: Callable[[str], bool] | None = None,
    edit_file: Callable[[str, bytes], bytes] | None = None,
) -> Path:
    """Copy the archive ``source`` to ``target``: ``edit_xml`` changes the model description,
    ``drop`` leaves entries out, ``edit_file(name, data)`` changes any other entry."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if drop is not None and drop(item.filename):
                continue
            data = src.read(item)
            if item.filename == MODEL_DESCRIPTION and edit_xml is not None:
                data = edit_xml(data.decode()).encode()
            elif edit_file is not None:
                data = edit_file(item.filename, data)
            dst.writestr(item, data, compress_type=zipfile.ZIP_DEFLATED)
    return target


# --- broken archives ------------------------------------------------------------------------

def text_file(target: Path) -> Path:
    """A text file that only has the .fmu name."""
    target.write_text("this is a text file, not an FMU\n")
    return target


def truncated(source: Path, target: Path) -> Path:
    """The first half of the archive: a download that stopped midway (no central directory)."""
    data = source.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    return target


def _entry_data_offset(zf: zipfile.ZipFile, raw: bytes, name: str) -> tuple[int, int]:
    """Offset and length of the compressed data of entry ``name`` in the archive bytes."""
    info = zf.getinfo(name)
    header = info.header_offset
    if raw[header:header + 4] != b"PK\x03\x04":
        raise CorpusError(f"{name}: no local file header at {header}")
    name_len = int.from_bytes(raw[header + 26:header + 28], "little")
    extra_len = int.from_bytes(raw[header + 28:header + 30], "little")
    return header + 30 + name_len + extra_len, info.compress_size


def corrupted(source: Path, target: Path, entry: str = MODEL_DESCRIPTION) -> Path:
    """The archive with bytes in the middle of ``entry``'s data flipped: the zip directory is
    intact (it opens and lists), but reading that entry fails (bad CRC or bad deflate data)."""
    raw = bytearray(source.read_bytes())
    with zipfile.ZipFile(source) as zf:
        if entry.endswith("/"):  # a folder: its first file
            entry = next(n for n in zf.namelist() if n.startswith(entry) and not n.endswith("/"))
        start, size = _entry_data_offset(zf, bytes(raw), entry)
    if size < 16:
        raise CorpusError(f"{entry}: too small to corrupt ({size} bytes)")
    for i in range(start + size // 3, start + size // 3 + 8):
        raw[i] ^= 0xFF
    target.write_bytes(bytes(raw))
    return target


def corrupted_binary(source: Path, target: Path) -> Path:
    """The model description reads fine, the shared library's data is damaged."""
    return corrupted(source, target, "binaries/")


def no_model_description(source: Path, target: Path) -> Path:
    """A zip with the binaries and sources but without modelDescription.xml."""
    return rewrite(source, target, drop=lambda name: name == MODEL_DESCRIPTION)


def malformed_xml(source: Path, target: Path) -> Path:
    """modelDescription.xml cut off in the middle of the variable list (not well-formed)."""
    def cut(xml: str) -> str:
        return xml[: xml.index("<ModelVariables>") + len("<ModelVariables>") + 40]
    return rewrite(source, target, edit_xml=cut)


def fmi1(source: Path, target: Path) -> Path:
    """The model description claims FMI 1.0."""
    major = _fmi_major(source)
    old = 'fmiVersion="2.0"' if major == 2 else 'fmiVersion="3.0"'
    return rewrite(source, target, edit_xml=lambda xml: _replace(xml, old, 'fmiVersion="1.0"',
                                                                 str(source)))


def model_exchange_only(source: Path, target: Path) -> Path:
    """The <CoSimulation> element replaced by <ModelExchange> (same modelIdentifier), or just
    removed when the FMU already has a <ModelExchange> too."""
    def edit(xml: str) -> str:
        where = str(source)
        if "<ModelExchange" in xml:
            return _sub(r"\s*<CoSimulation\b(?:[^>]*/>|.*?</CoSimulation>)", "", xml, where)
        if _fmi_major(source) == 2:
            xml = _sub(r"<CoSimulation(.*?)>.*?</CoSimulation>", r"<ModelExchange\1/>", xml, where)
            return xml.replace('canHandleVariableCommunicationStepSize="true"', "")
        return _sub(r'<CoSimulation\s+modelIdentifier="([^"]+)".*?/>',
                    r'<ModelExchange modelIdentifier="\1"/>', xml, where)
    return rewrite(source, target, edit_xml=edit)


def no_binaries(source: Path, target: Path, keep_sources: bool = True) -> Path:
    """No ``binaries/`` folder (a source FMU, or with ``keep_sources=False`` nothing to run)."""
    def drop(name: str) -> bool:
        return name.startswith("binaries/") or (not keep_sources and name.startswith("sources/"))
    return rewrite(source, target, drop=drop)


def other_platform(source: Path, target: Path) -> Path:
    """The binary moved to a platform folder that is not this one (and no sources)."""
    import fmpy

    here = fmpy.platform if _fmi_major(source) < 3 else fmpy.platform_tuple
    other = "win64" if _fmi_major(source) < 3 else "x86_64-windows"
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            if item.filename.startswith("sources/"):
                continue
            name = item.filename.replace(f"binaries/{here}/", f"binaries/{other}/")
            name = name.replace(".so", ".dll")
            dst.writestr(name, src.read(item))
    return target


# --- edited variables -----------------------------------------------------------------------

def _variable_pattern(major: int, name: str) -> str:
    """Regex of one variable's whole element (FMI 2 ScalarVariable or FMI 3 typed element)."""
    if major == 2:
        return rf'<ScalarVariable name="{name}".*?</ScalarVariable>'
    return rf'<Float64 name="{name}"[^>]*/>'


def renamed_variable(source: Path, target: Path, old: str = "delta", new: str = "steer") -> Path:
    """Variable ``old`` renamed to ``new``: a signal the testbench expects is missing."""
    return rewrite(source, target, edit_xml=lambda xml: _replace(
        xml, f'name="{old}"', f'name="{new}"', str(source)))


def causality_swapped(source: Path, target: Path) -> Path:
    """``delta`` declared an output and ``x`` an input (their value references unchanged)."""
    major = _fmi_major(source)

    def edit(xml: str) -> str:
        def swap(pattern: str, old: str, new: str) -> None:
            nonlocal xml
            element = re.search(pattern, xml, flags=re.S)
            if element is None:
                raise CorpusError(f"{source}: no element {pattern!r}")
            changed = _replace(element.group(0), f'causality="{old}"', f'causality="{new}"',
                               str(source))
            if new == "output":  # an output is not given a start value unless initial is exact
                changed = re.sub(r'\s+start="[^"]*"', "", changed)
            if new == "input":  # inputs need a start value and no initial="calculated"
                changed = changed.replace(' initial="calculated"', "")
                changed = (changed.replace('<Real unit="m"/>', '<Real unit="m" start="0"/>')
                           if major == 2 else changed.replace(' unit="m"', ' start="0" unit="m"'))
            xml = xml[: element.start()] + changed + xml[element.end():]

        swap(_variable_pattern(major, "delta"), "input", "output")
        swap(_variable_pattern(major, "x"), "output", "input")
        return xml
    return rewrite(source, target, edit_xml=edit)


def integer_delta(source: Path, target: Path) -> Path:
    """``delta`` declared Integer (FMI 2) / Int32 (FMI 3) instead of Real / Float64."""
    major = _fmi_major(source)

    def edit(xml: str) -> str:
        element = re.search(_variable_pattern(major, "delta"), xml, flags=re.S)
        if element is None:
            raise CorpusError(f"{source}: no variable delta")
        old = element.group(0)
        if major == 2:
            new = _replace(old, '<Real unit="rad" start="0"/>', '<Integer start="0"/>', str(source))
        else:
            new = _replace(old, "<Float64 ", "<Int32 ", str(source))
            new = new.replace(' unit="rad"', "").replace('variability="continuous"',
                                                          'variability="discrete"')
        return xml.replace(old, new)
    return rewrite(source, target, edit_xml=edit)


def token_mismatch(source: Path, target: Path) -> Path:
    """A guid / instantiationToken the binary does not know: instantiate returns NULL."""
    attribute = "guid" if _fmi_major(source) == 2 else "instantiationToken"
    return rewrite(source, target, edit_xml=lambda xml: _sub(
        rf'{attribute}="\{{[^"]*\}}"', f'{attribute}="{{00000000-0000-0000-0000-000000000000}}"',
        xml, str(source)))


# --- patched and recompiled builds ----------------------------------------------------------

def patched_build(source: Path, target: Path, patches: dict[str, Callable[[str], str]]) -> Path:
    """The FMU recompiled from its own sources with ``patches[file](text)`` applied.

    The binary is dropped first and rebuilt by ``testbench.fmi.build.compile_source_fmu``,
    so the result is the real C FMU with only the patched lines changed.
    """
    from testbench.fmi.build import compile_source_fmu

    def edit(name: str, data: bytes) -> bytes:
        short = name.removeprefix("sources/")
        if name.startswith("sources/") and short in patches:
            return patches[short](data.decode()).encode()
        return data

    with tempfile.TemporaryDirectory(prefix="fmu-corpus-") as tmp:
        source_fmu = rewrite(source, Path(tmp) / target.name,
                             drop=lambda name: name.startswith("binaries/"), edit_file=edit)
        with zipfile.ZipFile(source_fmu) as zf:
            missing = [f for f in patches if f"sources/{f}" not in zf.namelist()]
        if missing:
            raise CorpusError(f"{source}: no sources/{', '.join(missing)} to patch")
        compile_source_fmu(source_fmu, target)
    return target


def discard_build(source: Path, target: Path) -> Path:
    """doStep returns discard (not error) where the real FMU fails, e.g. at ``fail_at_time``."""
    major = _fmi_major(source)
    api = f"fmi{major}_api.c"
    prefix = f"fmi{major}"

    def patch(text: str) -> str:
        helper = (f"static {prefix}Status discard_on_error(ModelStatus s) "
                  f"{{ return s == MODEL_OK ? {prefix}OK : {prefix}Discard; }}\n")
        text = _sub(rf"(static {prefix}Status status\(ModelStatus s\) \{{[^\n]*\}}\n)",
                    lambda m: m.group(1) + helper, text, api)
        return _replace(text, "status(model_step(", "discard_on_error(model_step(", api)
    return patched_build(source, target, {api: patch})


def nan_build(source: Path, target: Path) -> Path:
    """From ``fail_at_time`` on, doStep returns OK but leaves output ``y`` NaN: an FMU whose
    outputs become NaN without a failing status (its own finiteness check bypassed)."""
    def patch(text: str) -> str:
        step = "n = model_rk4_substeps(m, t, dt, h, s[VR_FAIL_AT_TIME]);"
        return _replace(
            text, step,
            "if (s[VR_FAIL_AT_TIME] >= 0.0 && t >= s[VR_FAIL_AT_TIME]) {\n"
            "        s[VR_Y] = NAN;\n        s[VR_TIME] = t + dt;\n        return MODEL_OK;\n"
            "    }\n    " + step, "model.c")
    return patched_build(source, target, {"model.c": patch})


def copy(source: Path, target: Path) -> Path:
    """An unchanged copy (for tests that need a good FMU under another name)."""
    shutil.copyfile(source, target)
    return target
