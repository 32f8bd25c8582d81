"""FrameLatency: how long a frame took from capture to the end of the event stage."""

from pydantic import Field

from traffic3d.schemas.record import Record


class FrameLatency(Record):
    """Written by the runner as each frame leaves the event stage (not by a plugin)."""

    latency_s: float = Field(
        ge=0, description="from the source handing the frame over to its events being known"
    )
