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

    track_id: int = Field(ge=0)
    box_px: BoxPx
    state: TrackState
    class_name: str = Field(min_length=1)
    velocity_pxps: tuple[float, float] | None = Field(
        None, description="image velocity of the box's bottom centre, pixels per second; None when unknown"
    )
    contour_px: list[PointPx] | None = Field(None, description="latest matched outline, if any")
