"""``testbench view``: a recording in the Rerun viewer, native or (``--web``) in a browser.

The file is checked first (missing, not a recording: exit 2), then the display (none: one
line offering ``--web``, exit 1); a viewer that exits with an error exits 1 too, as
``rerun`` does. Both run the viewer binary of rerun-sdk itself (its ``python -m rerun_cli``
launcher exits 0 whatever the viewer does). ``--web`` runs it as a server on this machine
(``rerun --web-viewer``): a page on one port, the recording streamed over gRPC from the
other, both bound to 127.0.0.1 (reach them from elsewhere with ``ssh -L``).
"""

from __future__ import annotations

import argparse
import ctypes
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from urllib.parse import quote

from testbench.commands.display import missing_display
from testbench.core.errors import HostError, ScenarioError
from testbench.recording.reader import rerun_binary

RRD_MAGIC = (b"RRF0", b"RRF1", b"RRF2")
"""The first bytes of every .rrd file Rerun writes (the format's versions so far)."""

HOST = "127.0.0.1"
START_TIMEOUT = 60.0
"""Seconds the web viewer may take to listen (a loaded machine takes a few)."""
STOP_TIMEOUT = 10.0
PR_SET_PDEATHSIG = 1
"""prctl(2): the signal a child gets when its parent ends (Linux)."""


def view_command(args: argparse.Namespace) -> int:
    path = checked_recording(args.recording)
    if args.web:
        return serve_web(path, args.web_port, args.grpc_port)
    reason = missing_display()
    if reason is not None:
        raise HostError(f"{reason} for the Rerun viewer: view {path} in a browser with "
                        f"`testbench view {path} --web`")
    code = _until_closed(subprocess.Popen([rerun_binary(), str(path)], stdin=subprocess.DEVNULL,
                                          preexec_fn=_ends_with_us()))
    if code != 0:
        raise HostError(f"the Rerun viewer exited with code {code} (its messages are above); "
                        f"to view {path} in a browser: `testbench view {path} --web`")
    return 0


def checked_recording(name: str) -> Path:
    """The recording's path, if it is a file that starts like a Rerun recording."""
    path = Path(name)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such recording; record a run first (it writes a .rrd file)")
    try:
        with path.open("rb") as file:
            head = file.read(4)
    except OSError as error:
        raise ScenarioError(f"{path}: cannot be read: {error.strerror}") from None
    if head not in RRD_MAGIC:
        raise ScenarioError(f"{path}: not a Rerun recording (no .rrd header): give the .rrd "
                            f"file a run wrote (`testbench run ... --out RUN.rrd`)")
    return path


def web_url(web_port: int, grpc_port: int) -> str:
    """The page's address with the recording's gRPC address in it (the viewer loads it)."""
    return f"http://{HOST}:{web_port}/?url=" + quote(f"rerun+http://{HOST}:{grpc_port}/proxy", safe="")


def serve_web(path: Path, web_port: int = 0, grpc_port: int = 0) -> int:
    """Serve Rerun's web viewer with ``path`` until Ctrl-C (exit 0) or the server fails (1).

    A port of 0 is a free one; the URL is printed on stdout once both ports listen.
    """
    web_port, grpc_port = (_port(web_port, "--web-port"), _port(grpc_port, "--grpc-port"))
    if web_port == grpc_port:
        raise ScenarioError(f"--web-port and --grpc-port are both {web_port}: give two ports")
    env = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "warn")}  # not its INFO lines
    proc = subprocess.Popen(
        [rerun_binary(), "--web-viewer", "--bind", HOST,
         "--web-viewer-port", str(web_port), "--port", str(grpc_port), str(path)],
        env=env, stdin=subprocess.DEVNULL, preexec_fn=_ends_with_us())

    def announce() -> None:
        _wait_listening(proc, (web_port, grpc_port))
        print(f"Rerun web viewer with {path}: {web_url(web_port, grpc_port)}", flush=True)
        print("testbench: open the URL in a browser; Ctrl-C stops the viewer", file=sys.stderr)

    code = _until_closed(proc, announce)
    if code != 0:
        raise HostError(f"the Rerun web viewer exited with code {code} (its messages are above)")
    return 0


def _port(port: int, option: str) -> int:
    """``port``, checked free, or a free one the system picks for 0."""
    if not 0 <= port <= 65535:
        raise ScenarioError(f"{option} {port}: a port is 0 (a free one) to 65535")
    with socket.socket() as probe:
        try:
            probe.bind((HOST, port))
        except OSError:
            raise HostError(f"{option} {port}: the port is taken on {HOST}: give another, or "
                            f"leave {option} out for a free one") from None
        return probe.getsockname()[1]


def _wait_listening(proc: subprocess.Popen, ports: tuple[int, ...]) -> None:
    """Return when every port accepts connections; a server that exits first is an error."""
    deadline = time.monotonic() + START_TIMEOUT
    waiting = list(ports)
    while waiting:
        if proc.poll() is not None:
            raise HostError(f"the Rerun web viewer did not start (exit code {proc.returncode}; "
                            "its messages are above)")
        if time.monotonic() > deadline:
            raise HostError(f"the Rerun web viewer did not listen on port {waiting[0]} within "
                            f"{START_TIMEOUT:g} s")
        try:
            socket.create_connection((HOST, waiting[0]), timeout=0.5).close()
            waiting.pop(0)
        except OSError:
            time.sleep(0.1)


def _until_closed(proc: subprocess.Popen, announce: Callable[[], None] | None = None) -> int:
    """The viewer's exit code when it ends (after ``announce``, if given); 0 when Ctrl-C or
    SIGTERM stops it (the usual end of a server). The viewer never outlives the command."""
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        if announce is not None:
            announce()
        return proc.wait()
    except KeyboardInterrupt:
        _stop(proc)
        print("testbench: viewer stopped", file=sys.stderr)
        return 0
    except BaseException:
        _stop(proc)
        raise
    finally:
        signal.signal(signal.SIGTERM, previous)


def _ends_with_us() -> Callable[[], None] | None:
    """For the viewer's child process, on Linux: SIGTERM when this process ends, even
    killed (SIGKILL skips every handler here), so a viewer never serves on alone."""
    if not sys.platform.startswith("linux"):
        return None
    parent = os.getpid()

    def in_child() -> None:
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:  # ended before the line above took effect
            os._exit(1)

    return in_child


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _stop(proc: subprocess.Popen) -> None:
    """End the viewer (Ctrl-C in a terminal reaches it too), killing it if it hangs."""
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(timeout=STOP_TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
