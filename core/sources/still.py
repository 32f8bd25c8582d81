"""One frame to calibrate on, for `traffic3d calibrate --frame`: an image file, a video's frame,
the per-pixel median of frames spread through a video (the road without its moving traffic),
or the same from a stream URL (RTSP, HTTP: a live camera), read through cv2.VideoCapture.

A stream's median takes one frame a second for as many seconds as frames asked for, since a
live stream cannot be sought; opening and reading it give up after `STREAM_TIMEOUT_S`.
"""

from pathlib import Path

import cv2
import numpy as np

from traffic3d.core.errors import ConfigError, SourceError
from traffic3d.core.sources.capture import open_stream

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
STREAM_TIMEOUT_S = 10.0


def is_stream(source: str | Path) -> bool:
    """A URL (scheme://...), not a file path."""
    return "://" in str(source)


def read_frame(source: str | Path, index: int = 0, median: int = 0) -> np.ndarray:
    """An image file, or frame `index` of a video; with `median` >= 2, the per-pixel median of
    that many frames spread evenly through the video instead: the road with the moving
    vehicles taken out, to label markings they would hide. A stream URL gives its next frame,
    or the median of one frame a second."""
    if is_stream(source):
        if index:
            raise ConfigError(f"--frame-index {index}: {source} is a stream, which cannot be sought")
        return _stream(str(source), median)
    path = Path(source)
    if not path.is_file():
        raise SourceError(f"frame source {path} does not exist")
    image = cv2.imread(str(path)) if path.suffix.lower() in IMAGE_SUFFIXES else None
    if image is not None:
        if median >= 2:
            raise ConfigError(f"--frame-median {median}: {path} is an image, not a video")
        return image
    capture = cv2.VideoCapture(str(path))
    try:
        if median < 2:
            capture.set(cv2.CAP_PROP_POS_FRAMES, index)
            ok, image = capture.read()
            if not ok:
                raise SourceError(f"{path}: frame {index} cannot be decoded")
            return image
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        if count < median:
            raise SourceError(f"{path}: {count} frames, too few for a median of {median}")
        frames = []
        for k in np.linspace(0, count - 1, median).round().astype(int).tolist():
            capture.set(cv2.CAP_PROP_POS_FRAMES, k)
            ok, image = capture.read()
            if ok:
                frames.append(image)
        return _median(frames, median, str(path))
    finally:
        capture.release()


def require_size(image: np.ndarray, width_px: int, height_px: int, frame: str | Path, against: str) -> None:
    """A frame drawn on or read for a calibration must be the size the calibration's pixels
    are of: a frame of another camera, or of another resolution of the same one, would place
    every segment and grid line somewhere else without a word."""
    h, w = image.shape[:2]
    if (w, h) != (width_px, height_px):
        raise ConfigError(f"--frame {frame} is {w}x{h}, but {against} is {width_px}x{height_px}")


def frame_name(source: str | Path, index: int = 0, median: int = 0) -> str:
    """How a frame chosen as `read_frame` chooses it is named in the files written from it."""
    if median >= 2:
        return f"{source} (median of {median} frames)"
    return str(source) if index == 0 else f"{source}#{index}"


def _stream(url: str, median: int) -> np.ndarray:
    capture = open_stream(url, STREAM_TIMEOUT_S)
    try:
        if not capture.isOpened():
            raise SourceError(f"stream {url} cannot be opened")
        every = max(1, round(capture.get(cv2.CAP_PROP_FPS) or 25.0))  # one frame a second
        frames = []
        for k in range(every * max(median - 1, 0) + 1):
            ok, image = capture.read()
            if not ok:
                break
            if k % every == 0:
                frames.append(image)
        if median < 2:
            if not frames:
                raise SourceError(f"stream {url} gives no frame")
            return frames[0]
        return _median(frames, median, f"stream {url}")
    finally:
        capture.release()


def _median(frames: list[np.ndarray], wanted: int, where: str) -> np.ndarray:
    if len(frames) < max(2, wanted // 2):
        raise SourceError(f"{where}: only {len(frames)} of {wanted} frames for the median decode")
    return np.median(np.stack(frames), axis=0).astype(np.uint8)


def frame_source(text: str) -> str | Path:
    """A `--frame` argument: a stream URL as written (a Path would fold its `//`), else a path."""
    return text if is_stream(text) else Path(text)
