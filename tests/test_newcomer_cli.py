"""What a newcomer meets at the command line (issue 14): every case runs the real
``testbench`` command in a subprocess and checks its exit code and its lines.

Display-less runs drop DISPLAY and WAYLAND_DISPLAY from the environment, as on a server.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
import urllib.request
from pathlib import Path

import pytest

from testbench.recording import read_recording

ROOT = Path(__file__).resolve().parent.parent
LINUX = sys.platform.startswith("linux")
COMMAND = [sys.executable, "-m", "testbench"]


def headless_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items()
            if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}


def cli(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None,
              python: tuple[str, ...] = ()) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *python, "-m", "testbench", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300,
                          env=env if env is not None else headless_env())


UNJUDGED = ("--set", "requirements=[]")
"""The overtake's default requirements off: its PID breaks eq. (25c) (exit 3, a line on
stderr), which is not what these tests are about."""


def one_error_line(done: subprocess.CompletedProcess[str]) -> str:
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    return lines[0]


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("view") / "short.rrd"
    done = cli("run", "--duration", "0.3", *UNJUDGED, "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


# --- 1. testbench view ------------------------------------------------------------------


def test_view_of_a_missing_file_is_one_line_and_exit_2(tmp_path):
    done = cli("view", str(tmp_path / "nothing.rrd"))
    assert done.returncode == 2
    assert "nothing.rrd: no such recording" in one_error_line(done)


def test_view_of_a_text_file_named_rrd_is_one_line_and_exit_2(tmp_path):
    fake = tmp_path / "notes.rrd"
    fake.write_text("just some notes\n")
    done = cli("view", str(fake))
    assert done.returncode == 2
    assert "notes.rrd: not a Rerun recording" in one_error_line(done)


@pytest.mark.skipif(not LINUX, reason="the display check is Linux's (X11/Wayland)")
def test_view_without_a_display_says_so_and_offers_the_browser(recording):
    done = cli("view", str(recording))
    assert done.returncode == 1
    line = one_error_line(done)
    assert "no display" in line and f"testbench view {recording} --web" in line


def _display_without_server() -> str:
    number = next(n for n in range(90, 200) if not Path(f"/tmp/.X11-unix/X{n}").exists())
    return f":{number}"


@pytest.mark.skipif(not LINUX, reason="an X display that does not answer: Linux")
def test_a_viewer_that_fails_to_start_exits_1(recording):
    """DISPLAY names an X server that is not there: the viewer fails; `rerun`'s own Python
    launcher would still exit 0."""
    done = cli("view", str(recording), env={**headless_env(),
                                                   "DISPLAY": _display_without_server()})
    assert done.returncode == 1, done.stderr
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("testbench: error: the Rerun viewer exited with code")
    assert "--web" in last


def _read_line(stream, result: list[str]) -> None:
    result.append(stream.readline())


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@contextlib.contextmanager
def _web_view(recording):
    """`testbench view RECORDING --web` in its own process group, with the first line it
    printed (the URL); the whole group is killed at the end, so a failed assertion never
    leaves a viewer serving (and spinning a core)."""
    proc = subprocess.Popen([*COMMAND, "view", str(recording), "--web"], env=headless_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        line: list[str] = []
        reader = threading.Thread(target=_read_line, args=(proc.stdout, line), daemon=True)
        reader.start()
        reader.join(timeout=120)
        assert line and line[0], f"no URL printed (exit {proc.poll()})"
        yield proc, line[0]
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_view_web_serves_the_viewer_and_stops_cleanly(recording, stop):
    with _web_view(recording) as (proc, line):
        url = re.search(r"http://127\.0\.0\.1:(\d+)/\?url=(\S+)", line)
        assert url, line
        web_port = int(url.group(1))
        grpc_port = int(re.search(r"%3A(\d+)%2Fproxy", url.group(2)).group(1))
        assert web_port != grpc_port and _listening(grpc_port)
        with urllib.request.urlopen(url.group(0), timeout=30) as page:
            assert page.status == 200
            assert "Rerun" in page.read().decode("utf-8", "replace")
        proc.send_signal(stop)  # Ctrl-C, or a service manager's stop
        assert proc.wait(timeout=30) == 0
        assert "viewer stopped" in proc.stderr.read()
        assert not _listening(web_port) and not _listening(grpc_port)  # the server is gone


@pytest.mark.skipif(not LINUX, reason="the viewer ends with its parent through Linux's prctl")
def test_a_killed_view_command_takes_its_viewer_with_it(recording):
    """SIGKILL reaches no handler of `testbench view`: the web viewer it started must
    still stop serving, not stay behind on its ports."""
    with _web_view(recording) as (proc, line):
        web_port = int(re.search(r"http://127\.0\.0\.1:(\d+)/", line).group(1))
        assert _listening(web_port)
        proc.kill()  # testbench only, not its group
        proc.wait()
        deadline = time.monotonic() + 30
        while _listening(web_port) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _listening(web_port), "the viewer outlived its command"


def test_view_web_on_a_taken_port_is_one_line(recording):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = cli("view", str(recording), "--web", "--web-port", str(port))
    assert done.returncode == 1
    assert f"--web-port {port}: the port is taken" in one_error_line(done)


# --- 2. --view without a display, --view --no-record -----------------------------------


@pytest.mark.skipif(not LINUX, reason="the display check is Linux's (X11/Wayland)")
def test_view_without_a_display_runs_on_without_the_viewer_and_no_record_writes_nothing(tmp_path):
    done = cli("run", "--duration", "0.5", *UNJUDGED, "--view", "--no-record", cwd=tmp_path)
    assert done.returncode == 0
    line = one_error_line(done)
    assert "no display" in line and "for the live viewer: the run goes on without it" in line
    assert "final y" in done.stdout and "recording:" not in done.stdout
    assert list(tmp_path.iterdir()) == []  # no runs/ folder, no .rrd


@pytest.mark.skipif(not LINUX, reason="the display check is Linux's (X11/Wayland)")
def test_view_without_a_display_still_records_and_offers_the_browser(tmp_path):
    done = cli("run", "--duration", "0.5", *UNJUDGED, "--view", "--out", "v.rrd", cwd=tmp_path)
    assert done.returncode == 0
    assert "testbench view RUN.rrd --web" in one_error_line(done)
    assert read_recording(tmp_path / "v.rrd")["signals/y"][0][-1] == pytest.approx(0.5)


# --- 3. a closed pipe ------------------------------------------------------------------


@pytest.mark.parametrize("args", [["list"], ["run", "--duration", "0.2", "--no-record"]])
def test_a_closed_pipe_ends_quietly_with_141(args):
    """The reader is gone before the first line (`| head -1` once it has its line): no
    'internal error', no traceback; 141 as a Unix tool killed by SIGPIPE."""
    proc = subprocess.Popen([*COMMAND, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=headless_env())
    proc.stdout.close()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 141 and err == b"", err.decode()


def test_list_into_head_shows_the_first_line_and_no_error():
    done = subprocess.run(f"{sys.executable} -m testbench list | head -1", shell=True,
                          capture_output=True, text=True, timeout=300, env=headless_env())
    assert done.returncode == 0 and done.stdout == "models:\n" and done.stderr == ""


# --- 4, 7. errors name the key the user wrote ------------------------------------------


@pytest.mark.parametrize("args, words", [
    (["--set", "mpc.T=0.255", "--ctrl", "mpc-sloped"],
     "overtake: mpc.T = 0.255 s is not a whole multiple of the base step 0.01 s"),
    (["--set", "mpc.period=0.255", "--ctrl", "mpc-sloped"],
     "overtake: mpc.period = 0.255 s is not a whole multiple"),
    (["--set", "gap=40"], "overtake: unknown key 'gap': did you mean 'lead.gap'?"),
    (["--set", "mpc.n=20", "--ctrl", "mpc-sloped"],
     "overtake: unknown key 'mpc.n': did you mean 'mpc.N'?"),
    (["--set", "y_s=3", "--ctrl", "mpc-sloped"], "did you mean 'mpc.y_s'?"),
    (["--set", "v=25"], "did you mean 'plant.v' or 'lead.v' or 'mpc.v'?"),
])
def test_a_bad_setting_names_the_key_as_written(args, words):
    done = cli("run", "--no-record", "--duration", "0.3", *args)
    assert done.returncode == 2
    line = one_error_line(done)
    assert words in line and "mpc-sloped.period" not in line


def test_a_malformed_option_is_one_line_not_the_usage_block():
    done = cli("run", "--duration", "abc")
    assert done.returncode == 2
    line = one_error_line(done)
    assert "--duration" in line and "'abc'" in line and "testbench run --help" in line


# --- 5. --debug keeps the exit code ---------------------------------------------------


def test_debug_shows_the_traceback_and_keeps_exit_2():
    done = cli("--debug", "run", "--scenario", "nowhere", "--no-record")
    assert done.returncode == 2
    assert "Traceback" in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("testbench: error: scenario 'nowhere'")


# --- 6. --out ---------------------------------------------------------------------------


def test_out_with_another_extension_is_refused(tmp_path):
    done = cli("run", "--duration", "0.3", "--out", "runs/x.txt", cwd=tmp_path)
    assert done.returncode == 2
    assert "--out runs/x.txt: a recording is a .rrd file" in one_error_line(done)
    assert "--out runs/x.rrd" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_out_with_no_record_is_refused_before_the_run(tmp_path):
    """--no-record writes no file: an --out beside it would be silently ignored."""
    done = cli("run", "--duration", "0.3", "--no-record", "--out", "runs/x.rrd", cwd=tmp_path)
    assert done.returncode == 2
    assert one_error_line(done) == ("testbench: error: --out runs/x.rrd with --no-record: "
                                    "nothing would be written there; drop one of them")
    assert list(tmp_path.iterdir()) == []


def test_out_into_missing_folders_makes_them_and_says_so(tmp_path):
    done = cli("run", "--duration", "0.3", *UNJUDGED, "--out", "new/deeper/x.rrd", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "recording: new/deeper/x.rrd (made the folder new)" in done.stdout.splitlines()
    assert (tmp_path / "new" / "deeper" / "x.rrd").is_file()
    done = cli("run", "--duration", "0.3", *UNJUDGED, "--out", "new/deeper/y.rrd", cwd=tmp_path)
    assert "recording: new/deeper/y.rrd" in done.stdout.splitlines()  # nothing made now


# --- 8. help and version ----------------------------------------------------------------


def test_help_states_plants_defaults_and_arguments():
    run = " ".join(cli("run", "--help").stdout.split())
    assert ".ssp system" in run and "(default: overtake)" in run
    build = " ".join(cli("fmu", "build", "--help").stdout.split())
    assert "MODEL built-in model name" in build and "(default: kinematic-bicycle)" in build
    view = " ".join(cli("view", "--help").stdout.split())
    assert "RECORDING a .rrd file" in view and "--web" in view


def test_version_is_the_package_version():
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    done = cli("--version")
    assert done.returncode == 0 and done.stdout == f"testbench {version}\n"


# --- 10. the slack row ------------------------------------------------------------------


@pytest.mark.parametrize("y_s", [4.5, 3.0])
def test_slack_at_the_start_is_the_keep_out_reach_in_metres(tmp_path, y_s):
    """The ego car starts in the lead car's lane (y = lead_y = 2.5), 50 m behind it, inside
    x_s = 58.3 m: the sloped keep-out asks for y >= lead_y + y_s, and y(k+1) cannot move
    yet, so the first plan's slack is y_s exactly."""
    out = tmp_path / "s.rrd"
    done = cli("run", "--ctrl", "mpc-sloped", "--duration", "0.6", "--out", str(out),
                     "--set", f"mpc.y_s={y_s}")
    assert done.returncode == 0, done.stderr
    row = next(r for r in done.stdout.splitlines() if r.startswith("max slack"))
    assert row.split(None, 2)[2].startswith(
        f"{y_s:g} m at t = 0: the start gap lies inside the keep-out")
    summary = json.loads(out.with_name("s.summary.json").read_text())
    assert summary["max_slack"] == pytest.approx(y_s, abs=1e-9)
    assert summary["max_slack_at_start"] is True


def test_no_slack_row_says_no_limit_is_broken():
    done = cli("run", "--ctrl", "mpc", "--scenario", "lane-change", "--duration", "0.6",
                     "--no-record")
    row = next(r for r in done.stdout.splitlines() if r.startswith("max slack"))
    assert row.endswith(" m (no soft limit broken)")


# --- 12. a far lead car -----------------------------------------------------------------


def test_a_far_lead_car_is_recorded_without_an_overflow(tmp_path):
    """1e300 m is beyond float32, the map's type: no overflow warning (here an error), and
    the signal keeps its float64 value."""
    out = tmp_path / "far.rrd"
    done = cli("run", "--duration", "0.2", *UNJUDGED, "--set", "lead.gap=1e300", "--out", str(out),
                     python=("-W", "error::RuntimeWarning"))
    assert done.returncode == 0, done.stderr
    assert "Warning" not in done.stderr
    times, lead_x = read_recording(out)["signals/lead_x"]
    assert lead_x[0] == 1e300
