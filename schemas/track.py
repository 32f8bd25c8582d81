"""Track: one tracked object in one frame, as the tracker stage reports it."""

from enum import StrEnum

from pydantic import Field

from traffic3d.schemas.record import BoxPx, PointPx, Record


class TrackState(StrEnum):
    """A track's state in its tracker: tentative (not yet confirmed), confirmed, or lost (coasting unseen)."""

    TENTATIVE = "tentative"
    CONFIRMED = "confirmed"
    LOST = "lost"


class Track(Record):
    """A track's state after this frame: box, lifecycle state, and image velocity."""

    track_id: int = Field(ge=0, description="the track's identity, unique within a run")
    box_px: BoxPx = Field(description="the filtered box (x1, y1, x2, y2) in pixels after this frame")
    state: TrackState = Field(description="tentative, confirmed or lost (coasting unseen)")
    class_name: str = Field(min_length=1, description="the class of its detections: car, bus, truck, ...")
    velocity_pxps: tuple[float, float] | None = Field(
        None, description="image velocity of the box's bottom centre, pixels per second; None when unknown"
    )
    contour_px: list[PointPx] | None = Field(None, description="latest matched outline, if any")
