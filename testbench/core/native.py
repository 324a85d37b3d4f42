"""The machine's C compiler and the build cache, shared by the FMU builds
(``testbench.fmi.build``) and the master's compiled tick loop (``testbench.master.fast_loop``).

``cached_library`` compiles one C file into a shared library on first use, kept under the
cache directory by the hash of the source, the flags and the platform: an edit rebuilds, an
unchanged source never recompiles. Each build writes a temporary file beside the target and
renames it into place, so two processes may build at once.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from collections.abc import Sequence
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


def cached_library(source: Path, flags: Sequence[str], timeout_s: float = 120.0) -> Path:
    """The shared library built from the C file ``source`` with ``flags`` (compiled on first
    use into ``<cache>/lib/``). Raises ModelError without a compiler or when it fails."""
    text = source.read_bytes()
    suffix = sysconfig.get_config_var("SHLIB_SUFFIX") or ".so"
    digest = hashlib.sha256(text + repr((tuple(flags), sys.platform, suffix)).encode())
    target = cache_dir() / "lib" / f"{source.stem}-{digest.hexdigest()[:16]}{suffix}"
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
