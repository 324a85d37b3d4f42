"""Whether a native window can open here: the Rerun viewer needs a display."""

from __future__ import annotations

import os
import sys


def missing_display() -> str | None:
    """Why no window can open (Linux without X11 or Wayland), or None if one can.

    Elsewhere (macOS, Windows) a desktop is assumed: there the viewer's own error tells.
    """
    if not sys.platform.startswith("linux"):
        return None
    if any(os.environ.get(name) for name in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")):
        return None
    return "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
