"""`kpf_tracks`: annotated tracks from a KPF file (MEVA), as a perfect tracker would report them.

Ignores the detections it is given. For every frame it reports the annotated objects of the
chosen types whose track spans that frame, boxes linearly interpolated between annotated
frames, as confirmed tracks with no image velocity (the projector then measures velocity from
ground positions). KPF ids can exceed the int range of other tools; they are kept as given.
"""

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.formats.kpf import boxes_by_frame
from traffic3d.core.hooks import hookimpl
from traffic3d.core.runtime.config_paths import ConfigPath
from traffic3d.schemas import Track, TrackState


class KpfTracksConfig(BaseModel):
    """Which annotated KPF tracks to report."""

    model_config = ConfigDict(extra="forbid")
    geom: ConfigPath = Field(description="the KPF geom.yml (per-frame boxes)")
    types: ConfigPath = Field(description="the KPF types.yml (object types)")
    object_types: list[str] = Field(default_factory=lambda: ["vehicle"], description="types to report")
    class_name: str = Field("car", description="class name given to the reported tracks")


class KpfTracks:
    """The annotated KPF tracks of each frame as confirmed tracks: perfect tracking, for the event rules alone
    (`bench meva`)."""

    name = "kpf_tracks"
    config_model = KpfTracksConfig

    def __init__(self, config: KpfTracksConfig):
        self.config = config
        self.by_frame = boxes_by_frame(config.geom, config.types, set(config.object_types))

    @hookimpl
    def traffic3d_track(self, frame, detections):
        return [
            Track(
                frame=frame.frame,
                track_id=track_id,
                box_px=box,
                state=TrackState.CONFIRMED,
                class_name=self.config.class_name,
            )
            for track_id, box in self.by_frame.get(frame.frame, ())
        ]


traffic3d_plugin = KpfTracks
