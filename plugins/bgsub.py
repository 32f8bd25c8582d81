"""`bgsub`: moving vehicles by background subtraction, for fixed cameras, with no weights at all.

OpenCV's MOG2 (Zivkovic 2004) or KNN model of the background, run at `scale` of the frame; its
shadow pixels (marked 127) are dropped; an opening removes speckle and a closing fills the
vehicle; connected components larger than `min_area_px` (in full-frame pixels) become car
detections with their outline polygon (which feeds the 3D box) and, for Deep SORT, a colour
histogram of the masked region as appearance vector. The first `warmup_frames` frames only
teach the background. An optional region-of-interest mask (white = keep) restricts detection.

A model learns what stands still: MOG2 takes a new colour for background once its weight
has grown past a tenth or so, so a vehicle that stops fades into the background after a tenth
to a quarter of `history` frames (about 1 s at the default 500 and 30 fps), or of the frames
seen so far while fewer (MOG2 learns its first frames at 1/n, so a warm-up is as quick at any
history). To see stops, starts and stopped vehicles, give it a longer history: 3000 keeps a
stopped vehicle for 10-25 s once the stream is that old, and adapts to a change of light as
much more slowly.

A model learns whatever it is shown, and a PTZ camera zoomed onto an incident shows it another
view: learned for long enough (MOG2 keeps the old view as a second colour of each pixel for a
while: 0.6 of `history` leaves it, 4 times `history` has forgotten it), that view is the
background the camera comes back to, and the real one reads as foreground all over until it
is learned again (`tests/test_view_guard.py`).
So while the
source's view guard says the camera has moved (`FrameMeta.camera_moved`), the model is not fed
and nothing is detected: it takes up the first view where it left it. A new view the guard
adopts (`view_epoch`) is learned from scratch, warm-up included.
"""

from typing import Literal

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.detection.background import Background
from traffic3d.core.errors import ConfigError
from traffic3d.core.hooks import hookimpl
from traffic3d.core.runtime.config_paths import ConfigFile
from traffic3d.core.sources.view_guard import ViewEpoch
from traffic3d.schemas import Detection


class BgSubConfig(BaseModel):
    """The background-subtraction detector's settings."""

    model_config = ConfigDict(extra="forbid")
    method: Literal["mog2", "knn"] = Field("mog2", description="OpenCV background model")
    scale: float = Field(0.5, gt=0, le=1, description="processing scale of the frame")
    history: int = Field(
        500,
        ge=1,
        description="frames the background model remembers; a stopped vehicle fades into it after a tenth to a quarter",
    )
    var_threshold: float = Field(
        25.0,
        gt=0,
        description="MOG2: squared Mahalanobis distance that is foreground (5 sigma: above codec noise)",
    )
    shadows: bool = Field(True, description="detect shadows and drop them")
    warmup_frames: int = Field(30, ge=0, description="frames that only train the background")
    min_area_px: float = Field(150.0, ge=1, description="smallest blob, in full-frame pixels")
    open_px: int = Field(3, ge=1, description="opening kernel, in processed pixels")
    close_px: int = Field(7, ge=1, description="closing kernel, in processed pixels")
    roi_mask: ConfigFile | None = Field(
        None, description="image whose white pixels are the region of interest"
    )
    appearance_bins: int = Field(
        8, ge=0, description="hue and saturation bins of the appearance histogram (0: none)"
    )
    class_name: str = Field("car", description="class given to every blob")


class BackgroundSubtraction:
    """Foreground blobs of a background model as vehicle detections."""

    name = "bgsub"
    config_model = BgSubConfig
    resume_warmup_frames = None  # the model never quite forgets a frame: a resume replays them all

    def __init__(self, config: BgSubConfig):
        self.config = config

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.stream = stream
        self.view = ViewEpoch()
        self._new_model(stream)

    def _new_model(self, stream) -> None:
        c = self.config
        roi = None
        if c.roi_mask is not None:
            grey = cv2.imread(str(c.roi_mask), cv2.IMREAD_GRAYSCALE)
            if grey is None:
                raise ConfigError(f"detector.bgsub.roi_mask {c.roi_mask} cannot be read as an image")
            roi = grey > 127
        self.background = Background(
            stream.width_px,
            stream.height_px,
            c.scale,
            c.method,
            c.history,
            c.var_threshold,
            c.shadows,
            c.open_px,
            c.close_px,
            roi,
        )
        self.size = self.background.size
        self.seen = 0

    def foreground(self, image: np.ndarray) -> np.ndarray:
        """The cleaned foreground mask at processing scale (uint8, 0 or 255)."""
        return self.background.apply(image)

    @hookimpl
    def traffic3d_detect(self, frame, image):
        if image is None:
            raise ConfigError(f"detector bgsub needs pixels; the source gave none at frame {frame.frame}")
        if image.ndim != 3 or image.shape[0] == 0 or image.shape[1] == 0:
            raise ConfigError(f"detector bgsub: frame {frame.frame} is empty or not a colour image")
        if frame.camera_moved:
            return []  # another view: not learned, nothing in it detected
        if self.view.moved_on(frame):
            self._new_model(self.stream)  # a new view adopted: learned afresh
        mask = self.foreground(image)
        self.seen += 1
        if self.seen <= self.config.warmup_frames:
            return []
        return self.blobs(frame.frame, mask, image)

    def blobs(self, frame: int, mask: np.ndarray, image: np.ndarray) -> list[Detection]:
        """The detections of a foreground mask: its blobs of at least `min_area_px`, each with its box,
        outline and appearance features, in full-frame pixels."""
        c = self.config
        inv = 1.0 / c.scale
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        min_area = c.min_area_px * c.scale * c.scale
        hsv = (
            cv2.cvtColor(cv2.resize(image, self.size, interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2HSV)
            if c.appearance_bins
            else None
        )
        out = []
        for k in range(1, n):
            x, y, w, h, area = stats[k]
            if area < min_area:
                continue
            component = (labels[y : y + h, x : x + w] == k).astype(np.uint8)
            contours, _ = cv2.findContours(component, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            outline = max(contours, key=cv2.contourArea).reshape(-1, 2)
            hull = cv2.convexHull(outline).reshape(-1, 2)
            contour = [(float((px + x) * inv), float((py + y) * inv)) for px, py in hull]
            appearance = None
            if hsv is not None:
                patch = hsv[y : y + h, x : x + w]
                hist = cv2.calcHist(
                    [patch],
                    [0, 1],
                    component,
                    [c.appearance_bins, c.appearance_bins // 2 or 1],
                    [0, 180, 0, 256],
                )
                hist = hist.ravel()
                total = float(hist.sum())
                appearance = [float(v) for v in hist / total] if total > 0 else None
            box = (float(x * inv), float(y * inv), float((x + w) * inv), float((y + h) * inv))
            score = float(min(1.0, area / (w * h))) if w * h else 0.0  # how solid the blob is
            out.append(
                Detection(
                    frame=frame,
                    box_px=box,
                    score=score,
                    class_name=c.class_name,
                    contour_px=contour if len(contour) >= 3 else None,
                    appearance=appearance,
                )
            )
        return out


traffic3d_plugin = BackgroundSubtraction
