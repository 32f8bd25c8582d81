"""FrameMeta: what is known about one frame of the source, without its pixels."""

from pydantic import Field

from traffic3d.schemas.record import Record


class FrameMeta(Record):
    """One frame of the source. The image itself is runtime-only and never persisted."""

    source: str = Field(description="the source's description, e.g. 'video:clip.mp4'")
    timestamp_s: float = Field(ge=0, description="media time of the frame from the stream start")
    width_px: int = Field(gt=0, description="the frame's width in pixels")
    height_px: int = Field(gt=0, description="the frame's height in pixels")
    camera_moved: bool | None = Field(
        None,
        description="whether the camera has left the view it held at the stream's start (the view it "
        "was calibrated in); None where the view was not checked (`core/sources/view_guard.py`)",
    )
    view_epoch: int | None = Field(
        None, ge=0, description="the view the camera holds: 0 its first, one more for each new view adopted"
    )
    view_zoom: float | None = Field(
        None, gt=0, description="the last check's zoom against that view (1: none)"
    )
    view_shift_px: float | None = Field(None, ge=0, description="the last check's shift of the image centre")
    view_rotation_deg: float | None = Field(None, description="the last check's turn about the optical axis")
