"""Test event detector: one 'dwell' event per track once it has been seen for N frames, and one
'track_open_at_end' per track still open when the stream ends (stateful)."""

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Event


class DwellConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    frames: int = Field(10, ge=1, description="frames a track must be seen before its event")


class DwellEvents:
    name = "dwell"
    config_model = DwellConfig

    def __init__(self, config: DwellConfig):
        self.frames = config.frames

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.first_seen: dict[int, int] = {}
        self.reported: set[int] = set()

    @hookimpl
    def traffic3d_detect_events(self, frame, states):
        events = []
        for s in states:
            start = self.first_seen.setdefault(s.track_id, frame.frame)
            if s.track_id not in self.reported and frame.frame - start + 1 >= self.frames:
                self.reported.add(s.track_id)
                events.append(
                    Event(
                        frame=frame.frame,
                        event_type="dwell",
                        start_frame=start,
                        end_frame=frame.frame,
                        track_ids=[s.track_id],
                        score=1.0,
                        attributes={"x_m": s.x_m},
                    )
                )
        return events

    @hookimpl
    def traffic3d_stream_end(self, last_frame):
        if last_frame is None:
            return []
        return [
            Event(
                frame=last_frame.frame,
                event_type="track_open_at_end",
                start_frame=start,
                end_frame=last_frame.frame,
                track_ids=[track_id],
                score=0.5,
            )
            for track_id, start in sorted(self.first_seen.items())
        ]


traffic3d_plugin = DwellEvents
