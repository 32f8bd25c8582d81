"""ActEV temporal signals: `{"1000": 1, "1300": 0}` means frames 1000..1299.

A value switches on at its key and holds until the next key; the last key is exclusive. Several
on/off pairs make a multi-segment span. Internally a span is a sorted list of half-open
`(start, end)` frame intervals; durations are frame counts.
"""

from collections.abc import Mapping

from traffic3d.core.errors import FormatError
from traffic3d.core.formats.frame_numbers import frame_number

Segments = list[tuple[int, int]]


def parse_signal(signal: Mapping[str, int], where: str) -> Segments:
    """Half-open frame segments from an ActEV temporal signal ({frame: 1 | 0}, on at 1 and off at 0); a
    malformed one names `where`."""
    if not isinstance(signal, Mapping) or not signal:
        raise FormatError(f"{where}: a temporal signal must be a non-empty object of frame: 0|1")
    keys = []
    for k, v in signal.items():
        if isinstance(v, bool) or not isinstance(v, int):
            raise FormatError(f"{where}: temporal signal value {str(v)[:20]!r} at frame {k} is not 0 or 1")
        keys.append((frame_number(k, f"{where} temporal signal key"), v))
    keys.sort()
    segments: Segments = []
    start = None
    for frame, value in keys:
        if value not in (0, 1):
            raise FormatError(f"{where}: temporal signal value {value} at frame {frame} is not 0 or 1")
        if value == 1 and start is None:
            start = frame
        elif value == 0 and start is not None:
            if frame > start:
                segments.append((start, frame))
            start = None
    if start is not None:
        raise FormatError(f"{where}: temporal signal switches on at frame {start} and never off")
    return segments


def format_signal(segments: Segments) -> dict[str, int]:
    """The ActEV temporal signal of these segments: 1 at each start, 0 at each end."""
    out: dict[str, int] = {}
    for start, end in segments:
        out[str(start)] = 1
        out[str(end)] = 0
    return out


def duration(segments: Segments) -> int:
    """How many frames the segments cover (they must not overlap)."""
    return sum(end - start for start, end in segments)


def intersect(a: Segments, b: Segments) -> Segments:
    """The frames both sorted, non-overlapping segment lists cover."""
    out, i, j = [], 0, 0
    while i < len(a) and j < len(b):
        start, end = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if start < end:
            out.append((start, end))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def union(spans: list[Segments]) -> Segments:
    """The frames any of the segment lists covers, as sorted segments with touching ones joined."""
    flat = sorted(s for span in spans for s in span)
    out: Segments = []
    for start, end in flat:
        if out and start <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], end))
        else:
            out.append((start, end))
    return out


def subtract(a: Segments, b: Segments) -> Segments:
    """Frames of `a` not in `b`."""
    out = []
    for start, end in a:
        cursor = start
        for b_start, b_end in b:
            if b_end <= cursor or b_start >= end:
                continue
            if b_start > cursor:
                out.append((cursor, b_start))
            cursor = max(cursor, b_end)
        if cursor < end:
            out.append((cursor, end))
    return out


def inside(span: Segments, region: Segments) -> bool:
    """Whether every frame of `span` lies in `region`."""
    return duration(intersect(span, region)) == duration(span)
