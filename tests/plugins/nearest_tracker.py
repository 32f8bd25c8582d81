"""Test tracker: continue the nearest track within a radius, else start one (stateful)."""

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Track, TrackState


class NearestConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    radius_px: float = Field(30.0, gt=0)
    confirm_frames: int = Field(2, ge=1)


class NearestTracker:
    name = "nearest"
    config_model = NearestConfig

    def __init__(self, config: NearestConfig):
        self.config = config

    @hookimpl
    def traffic3d_stream_start(self, stream):
        self.tracks: dict[int, tuple[float, float, int, float]] = {}  # id -> (u, v, hits, t)
        self.next_id = 0

    @hookimpl
    def traffic3d_track(self, frame, detections):
        out = []
        free = dict(self.tracks)
        for d in detections:
            u, v = (d.box_px[0] + d.box_px[2]) / 2, d.box_px[3]
            best = min(free, key=lambda k: (free[k][0] - u) ** 2 + (free[k][1] - v) ** 2, default=None)
            if best is not None and abs(free[best][0] - u) + abs(free[best][1] - v) <= self.config.radius_px:
                pu, pv, hits, t = free.pop(best)
                dt = max(frame.timestamp_s - t, 1e-6)
                velocity = ((u - pu) / dt, (v - pv) / dt)
                track_id = best
            else:
                track_id, hits, velocity = self.next_id, 0, (0.0, 0.0)
                self.next_id += 1
            self.tracks[track_id] = (u, v, hits + 1, frame.timestamp_s)
            state = TrackState.CONFIRMED if hits + 1 >= self.config.confirm_frames else TrackState.TENTATIVE
            out.append(
                Track(
                    frame=frame.frame,
                    track_id=track_id,
                    box_px=d.box_px,
                    state=state,
                    class_name=d.class_name,
                    velocity_pxps=velocity,
                )
            )
        for track_id in free:
            del self.tracks[track_id]
        return out


traffic3d_plugin = NearestTracker
