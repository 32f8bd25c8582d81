"""Frame numbers read from files, bounded: a frame number beyond any video is damage, not data,
and taken as data it costs memory in proportion (a track interpolated over it)."""

import math

from traffic3d.core.errors import FormatError

MAX_FRAME = 10_000_000
"""The largest frame number a file may hold: 92 hours at 30 fps, 11 days at 10 fps."""


def frame_number(value: object, where: str, lowest: int = 0) -> int:
    """`value` (an int, an integral float or a string of digits) as a frame number in
    `lowest..MAX_FRAME`; FormatError naming `where` otherwise."""
    number: float
    if isinstance(value, bool):
        raise FormatError(f"{where}: frame {value!r} is not a number")
    if isinstance(value, int | float):
        number = value
    elif isinstance(value, str):
        try:
            number = int(value.strip())
        except ValueError:
            raise FormatError(f"{where}: frame {value[:20]!r} is not a whole number") from None
    else:
        raise FormatError(f"{where}: frame {str(value)[:20]!r} is not a number")
    if not math.isfinite(number) or number != int(number):
        raise FormatError(f"{where}: frame {number} is not a whole number")
    if not lowest <= number <= MAX_FRAME:
        raise FormatError(f"{where}: frame {int(number)} is outside {lowest}..{MAX_FRAME}")
    return int(number)
