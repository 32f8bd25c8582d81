"""GroundState: a tracked vehicle lifted onto the road plane, in metres."""

from typing import Self

from pydantic import Field, model_validator

from traffic3d.schemas.record import PointM, Record


class GroundState(Record):
    """Position, velocity, heading and footprint of one track on the road plane z = 0.

    A state that could not be projected (at or above the horizon, behind the camera) has
    `valid = False`, a reason, and no position: never a NaN.
    """

    track_id: int = Field(ge=0, description="the track this is the road state of")
    valid: bool = Field(description="whether the track has a road position this frame")
    invalid_reason: str | None = Field(
        None, description="why it has none (at or above the horizon, cut by the image border, ...)"
    )
    x_m: float | None = Field(None, description="road position in the camera's road frame, metres")
    y_m: float | None = Field(None, description="road position in the camera's road frame, metres")
    vx_mps: float | None = Field(None, description="velocity on the road, metres per second")
    vy_mps: float | None = Field(None, description="velocity on the road, metres per second")
    speed_mps: float | None = Field(None, ge=0, description="speed on the road, metres per second")
    heading_rad: float | None = Field(None, description="direction of motion, counter-clockwise from +x")
    position_sigma_m: float | None = Field(
        None,
        ge=0,
        description="standard error of the position on the road, from the image noise through the camera",
    )
    footprint_m: list[PointM] | None = Field(
        None, description="the four footprint corners on the road, when a 3D box was fitted"
    )

    @property
    def position_m(self) -> tuple[float, float]:
        """(x_m, y_m) of a valid state; an invalid one has no position."""
        if self.x_m is None or self.y_m is None:
            raise ValueError(
                f"track {self.track_id} at frame {self.frame} has no position: {self.invalid_reason}"
            )
        return self.x_m, self.y_m

    @model_validator(mode="after")
    def _valid_means_positioned(self) -> Self:
        positioned = self.x_m is not None and self.y_m is not None
        if self.valid and not positioned:
            raise ValueError("a valid ground state needs x_m and y_m")
        if not self.valid and self.invalid_reason is None:
            raise ValueError("an invalid ground state needs an invalid_reason")
        return self
