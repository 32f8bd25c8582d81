"""KRTD camera files (KWIVER, MEVA): K (3 rows), R (3 rows), t (1 row), D (1 row, 0 to 5 values).

Plain ASCII, whitespace separated, blank lines between blocks optional. Distortion is OpenCV's
(k1 k2 p1 p2 [k3]); fewer than five values are padded with zeros.
"""

from pathlib import Path

import numpy as np

from traffic3d.core.errors import CalibrationError, FormatError
from traffic3d.core.formats.text_file import read_text
from traffic3d.core.geometry.camera import Camera


def parse_krtd(text: str, origin: str = "<krtd>") -> Camera:
    """A camera from KRTD text (K, R, t and distortion, rows of numbers); a malformed one names `origin` and
    the line."""
    rows = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            rows.append((number, [float(x) for x in line.split()]))
        except ValueError:
            raise FormatError(
                f"{origin} line {number}: not a row of numbers: {line.strip()[:60]!r}"
            ) from None
    if len(rows) not in (7, 8):
        raise FormatError(f"{origin}: expected 7 or 8 rows (K 3, R 3, t 1, D 1), found {len(rows)}")
    for i, width in enumerate([3, 3, 3, 3, 3, 3, 3]):
        number, values = rows[i]
        if len(values) != width:
            raise FormatError(f"{origin} line {number}: expected {width} numbers, found {len(values)}")
    distortion = rows[7][1] if len(rows) == 8 else []
    if len(distortion) > 5:
        raise FormatError(f"{origin} line {rows[7][0]}: at most 5 distortion values, found {len(distortion)}")
    K = np.array([r[1] for r in rows[0:3]])
    R = np.array([r[1] for r in rows[3:6]])
    t = np.array(rows[6][1])
    try:
        return Camera(K, R, t, np.array(distortion))
    except CalibrationError as exc:
        raise CalibrationError(f"{origin}: {exc}") from None


def read_krtd(path: Path, width_px: int | None = None, height_px: int | None = None) -> Camera:
    """The camera of a KRTD file, with its image size where given."""
    camera = parse_krtd(read_text(path, "camera"), str(path))
    if width_px is None:
        return camera
    return Camera(camera.K, camera.R, camera.t, camera.distortion, width_px, height_px)


def format_krtd(camera: Camera) -> str:
    """A camera as KRTD text, numbers at full precision."""

    def row(values) -> str:
        return " ".join(repr(float(v)) for v in values)

    blocks = [
        "\n".join(row(r) for r in camera.K),
        "\n".join(row(r) for r in camera.R),
        row(camera.t),
        row(camera.distortion),
    ]
    return "\n\n".join(blocks) + "\n"
