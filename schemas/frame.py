"""FrameMeta: what is known about one frame of the source, without its pixels."""

from pydantic import Field

from traffic3d.schemas.record import Record


class FrameMeta(Record):
    """One frame of the source. The image itself is runtime-only and never persisted."""

    source: str = Field(description="the source's description, e.g. 'video:clip.mp4'")
    timestamp_s: float = Field(ge=0, description="media time of the frame from the stream start")
    width_px: int = Field(gt=0)
    height_px: int = Field(gt=0)
