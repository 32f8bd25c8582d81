"""The one place where project frames become NIST frames.

Inside traffic3d frames count from 0 and an event's span is inclusive: start_frame..end_frame.
ActEV counts frames from 1 and a span's last key is exclusive: frames 0..9 are {"1": 1, "11": 0}.
"""

from traffic3d.core.actev.signals import Segments


def to_nist(start_frame: int, end_frame: int) -> Segments:
    """An inclusive 0-based span to ActEV segments."""
    return [(start_frame + 1, end_frame + 2)]


def selected_all(frames: int) -> Segments:
    """The `selected` signal of a file whose `frames` frames are all scored."""
    return [(1, frames + 1)]
