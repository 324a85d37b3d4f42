"""A one-line progress bar on stderr, redrawn in place; silent when stderr is not a terminal."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``[#######-------] 12/40  1 failed  3.1 runs/s  eta 9 s  controller=pid lead.v=15``.

    Drawn at most every ``interval`` seconds (a fast sweep finishes hundreds of runs a
    second); the last update always draws. Nothing is written unless ``enabled`` and the
    stream is a terminal, so logs and pipes stay clean.
    """

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool = True,
                 width: int = 24, interval: float = 0.1) -> None:
        self.total = total
        self.done = 0
        self.failed = 0
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.width = width
        self.interval = interval
        self._start = time.perf_counter()
        self._drawn = 0.0

    def update(self, label: str, failed: bool = False) -> None:
        self.done += 1
        self.failed += failed
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._drawn < self.interval and self.done < self.total:
            return
        self._drawn = now
        elapsed = now - self._start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else 0.0
        filled = int(self.width * self.done / max(self.total, 1))
        text = (f"[{'#' * filled}{'-' * (self.width - filled)}] {self.done}/{self.total}"
                f"{f'  {self.failed} failed' if self.failed else ''}  {rate:.1f} runs/s"
                f"  eta {eta:.0f} s  {label}")
        self.stream.write("\r" + text[:120].ljust(120))
        if self.done >= self.total:
            self.stream.write("\n")
        self.stream.flush()

    def close(self) -> None:
        """End the line if the bar stopped early (an interrupted sweep)."""
        if self.enabled and 0 < self.done < self.total:
            self.stream.write("\n")
            self.stream.flush()
