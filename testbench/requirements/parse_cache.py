"""Parsed formulas kept on disk, so that a run whose formulas were all parsed before never
imports rtamt and its ANTLR runtime (~0.14 s of CPU at every start, issue 15).

An entry is one formula's parse as plain data: the aliased text, signal -> alias, the
kernels' tree (``kernels.Node``) and its time bounds, in ``<cache>/stl/<name>.json``. The
key is the formula's text, rtamt's installed version (an upgrade may parse otherwise) and
``KERNEL_VERSION`` (the tree's form); the file is named by a checksum of the key and holds
the key itself, which a read compares whole, so the checksum need not be a cryptographic
hash (zlib's, loaded by fmpy's zipfile anyway; hashlib loads OpenSSL, ~3 ms of a run's
start) and two keys sharing a name only cost a parse. Only a tree that the kernels evaluate
alone is kept (one with an operator left to rtamt's interpreter needs rtamt anyway). A write
goes to a temporary file renamed into place (two processes may write at once); an entry
that cannot be read or does not hold what it should is ignored, and the formula parsed
again.
"""

from __future__ import annotations

import functools
import json
import os
import zlib
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from testbench.core.native import cache_dir
from testbench.requirements.kernels import KERNEL_VERSION, Node


@dataclass(frozen=True)
class Parsed:
    """One formula's parse: ``aliased`` is the text rtamt read (every signal renamed to a
    plain identifier), ``aliases`` signal -> alias, ``tree`` what the kernels evaluate,
    ``time_bounds`` every bound of the formula as (value, unit as written, ns), for the
    check against the trace's period; ``spec`` is rtamt's specification (None when the
    parse came from disk)."""

    aliased: str
    aliases: dict[str, str]
    tree: Node
    time_bounds: tuple[tuple[float, str, Fraction], ...]
    spec: object = None

    @functools.cached_property
    def needs_rtamt(self) -> bool:
        """Whether an operator of the tree is left to rtamt's interpreter (walked once: a
        sweep judges the same parse at every run)."""
        return any(node.source is not None for node in self.tree.walk())


def load(formula: str) -> Parsed | None:
    """The kept parse of ``formula``, or None (never kept, unreadable, or not as written)."""
    try:
        data = json.loads(_path(formula).read_text(encoding="utf-8"))
        if data["key"] != _key(formula):
            return None
        return Parsed(str(data["aliased"]), {str(k): str(v) for k, v in data["aliases"]},
                      Node.from_data(data["tree"]),
                      tuple((float(b), str(u), Fraction(ns)) for b, u, ns in data["time_bounds"]))
    except (OSError, ValueError, KeyError, TypeError, ZeroDivisionError):
        return None


def store(formula: str, parsed: Parsed) -> None:
    """Keep ``parsed`` for the next process; best effort (a read-only cache only costs the
    parse again), and not at all for a tree that needs rtamt to evaluate."""
    if parsed.needs_rtamt:
        return
    import tempfile

    entry = {"key": _key(formula), "aliased": parsed.aliased,
             "aliases": list(parsed.aliases.items()), "tree": parsed.tree.to_data(),
             "time_bounds": [[b, u, str(ns)] for b, u, ns in parsed.time_bounds]}
    target = _path(formula)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=".tmp", dir=target.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as file:
                json.dump(entry, file)
            os.replace(name, target)
        except BaseException:
            Path(name).unlink(missing_ok=True)
            raise
    except OSError:
        pass


def _key(formula: str) -> str:
    return "\0".join((formula, _rtamt_version(), str(KERNEL_VERSION)))


def _path(formula: str) -> Path:
    key = _key(formula).encode()
    return cache_dir() / "stl" / f"{zlib.crc32(key):08x}{zlib.adler32(key):08x}.json"


@functools.lru_cache(maxsize=1)
def _rtamt_version() -> str:
    """rtamt's installed version, read from its distribution's folder name (importing rtamt
    or importlib.metadata would cost what the cache saves); else its package file's size and
    time, which an upgrade changes too."""
    import importlib.util

    spec = importlib.util.find_spec("rtamt")
    if spec is None or spec.origin is None:
        return "absent"
    package = Path(spec.origin).parent
    for name in sorted(os.listdir(package.parent)):
        if name.startswith("rtamt-") and name.endswith((".dist-info", ".egg-info")):
            return name
    stat = Path(spec.origin).stat()
    return f"{package}:{stat.st_size}:{stat.st_mtime_ns}"
