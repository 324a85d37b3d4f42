"""Reading recordings back (with Rerun's own reader) and opening them in the viewer."""

from __future__ import annotations

import importlib.util
import os
import subprocess
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
from rerun.chunk import LazyChunkStream, RrdReader

from testbench.core.errors import HostError, ScenarioError
from testbench.recording.columns import TIMELINE

_SCALARS = "Scalars:scalars"
_TEXTS = ("TextLog:text", "TextDocument:text")


def _component(batch: pa.RecordBatch, component: str) -> pa.Array | None:
    """The column of ``component`` in a chunk's record batch, found by its Rerun metadata."""
    for i, f in enumerate(batch.schema):
        meta = f.metadata or {}
        if meta.get(b"rerun:component", f.name.encode()).decode() == component:
            return batch.column(i)
    return None


def _seconds(batch: pa.RecordBatch) -> np.ndarray:
    return batch.column(TIMELINE).cast(pa.int64()).to_numpy() / 1e9


def _chunks(path: Path | str) -> LazyChunkStream:
    """The chunks of the file's (first) recording store."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such recording; record a run first (it writes a .rrd file)")
    return RrdReader(path).stream()


def read_recording(path: Path | str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every scalar series of the recording's ``sim_time`` timeline, by entity path.

    Keys are Rerun's entity paths without the leading slash (``signals/y``,
    ``controllers/mpc/wall_time``; odd characters stay escaped: ``signals/yaw\\ rate``);
    values are (times in s, values), sorted by time. A series with several scalars per row gives a 2-D
    value array. For tests, metrics and users who want the numbers without the viewer.
    """
    parts: dict[str, tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]] = {}
    for chunk in _chunks(path):
        if chunk.is_static or TIMELINE not in chunk.timeline_names:
            continue
        batch = chunk.to_record_batch()
        column = _component(batch, _SCALARS)
        if column is None:
            continue
        lengths = pc.fill_null(pc.list_value_length(column), 0).to_numpy()
        values = pc.list_flatten(column).to_numpy(zero_copy_only=False).astype(np.float64)
        times, rows = _seconds(batch), lengths
        entry = parts.setdefault(chunk.entity_path.lstrip("/"), ([], [], []))
        entry[0].append(times)
        entry[1].append(values)
        entry[2].append(rows)
    result: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for entity, (times_l, values_l, lengths_l) in parts.items():
        times = np.concatenate(times_l)
        values = np.concatenate(values_l)
        lengths = np.concatenate(lengths_l)
        keep = lengths > 0
        width = set(lengths[keep].tolist())
        if len(width) > 1:
            raise ValueError(f"{entity}: rows hold different numbers of scalars {sorted(width)}")
        m = width.pop() if width else 1
        times = times[keep]
        values = values.reshape(-1, m) if m > 1 else values
        order = np.argsort(times, kind="stable")
        result[entity] = (times[order], values[order])
    return result


def read_texts(path: Path | str) -> dict[str, list[tuple[float | None, str]]]:
    """Every TextLog and TextDocument text, by entity path: (time in s or None if static, text)."""
    result: dict[str, list[tuple[float | None, str]]] = {}
    for chunk in _chunks(path):
        batch = chunk.to_record_batch()
        for component in _TEXTS:
            column = _component(batch, component)
            if column is None:
                continue
            if chunk.is_static or TIMELINE not in chunk.timeline_names:
                times: list[float | None] = [None] * len(batch)
            else:
                times = _seconds(batch).tolist()
            entries = result.setdefault(chunk.entity_path.lstrip("/"), [])
            for t, texts in zip(times, column.to_pylist()):
                entries.extend((t, text) for text in texts or [])
    for entries in result.values():
        entries.sort(key=lambda e: -np.inf if e[0] is None else e[0])
    return result


def open_viewer(path: Path | str, *, wait: bool = True) -> subprocess.Popen[bytes]:
    """Open a recording in the Rerun viewer that ships with rerun-sdk (backs ``testbench view``).

    The layout saved in the file is shown. With ``wait`` the call returns when the viewer
    is closed; otherwise at once, with the viewer's process.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such recording; record a run first (it writes a .rrd file)")
    proc = subprocess.Popen([rerun_binary(), str(path)])
    if wait:
        proc.wait()
    return proc


def rerun_binary() -> str:
    """The viewer binary that ships in rerun-sdk's ``rerun_cli`` package, found as its own
    launcher finds it (``RERUN_CLI_PATH`` overrides it)."""
    if "RERUN_CLI_PATH" in os.environ:
        return os.environ["RERUN_CLI_PATH"]
    spec = importlib.util.find_spec("rerun_cli")
    if spec is None or not spec.submodule_search_locations:
        raise HostError("the Rerun viewer is not installed (package rerun_cli, part of "
                        "rerun-sdk): pip install -e .")
    folder = Path(spec.submodule_search_locations[0])
    bundled = folder / "Rerun.app" / "Contents" / "MacOS" / "Rerun"  # macOS
    binary = bundled if bundled.exists() else folder / ("rerun.exe" if os.name == "nt" else "rerun")
    if not binary.exists():
        raise HostError(f"the Rerun viewer binary is missing ({binary}): reinstall rerun-sdk")
    return str(binary)
