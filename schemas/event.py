"""Event: a traffic event decided by an event-detector plugin."""

from typing import Self

from pydantic import Field, model_validator

from traffic3d.schemas.record import FrameIndex, Record

ONGOING = "ongoing"
"""The attribute (1.0) of an event reported while it is still going on (a vehicle still at rest);
the same event is reported again, complete, when it ends."""


class Event(Record):
    """One event. `frame` is the frame at which it was emitted (its end was known then, or, for
    an event with the `ongoing` attribute, the frame up to which it is known)."""

    event_type: str = Field(min_length=1, description="ActEV name, e.g. vehicle_turns_left")
    start_frame: FrameIndex
    end_frame: FrameIndex
    track_ids: list[int] = Field(min_length=1, description="the tracks of the vehicles taking part")
    score: float = Field(ge=0, le=1, description="how sure the rule is, 0 to 1 (ActEV's presence confidence)")
    attributes: dict[str, float] = Field(
        default_factory=dict, description="measured quantities, e.g. turn_angle_deg"
    )
    start_s: float | None = Field(
        None, ge=0, description="media time of start_frame from the stream's start (the run stamps it)"
    )
    end_s: float | None = Field(None, ge=0, description="media time of end_frame (the run stamps it)")

    @property
    def ongoing(self) -> bool:
        """Whether this is the early report of an event still going on (see `ONGOING`)."""
        return self.attributes.get(ONGOING) == 1.0

    @model_validator(mode="after")
    def _ordered_span(self) -> Self:
        if self.end_frame < self.start_frame:
            raise ValueError(f"end_frame {self.end_frame} is before start_frame {self.start_frame}")
        return self
