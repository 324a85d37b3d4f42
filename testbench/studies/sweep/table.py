"""The results table of a sweep: one Parquet file, one row per run, always complete on disk.

Rows are kept in memory and the whole file is rewritten atomically (a temporary file in
the same directory, then ``os.replace``) as runs finish, so the file on disk is always a
valid table of every run finished until its last write, whatever stops the sweep. A
rewrite is cheap (2-3 ms up to 1000 rows, benchmarks/README.md) but not free, and grows
with the table, so writes are spaced to keep them within ``WRITE_BUDGET`` of the sweep's
time (the parent shares the cores with the workers): a SIGKILL loses at most the runs
that finished since the last write, one write time / ``WRITE_BUDGET`` ago (about a
tenth of a second); Ctrl-C, SIGTERM (under the CLI) or an error lose nothing, as they all
end with a final write. An exclusive lock on ``TABLE.lock`` keeps two sweeps off one
table.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from testbench.core.errors import ScenarioError
from testbench.studies.sweep.columns import (RESULT_COLUMNS, STATUS_COLUMNS,
                                             is_robustness_column)

WRITE_BUDGET = 0.02
"""Largest share of the sweep's wall time spent rewriting the table."""


def arrow_type(kind: str) -> Any:
    """The pyarrow type of a column type name of ``RESULT_COLUMNS`` or a parameter."""
    import pyarrow as pa

    return {"bool": pa.bool_(), "int": pa.int64(), "float": pa.float64(),
            "string": pa.string(), "list<string>": pa.list_(pa.string()),
            "timestamp": pa.timestamp("ms", tz="UTC")}[kind]


def read_table(path: str | Path) -> Any:
    """A results table as a ``pyarrow.Table`` (one row per point: the last one written)."""
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"table '{path}': no such file (a sweep writes it: "
                            f"testbench sweep STUDY.toml)")
    try:
        table = pq.read_table(path)
    except Exception as error:  # noqa: BLE001 - pyarrow raises several kinds for a bad file
        raise ScenarioError(f"{path}: not a readable Parquet table: {error}") from None
    if "point_id" not in table.column_names:
        raise ScenarioError(f"{path}: not a sweep table (it has no point_id column)")
    return table


class ResultTable:
    """The rows of one table file, rewritten as rows are added; use as a context manager."""

    def __init__(self, path: str | Path, parameters: Mapping[str, str],
                 order: Iterable[str] = ()) -> None:
        """``parameters``: parameter column -> type of the study; ``order``: point ids in
        study order (rows are written in that order, others after them)."""
        self.path = Path(path)
        self.rows: dict[str, dict[str, Any]] = {}
        self.writes = 0
        self.write_time = 0.0
        self._order = {pid: i for i, pid in enumerate(order)}
        self._columns = self._column_types(parameters)
        self._dirty = False
        self._next_write = 0.0
        self._lock: Any = None

    def __enter__(self) -> ResultTable:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Lock the table and read the rows already in it."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = _lock(self.path)
        try:
            if self.path.exists():
                existing = read_table(self.path)
                for name, kind in zip(existing.column_names, existing.schema.types, strict=True):
                    self._columns.setdefault(name, kind)
                for row in existing.to_pylist():
                    self.rows[row["point_id"]] = row
        except BaseException:
            self._unlock()
            raise

    def done(self, retry_failed: bool = False) -> set[str]:
        """Point ids with a row (with ``retry_failed``, only the completed ones)."""
        return {pid for pid, row in self.rows.items()
                if not retry_failed or row.get("completed")}

    def add(self, row: dict[str, Any]) -> None:
        """Add (or replace) a point's row; the file is rewritten when the budget allows."""
        self.rows[row["point_id"]] = row
        for name in row:
            if is_robustness_column(name) and name not in self._columns:
                self._columns[name] = arrow_type("float")
        self._dirty = True
        if time.perf_counter() >= self._next_write:
            self.write()

    def write(self) -> None:
        """Rewrite the file with every row, atomically."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        start = time.perf_counter()
        rows = sorted(self.rows.values(),
                      key=lambda r: self._order.get(r["point_id"], len(self._order)))
        schema = pa.schema([(name, kind) for name, kind in self._columns.items()])
        try:
            table = pa.Table.from_pylist(rows, schema=schema)
        except (pa.ArrowInvalid, pa.ArrowTypeError) as error:
            raise ScenarioError(f"{self.path}: the rows of this study do not fit the table's "
                                f"columns ({error}): write to another table (--table)") from None
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        pq.write_table(table, tmp)
        os.replace(tmp, self.path)
        self._dirty = False
        elapsed = time.perf_counter() - start
        self.writes += 1
        self.write_time += elapsed
        self._next_write = time.perf_counter() + elapsed / WRITE_BUDGET

    def close(self) -> None:
        """Write what is not on disk yet and release the lock."""
        try:
            if self._dirty:
                self.write()
        finally:
            self._unlock()

    def _column_types(self, parameters: Mapping[str, str]) -> dict[str, Any]:
        columns = {name: arrow_type(kind) for name, kind in STATUS_COLUMNS.items()
                   if name == "point_id"}
        columns.update({name: arrow_type(kind) for name, kind in parameters.items()})
        columns.update({name: arrow_type(kind) for name, kind in RESULT_COLUMNS.items()
                        if name not in columns})
        return columns

    def _unlock(self) -> None:
        if self._lock is not None:
            _unlock(self._lock, self.path)
            self._lock = None


def _lock_path(path: Path) -> Path:
    return path.with_name(path.name + ".lock")


def _lock(path: Path) -> Any:
    """An exclusive, non-blocking lock on TABLE.lock (released when the process dies)."""
    try:
        import fcntl
    except ImportError:  # not on POSIX: no lock, as before this table had one
        return None
    handle = open(_lock_path(path), "w")  # noqa: SIM115 - held until _unlock
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise ScenarioError(f"{path}: another sweep is writing this table; wait for it or "
                            f"use another --table") from None
    return handle


def _unlock(handle: Any, path: Path) -> None:
    import fcntl

    try:
        _lock_path(path).unlink(missing_ok=True)
    finally:
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()
