"""Typed records that pass between the stages, and their Arrow schemas.

Every stage output is a pydantic model here; `arrow.py` derives each model's Arrow schema
and converts lists of records to record batches and back, losslessly.
"""

from traffic3d.schemas.detection import Detection
from traffic3d.schemas.event import Event
from traffic3d.schemas.frame import FrameMeta
from traffic3d.schemas.ground import GroundState
from traffic3d.schemas.latency import FrameLatency
from traffic3d.schemas.record import SCHEMA_VERSION, Record
from traffic3d.schemas.track import Track, TrackState

__all__ = [
    "SCHEMA_VERSION",
    "Detection",
    "Event",
    "FrameLatency",
    "FrameMeta",
    "GroundState",
    "Record",
    "Track",
    "TrackState",
]
