"""The machine's C compiler and the build cache, shared by the FMU builds
(``testbench.fmi.build``) and the master's compiled tick loop (``testbench.master.fast_loop``).

``cached_library`` compiles one C file into a shared library on first use, kept under the
cache directory by the hash of the source, the flags and the platform: an edit rebuilds, an
unchanged source never recompiles. Each build writes a temporary file beside the target and
renames it into place, so two processes may build at once. The hash is remembered by the
source's stat (in ``<cache>/lib/<name>.stamps``, as the FMU builds do), so a run's start
neither reads nor hashes the source.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from testbench.core.errors import ModelError


def find_c_compiler() -> str | None:
    """The C compiler to use: ``$CC`` if it resolves, else the first of cc, gcc, clang."""
    candidates = [os.environ.get("CC", ""), "cc", "gcc", "clang"]
    for name in candidates:
        if name:
            path = shutil.which(name)
            if path:
                return path
    return None


def cache_dir() -> Path:
    """Where built FMUs and libraries are kept: ``$TESTBENCH_CACHE_DIR`` or ``~/.cache/testbench``."""
    env = os.environ.get("TESTBENCH_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "testbench"


SHLIB_SUFFIX = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")
"""A shared library's file name ending on this platform."""

_STAMPS_KEPT = 16
"""Stamps kept per stamps file: the checkouts sharing the cache each keep theirs."""

_DIGESTS: dict[str, str] = {}
"""Digests by stamp, in this process."""


def source_digest(source: Path, flags: Sequence[str]) -> str:
    """16 hex digits of the hash of ``source``'s text, ``flags`` and the platform."""
    import hashlib  # OpenSSL's 2-3 ms: only when the source's stat is not stamped

    text = source.read_bytes()
    digest = hashlib.sha256(text + repr((tuple(flags), sys.platform, SHLIB_SUFFIX)).encode())
    return digest.hexdigest()[:16]


def remembered(stamp: str, stamps: Path, memo: dict[str, str], compute: Callable[[], str]) -> str:
    """``compute()``, remembered under ``stamp`` in this process (``memo``) and in the JSON
    file ``stamps`` for the next (its last entries, written to a temporary file renamed into
    place: sweep workers may write it at once). A stamp holds what the value depends on, a
    file's stat for its contents, so an unchanged source is not read and hashed again."""
    value = memo.get(stamp)
    if value is not None:
        return value
    known = None
    with contextlib.suppress(OSError, ValueError):
        known = json.loads(stamps.read_text())
    known = known if isinstance(known, dict) else {}
    value = known.get(stamp)
    if not isinstance(value, str):
        value = compute()
        kept = dict(list(known.items())[-(_STAMPS_KEPT - 1):])
        with contextlib.suppress(OSError):
            stamps.parent.mkdir(parents=True, exist_ok=True)
            temporary = stamps.with_name(f".{stamps.name}.{os.getpid()}")
            temporary.write_text(json.dumps({**kept, stamp: value}))
            os.replace(temporary, stamps)
    memo[stamp] = value
    return value


def _known_digest(source: Path, flags: Sequence[str], stamps: Path) -> str:
    """``source_digest``, remembered by the source's path and stat."""
    stat = source.stat()
    stamp = repr((str(source.resolve()), stat.st_mtime_ns, stat.st_size, tuple(flags),
                  sys.platform, SHLIB_SUFFIX))
    return remembered(stamp, stamps, _DIGESTS, lambda: source_digest(source, flags))


def cached_library(source: Path, flags: Sequence[str], timeout_s: float = 120.0) -> Path:
    """The shared library built from the C file ``source`` with ``flags`` (compiled on first
    use into ``<cache>/lib/``). Raises ModelError without a compiler or when it fails."""
    folder = cache_dir() / "lib"
    digest = _known_digest(source, flags, folder / f"{source.stem}.stamps")
    target = folder / f"{source.stem}-{digest}{SHLIB_SUFFIX}"
    if target.is_file():
        return target
    cc = find_c_compiler()
    if cc is None:
        raise ModelError(f"{source.name}: no C compiler found (tried $CC, cc, gcc, clang)")
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    try:
        result = subprocess.run([cc, *flags, "-o", tmp_name, str(source)], capture_output=True,
                                text=True, timeout=timeout_s, check=False)
        if result.returncode != 0:
            first = next((line for line in result.stderr.splitlines() if line.strip()),
                         "the compiler failed without a message")
            raise ModelError(f"cannot compile {source}: {first}")
        os.chmod(tmp_name, 0o755)
        os.replace(tmp_name, target)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise ModelError(f"cannot compile {source} with {cc}: {error}") from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp_name)
    return target


__all__ = ["cache_dir", "cached_library", "find_c_compiler"]
