"""Test projector: ground position = bottom centre pixel times a fixed scale (stateless)."""

import math

from pydantic import BaseModel, ConfigDict, Field

from traffic3d.core.hooks import hookimpl
from traffic3d.schemas import GroundState, TrackState


class PixelScaleConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    metres_per_px: float = Field(0.1, gt=0)
    footprints: bool = Field(False, description="each state's footprint: its box's corners, scaled")


class PixelScaleProjector:
    name = "pixel_scale"
    config_model = PixelScaleConfig

    def __init__(self, config: PixelScaleConfig):
        self.scale = config.metres_per_px
        self.footprints = config.footprints

    @hookimpl
    def traffic3d_project(self, frame, tracks):
        states = []
        for t in tracks:
            if t.state is not TrackState.CONFIRMED:
                continue
            vx, vy = t.velocity_pxps[0] * self.scale, -t.velocity_pxps[1] * self.scale
            x1, y1, x2, y2 = (v * self.scale for v in t.box_px)
            footprint = [(x1, -y2), (x2, -y2), (x2, -y1), (x1, -y1)] if self.footprints else None
            states.append(
                GroundState(
                    frame=frame.frame,
                    track_id=t.track_id,
                    valid=True,
                    x_m=(t.box_px[0] + t.box_px[2]) / 2 * self.scale,
                    y_m=-t.box_px[3] * self.scale,
                    vx_mps=vx,
                    vy_mps=vy,
                    speed_mps=math.hypot(vx, vy),
                    heading_rad=math.atan2(vy, vx),
                    footprint_m=footprint,
                )
            )
        return states


traffic3d_plugin = PixelScaleProjector
