"""What the default layout costs a recording: building it and sending it to a recording
stream, the first time for a configuration (the public ``send_blueprint``) and again
(the reused chunks), for an MPC run's signals and blocks.

``--baseline FILE`` times another version of ``testbench/recording/blueprint.py`` in the
same process, interleaved call by call, and prints the ratios (this one / baseline), e.g.

    git show main:testbench/recording/blueprint.py > /tmp/blueprint_main.py
    python benchmarks/bench_blueprint.py --baseline /tmp/blueprint_main.py [-n 200]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import time
import uuid
from pathlib import Path
from types import ModuleType

import rerun as rr

from testbench.core.observers import Geometry
from testbench.recording import blueprint

SIGNALS = ("x", "y", "theta", "lead_x", "lead_y", "lead_v", "delta")
BLOCKS = ("mpc-sloped",)


def _load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"blueprint_{uuid.uuid4().hex}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _send_ms(module: ModuleType) -> float:
    """One send of the layout to a new recording (a file sink), ms."""
    rec = rr.RecordingStream("bench", recording_id=uuid.uuid4())
    rec.set_sinks(rr.FileSink(os.devnull))
    t0 = time.perf_counter()
    module.send_blueprint(rec, SIGNALS, BLOCKS, Geometry())
    elapsed = (time.perf_counter() - t0) * 1e3
    rec.flush()
    return elapsed


def _first_ms(module: ModuleType) -> float:
    """The first send of a configuration (the public call, layout built anew)."""
    module._layouts.clear()
    return _send_ms(module)


def _stats(name: str, values: list[float]) -> str:
    values = sorted(values)
    p95 = values[min(len(values) - 1, round(0.95 * (len(values) - 1)))]
    return (f"  {name:<28} median {statistics.median(values):6.2f}  p95 {p95:6.2f}  "
            f"max {values[-1]:6.2f} ms")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=200)
    parser.add_argument("--baseline", type=Path, help="another blueprint.py to compare with")
    args = parser.parse_args()
    modules = {"this": blueprint}
    if args.baseline:
        modules["baseline"] = _load(args.baseline)
    for module in modules.values():  # warm up rerun and both configurations
        _first_ms(module), _send_ms(module), _send_ms(module)
    first = {k: [] for k in modules}
    again = {k: [] for k in modules}
    for _ in range(args.n):
        for name, module in modules.items():
            first[name].append(_first_ms(module))
            _send_ms(module)  # the second send builds the reusable chunks
            again[name].append(_send_ms(module))
    print(f"layout of an MPC run ({len(SIGNALS)} signals, {len(BLOCKS)} block), {args.n} interleaved rounds")
    for name in modules:
        print(f"{name}:")
        print(_stats("first send (build + public)", first[name]))
        print(_stats("later sends (reused chunks)", again[name]))
    if args.baseline:
        for label, table in (("first send", first), ("later sends", again)):
            ratios = [a / b for a, b in zip(table["this"], table["baseline"])]
            print(f"  ratio this / baseline, {label}: median {statistics.median(ratios):.2f} "
                  f"(pair by pair)")


if __name__ == "__main__":
    main()
