"""Four no-op stage plugins for the spine's overhead benchmark.

Each passes a fixed number of records per frame on. With `fresh_records: true` every record is
built (and validated by pydantic) anew each frame, as a real plugin does; with `false` each stage
builds its records once and hands the same ones on every frame, which leaves the cost of the
spine itself: source, hook calls, Arrow conversion and writing.
"""

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import Detection, GroundState, Track, TrackState


class NoopSettings(BaseModel):
    """How many records a no-op stage emits a frame, and whether it builds them new each frame."""

    model_config = ConfigDict(extra="forbid")
    records: int = Field(20, ge=0, description="records emitted per frame")
    fresh_records: bool = Field(True, description="build new records every frame")


class _Noop:
    config_model = NoopSettings

    def __init__(self, config: NoopSettings):
        self.n = config.records
        self.fresh = config.fresh_records
        self._cache: list | None = None

    def output(self, build):
        if self.fresh:
            return build()
        if self._cache is None:
            self._cache = build()
        return self._cache


class NoopDetector(_Noop):
    """A detector that emits `records` fixed boxes a frame and reads no pixel."""

    name = "noop_detector"

    @hookimpl
    def traffic3d_detect(self, frame, image):
        return self.output(
            lambda: [
                Detection(
                    frame=frame.frame, box_px=(10.0 * i, 5.0, 10.0 * i + 8, 20.0), score=0.9, class_name="car"
                )
                for i in range(self.n)
            ]
        )


class NoopTracker(_Noop):
    """A tracker that turns each detection into a confirmed track of the same index."""

    name = "noop_tracker"

    @hookimpl
    def traffic3d_track(self, frame, detections):
        return self.output(
            lambda: [
                Track(
                    frame=d.frame,
                    track_id=i,
                    box_px=d.box_px,
                    state=TrackState.CONFIRMED,
                    class_name=d.class_name,
                    velocity_pxps=(1.0, 0.0),
                )
                for i, d in enumerate(detections)
            ]
        )


class NoopProjector(_Noop):
    """A projector that puts each track at a fixed road position."""

    name = "noop_projector"

    @hookimpl
    def traffic3d_project(self, frame, tracks):
        return self.output(
            lambda: [
                GroundState(
                    frame=t.frame,
                    track_id=t.track_id,
                    valid=True,
                    x_m=t.box_px[0],
                    y_m=1.0,
                    vx_mps=1.0,
                    vy_mps=0.0,
                    speed_mps=1.0,
                    heading_rad=0.0,
                )
                for t in tracks
            ]
        )


class NoopEvents(_Noop):
    """An event detector that finds nothing."""

    name = "noop_events"

    @hookimpl
    def traffic3d_detect_events(self, frame, states):
        return []
