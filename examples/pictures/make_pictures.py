"""Make the README's pictures from real runs: the Fig. 10 overtake plot and a screenshot of a
recording in Rerun's web viewer (rendered in headless Chromium).

    pip install -e '.[pictures]'          # playwright; Chromium: apt-get install -y chromium
    python examples/pictures/make_pictures.py [--out DIR] [--only fig10|viewer]

Writes ``fig10-overtake.png`` and ``rerun-viewer.png`` into DIR (default: this folder). Not
run by CI: the screenshot needs a browser; the tests run the Fig. 10 part.
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import testbench  # noqa: E402
from testbench.core.vehicle import STUDY_VEHICLE  # noqa: E402
from testbench.recording.reader import rerun_binary  # noqa: E402

HERE = Path(__file__).resolve().parent
# The four formulations of the paper's Fig. 10, and the PID for comparison.
FIG10 = (("mpc-mixed-integer", "Mixed integer", "-"), ("mpc-elliptical", "Elliptical", "-"),
         ("mpc-straight", "Straight edge", "--"), ("mpc-sloped", "Sloped edge", "-"),
         ("pid", "PID", ":"))
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
VIEWER_SIZE = {"width": 1600, "height": 1000}
VIEWER_CONTROLLER = "mpc-sloped"
VIEWER_TIME = 4.5
"""s: where the screenshot puts the time cursor (the ego car beside the lead car)."""
# The time scrubber (the bar at the bottom of the collapsed time panel) in this viewer size:
# x from the run's start to its end, and the play/pause button left of it (measured).
SCRUB_START_PX, SCRUB_END_PX, SCRUB_Y_PX = 294.0, 1391.0, 986
PLAY_PAUSE_PX = (26, 986)


def fig10(out: Path) -> Path:
    """y against time (the paper's axes) and against the gap to the lead car, every controller."""
    fig, (ax_t, ax_x) = plt.subplots(2, 1, figsize=(9, 7.5), constrained_layout=True)
    for controller, label, style in FIG10:
        result = testbench.run("kinematic-bicycle", controller, "overtake", record=False)
        if not result.ok:
            raise SystemExit(f"{controller}: {result.failure}")
        s = result.signals
        ax_t.plot(result.times, s["y"], style, label=label)
        ax_x.plot(s["x"] - s["lead_x"], s["y"], style, label=label)
    ax_t.set(xlabel="Time [s]", ylabel="y [m]", xlim=(0, 12), title="Fig. 10: different overtaking "
             "constraint types (v = 30 m/s, vL = 20 m/s, gap 50 m, N = 15, T = 0.3 s)")
    lead_y = float(s["lead_y"][0])
    half_l, half_w = STUDY_VEHICLE.length / 2, STUDY_VEHICLE.width / 2
    ax_x.add_patch(plt.Rectangle((-half_l, lead_y - half_w), 2 * half_l, 2 * half_w, color="0.4"))
    for y in (0.0, 10.0):
        ax_x.axhline(y, color="0.3", lw=1.5)
    ax_x.axhline(5.0, color="0.6", lw=1, ls=(0, (6, 6)))
    ax_x.set(xlabel="x − x_lead [m] (the ego car's path seen from the lead car)", ylabel="y [m]",
             xlim=(-55, 80), ylim=(-0.5, 10.5))
    ax_x.annotate("lead car", (half_l, lead_y), xytext=(8, lead_y - 1.2), arrowprops={"arrowstyle": "-"})
    ax_t.legend(loc="lower center", ncols=3, fontsize=9)
    for ax in (ax_t, ax_x):
        ax.grid(alpha=0.3)
    path = out / "fig10-overtake.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def viewer(out: Path) -> Path:
    """A recording of the sloped-edge MPC's overtake in Rerun's web viewer, with the
    recording's own layout, at VIEWER_TIME."""
    if not Path(CHROMIUM).exists():
        raise SystemExit(f"{CHROMIUM} not found: apt-get install -y chromium")
    with tempfile.TemporaryDirectory() as tmp:
        rrd = Path(tmp) / "overtake.rrd"
        result = testbench.run("kinematic-bicycle", VIEWER_CONTROLLER, "overtake", out=rrd)
        if not result.ok:
            raise SystemExit(f"{VIEWER_CONTROLLER}: {result.failure}")
        web, grpc = _free_port(), _free_port()
        # The viewer binary itself: stopping the `rerun` launcher would leave it running.
        server = subprocess.Popen([rerun_binary(), "--web-viewer", "--web-viewer-port", str(web), "--port", str(grpc),
                                   "--bind", "127.0.0.1", str(rrd)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
            return _screenshot(url, out / "rerun-viewer.png", VIEWER_TIME / result.times[-1])
        finally:
            server.terminate()
            server.wait(timeout=10)


def _screenshot(url: str, path: Path, at: float) -> Path:
    """The page at ``url`` once drawn, its time cursor at ``at`` (0 = start, 1 = end of the run)."""
    from playwright.sync_api import Error, sync_playwright  # the `pictures` extra

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport=VIEWER_SIZE)
            deadline = time.monotonic() + 60
            while True:  # the web viewer's page is served a moment after the process starts
                try:
                    page.goto(url)
                    break
                except Error:  # connection refused while the server starts: retry
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.5)
            page.wait_for_selector("canvas", timeout=60_000)
            _wait_until_still(page, deadline=time.monotonic() + 90)
            # The viewer plays on from where the scrubber is clicked: click, pause, click again.
            scrub = (SCRUB_START_PX + at * (SCRUB_END_PX - SCRUB_START_PX), SCRUB_Y_PX)
            page.mouse.click(*scrub)
            page.mouse.click(*PLAY_PAUSE_PX)
            page.mouse.click(*scrub)
            page.mouse.move(VIEWER_SIZE["width"] / 2, 5)  # no hover highlight in the picture
            _wait_until_still(page, deadline=time.monotonic() + 30)
            page.screenshot(path=path)
        finally:
            browser.close()
    return path


def _wait_until_still(page, deadline: float, settle: float = 2.0) -> None:
    """Until two screenshots ``settle`` s apart are the same: the recording is loaded and drawn."""
    time.sleep(settle)
    last = page.screenshot()
    while time.monotonic() < deadline:
        time.sleep(settle)
        now = page.screenshot()
        if now == last:
            return
        last = now
    raise SystemExit("the web viewer did not settle (still loading or animating)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE)
    parser.add_argument("--only", choices=["fig10", "viewer"])
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.only in (None, "fig10"):
        print(fig10(args.out))
    if args.only in (None, "viewer"):
        print(viewer(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
