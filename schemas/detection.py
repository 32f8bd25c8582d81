"""Detection: one object found in one frame by the detector stage."""

from pydantic import Field

from traffic3d.schemas.record import BoxPx, PointPx, Record


class Detection(Record):
    """A detected object: its box, score and class, and optionally its outline and appearance."""

    box_px: BoxPx = Field(description="the box (x1, y1, x2, y2) in pixels, origin at the top-left")
    score: float = Field(ge=0, le=1, description="the detector's confidence, 0 to 1")
    class_name: str = Field(min_length=1, description="COCO class name: car, bus, truck, ...")
    contour_px: list[PointPx] | None = Field(
        None, description="outline polygon in pixels (feeds the 3D box), None when unknown"
    )
    appearance: list[float] | None = Field(
        None, description="appearance embedding for re-identification, None when the detector has none"
    )
