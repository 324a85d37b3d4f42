"""Where an FMU's files are while an instance runs: a temporary folder of its own, or, for a
built-in model's build, a folder kept in the cache beside the build.

Extracting the archive is ~3 ms of every run's start. A built-in build (``<cache>/fmu/``,
written only by ``testbench.fmi.build``, renamed into place whole, and never writing into
its own files) is extracted once per build and kept for the next process, in a folder
made under a temporary name and renamed into place, so two processes may make it at once. In one process the kept folder serves one instance at a
time: ``dlopen`` shares one copy of a library per path, with its static state, so a second
instance of the same build (a system with two, a pool's next while one runs) gets its own
temporary copy as every other FMU does.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path

from fmpy import extract

from testbench.core.native import cache_dir

_IN_USE: set[Path] = set()
"""Kept folders an instance of this process has loaded its library from."""


def unpack(path: Path) -> tuple[Path, bool]:
    """A folder holding the FMU's files for one instance, and whether it is a kept one
    (give it back with ``release``). Raises what extracting raises (a damaged archive)."""
    kept = _kept_folder(path)
    if kept is not None and kept not in _IN_USE and (kept.is_dir() or _made(path, kept)):
        _IN_USE.add(kept)
        return kept, True
    folder = Path(tempfile.mkdtemp(prefix="testbench-fmu-"))
    try:
        extract(str(path), unzipdir=str(folder))
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return folder, False


def release(folder: Path, kept: bool) -> None:
    """An instance is done with ``folder``: a kept one serves the next, a temporary one is
    deleted."""
    if kept:
        _IN_USE.discard(folder)
    else:
        shutil.rmtree(folder, ignore_errors=True)


def _kept_folder(path: Path) -> Path | None:
    """The kept folder of a built-in build (``<build>.files``); None for any other FMU. A
    build's name carries the hash of all it is made of (sources, flags, fmpy's version), so
    two processes that built it at once, each renaming its own file into place, made the
    same files."""
    try:
        if path.suffix != ".fmu" or path.parent.resolve() != (cache_dir() / "fmu").resolve():
            return None
    except OSError:
        return None
    return path.with_name(path.name + ".files")


def _made(path: Path, kept: Path) -> bool:
    """Extract into a temporary folder beside ``kept`` and rename it into place; False if
    the cache cannot take it (then the instance gets a temporary folder)."""
    try:
        staging = Path(tempfile.mkdtemp(prefix=f".{kept.name}.", dir=kept.parent))
    except OSError:
        return False
    try:
        extract(str(path), unzipdir=str(staging))
        with contextlib.suppress(OSError):  # another process renamed its own first: the same
            os.rename(staging, kept)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return kept.is_dir()


__all__ = ["release", "unpack"]
