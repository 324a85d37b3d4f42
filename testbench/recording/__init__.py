"""Recording runs to Rerun (.rrd) and reading them back.

``RerunRecorder`` is the observer that writes a run; ``read_recording`` and ``read_texts``
read a recording with Rerun's own reader; ``open_viewer`` shows one in the Rerun viewer.
"""

from __future__ import annotations

from testbench.recording.columns import TIMELINE
from testbench.recording.reader import open_viewer, read_recording, read_texts
from testbench.recording.recorder import APP_ID, RerunRecorder

__all__ = ["APP_ID", "TIMELINE", "RerunRecorder", "open_viewer", "read_recording", "read_texts"]
