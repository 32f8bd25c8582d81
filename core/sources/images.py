"""A folder of images, read in name order, at a configured frame rate."""

import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from pydantic import ConfigDict, Field

from traffic3d.core.errors import SourceError, Traffic3dWarning
from traffic3d.core.hooks import StreamInfo
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.core.sources.base import Source
from traffic3d.core.sources.native_stderr import captured_stderr
from traffic3d.core.sources.view_guard import GuardedSourceConfig
from traffic3d.schemas import FrameMeta

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp"}


def image_files(folder: Path, pattern: str = "*") -> list[Path]:
    """The images of a folder that `pattern` matches, in name order: frame k is the k-th."""
    return sorted(p for p in folder.glob(pattern) if p.suffix.lower() in IMAGE_SUFFIXES)


class ImagesSourceConfig(GuardedSourceConfig):
    """A folder of still images as a source, read in name order at a given frame rate."""

    model_config = ConfigDict(extra="forbid")
    kind: Literal["images"]
    path: ConfigPath
    fps: float = Field(30.0, gt=0, description="frame rate the images were taken at")
    pattern: str = Field("*", description="glob of the files to read inside the folder")


class ImageFolderSource(Source):
    """The frames of a folder of images; an image that cannot be read is named."""

    def __init__(self, config: ImagesSourceConfig):
        super().__init__()
        self.folder = config.path
        self.description = f"images:{self.folder}"
        if not self.folder.is_dir():
            raise SourceError(f"image folder {self.folder} does not exist")
        self.files = image_files(self.folder, config.pattern)
        if not self.files:
            raise SourceError(f"image folder {self.folder} holds no images matching '{config.pattern}'")
        first = self._read(0)
        height, width = first.shape[:2]
        self.info = StreamInfo(self.description, config.fps, width, height)
        self.frames_total = len(self.files)

    def _read(self, index: int) -> np.ndarray:
        path = self.files[index]
        with captured_stderr() as complaints:
            image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise SourceError(f"image {path} (frame {index}) cannot be decoded")
        if complaints:
            warnings.warn(
                f"image {path} (frame {index}) is damaged, decoded in part: {complaints[0]}",
                Traffic3dWarning,
                stacklevel=2,
            )
        return image

    def read(self) -> Iterator[tuple[FrameMeta, np.ndarray]]:
        """Yield the images in name order, one frame each."""
        for index in range(len(self.files)):
            image = self._read(index)
            height, width = image.shape[:2]
            meta = FrameMeta(
                frame=index,
                source=self.description,
                timestamp_s=index / self.info.fps,
                width_px=width,
                height_px=height,
            )
            yield meta, image
