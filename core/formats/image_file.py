"""Reading an image file that must be there: a missing or unreadable one is a one-line error."""

from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.errors import FormatError


def read_image(path: Path, what: str, flags: int = cv2.IMREAD_COLOR) -> np.ndarray:
    """The image at `path` (BGR, or grey with `cv2.IMREAD_GRAYSCALE`); `what` names it in the error."""
    image = cv2.imread(str(path), flags) if Path(path).is_file() else None
    if image is None:
        raise FormatError(f"{what} {path}: no such image, or not one OpenCV reads")
    return np.asarray(image)
