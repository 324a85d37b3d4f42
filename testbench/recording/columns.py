"""Arrow columns for ``RecordingStream.send_columns``, built straight from numpy.

The archetype ``.columns()`` helpers validate and convert every call in Python; a run sends
a few hundred small columns, so that overhead alone would blow the recording budget. These
helpers build the same Arrow layouts (checked against rerun-sdk 0.41) with a few vectorised
calls and hand them to the public ``send_columns`` through its duck-typed column protocol.
"""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun import ComponentDescriptor

TIMELINE = "sim_time"

SCALARS = rr.Scalars.descriptor_scalars()
STRIPS_2D = rr.LineStrips2D.descriptor_strips()
TEXT = rr.TextLog.descriptor_text()
LEVEL = rr.TextLog.descriptor_level()
TRANSLATION = rr.Transform3D.descriptor_translation()
SCALE = rr.Transform3D.descriptor_scale()
COLORS_2D = rr.LineStrips2D.descriptor_colors()
RADII_2D = rr.LineStrips2D.descriptor_radii()
DOC_TEXT = rr.TextDocument.descriptor_text()
DOC_MEDIA = rr.TextDocument.descriptor_media_type()

_FLOAT32_MAX = float(np.finfo(np.float32).max)


def coordinates(values: np.ndarray) -> np.ndarray:
    """Map coordinates (m) as the float32 that Rerun's points and transforms hold: one
    beyond float32's range (3.4e38 m: a lead car set 1e300 m ahead) is drawn at the range's
    edge, not cast to inf with numpy's overflow warning. The signals keep the float64 value."""
    return np.ascontiguousarray(np.clip(values, -_FLOAT32_MAX, _FLOAT32_MAX), dtype=np.float32)


_POINT2 = pa.list_(pa.field("item", pa.float32(), nullable=False), 2)
_STRIP2 = pa.list_(pa.field("item", _POINT2, nullable=False))


class TimeCol:
    """A ``sim_time`` duration column (the ``TimeColumnLike`` protocol)."""

    __slots__ = ("array",)

    def __init__(self, seconds: np.ndarray) -> None:
        # Round to whole ns: ``rr.TimeColumn`` truncates, turning 0.07 s into 69_999_999 ns.
        ns = np.rint(np.asarray(seconds, dtype=np.float64) * 1e9).astype(np.int64)
        self.array = pa.array(ns, type=pa.int64()).view(pa.duration("ns"))

    def timeline_name(self) -> str:
        return TIMELINE

    def as_arrow_array(self) -> pa.Array:
        return self.array


class Col:
    """One component column: a list array with one entry (a batch) per row."""

    __slots__ = ("descriptor", "array")

    def __init__(self, descriptor: ComponentDescriptor, array: pa.Array) -> None:
        self.descriptor = descriptor
        self.array = array

    def component_descriptor(self) -> ComponentDescriptor:
        return self.descriptor

    def as_arrow_array(self) -> pa.Array:
        return self.array


_UNIT_OFFSETS = pa.array(np.arange(4097, dtype=np.int32))


def _unit_rows(values: pa.Array) -> pa.Array:
    """Wrap ``values`` so that row i holds exactly values[i]."""
    global _UNIT_OFFSETS
    n = len(values)
    if n >= len(_UNIT_OFFSETS):
        _UNIT_OFFSETS = pa.array(np.arange(2 * n + 1, dtype=np.int32))
    return pa.ListArray.from_arrays(_UNIT_OFFSETS.slice(0, n + 1), values)


def scalars(values: np.ndarray) -> Col:
    """One scalar per row."""
    return Col(SCALARS, _unit_rows(pa.array(np.asarray(values, dtype=np.float64))))


def texts(descriptor: ComponentDescriptor, values: list[str]) -> Col:
    """One string per row (TextLog text or level)."""
    return Col(descriptor, _unit_rows(pa.array(values, type=pa.utf8())))


def strips(points: np.ndarray, lengths: np.ndarray, per_row: np.ndarray | None = None) -> Col:
    """2-D line strips: ``points`` (sum(lengths), 2) cut into strips by ``lengths``, the
    strips grouped into rows by ``per_row`` (default: one strip per row)."""
    flat = pa.array(coordinates(points).reshape(-1))
    pts = pa.FixedSizeListArray.from_arrays(flat, type=_POINT2)
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    strip = pa.ListArray.from_arrays(pa.array(offsets), pts, type=_STRIP2)
    if per_row is None:
        return Col(STRIPS_2D, _unit_rows(strip))
    row_offsets = np.zeros(len(per_row) + 1, dtype=np.int32)
    np.cumsum(per_row, out=row_offsets[1:])
    return Col(STRIPS_2D, pa.ListArray.from_arrays(pa.array(row_offsets), strip))


def translations(xyz: np.ndarray) -> Col:
    """One 3-D translation per row."""
    return Col(TRANSLATION, _unit_rows(_vec3(xyz)))


def _vec3(xyz: np.ndarray) -> pa.Array:
    flat = pa.array(coordinates(xyz).reshape(-1))
    return pa.FixedSizeListArray.from_arrays(flat, 3)


def scales(xyz: np.ndarray) -> Col:
    """One 3-D scale per row."""
    return Col(SCALE, _unit_rows(_vec3(xyz)))


def rgba(color: tuple[int, ...]) -> int:
    """A colour as Rerun's packed 0xRRGGBBAA."""
    r, g, b, *a = color
    return (r << 24) | (g << 16) | (b << 8) | (a[0] if a else 255)


def colors(color: tuple[int, ...], n: int) -> Col:
    """The same strip colour on each of ``n`` rows (it applies to every strip of a row)."""
    return Col(COLORS_2D, _unit_rows(pa.array(np.full(n, rgba(color), dtype=np.uint32))))


def radii(radius: float, n: int) -> Col:
    """The same strip half-width (m) on each of ``n`` rows."""
    return Col(RADII_2D, _unit_rows(pa.array(np.full(n, radius, dtype=np.float32))))


def radii_row(widths: np.ndarray) -> Col:
    """One row giving each strip of that row its own half-width (m)."""
    values = pa.array(np.asarray(widths, dtype=np.float32))
    return Col(RADII_2D, pa.ListArray.from_arrays(pa.array([0, len(values)], pa.int32()), values))
