"""The base of every persisted record: frozen, strict about unknown fields, no NaN or infinity."""

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

# Bumped whenever a record's fields change meaning or type; logs written with another version
# are refused by the reader rather than misread.
SCHEMA_VERSION = 3

BoxPx = tuple[float, float, float, float]
"""An axis-aligned image box (x1, y1, x2, y2) in pixels, origin at the top-left."""

PointPx = tuple[float, float]
"""An image point (u, v) in pixels."""

PointM = tuple[float, float]
"""A road-plane point (x, y) in metres."""

FrameIndex = Annotated[int, Field(ge=0, description="0-based frame index inside the project")]


class Record(BaseModel):
    """Base class of the stage records. Every record says which frame it belongs to."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    frame: FrameIndex
