"""Records: validation at the boundary and the lossless Arrow round trip."""

import math

import pyarrow as pa
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from traffic3d.core.runtime.eventlog import LogWriter, finish_log, read_records
from traffic3d.schemas import (
    SCHEMA_VERSION,
    Detection,
    Event,
    FrameLatency,
    FrameMeta,
    GroundState,
    Track,
    TrackState,
)
from traffic3d.schemas.arrow import arrow_schema, from_table, to_batch

finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e9, max_value=1e9)
frames = st.integers(0, 2**40)
point = st.tuples(finite, finite)
box = st.tuples(finite, finite, finite, finite)
unit = st.floats(0, 1)

frame_metas = st.builds(
    FrameMeta,
    frame=frames,
    source=st.text(min_size=1),
    timestamp_s=st.floats(0, 1e7),
    width_px=st.integers(1, 10000),
    height_px=st.integers(1, 10000),
)
detections = st.builds(
    Detection,
    frame=frames,
    box_px=box,
    score=unit,
    class_name=st.sampled_from(["car", "bus", "truck"]),
    contour_px=st.none() | st.lists(point, max_size=8),
    appearance=st.none() | st.lists(finite, max_size=8),
)
tracks = st.builds(
    Track,
    frame=frames,
    track_id=st.integers(0, 2**40),
    box_px=box,
    state=st.sampled_from(TrackState),
    class_name=st.text(min_size=1),
    velocity_pxps=st.none() | point,
    contour_px=st.none() | st.lists(point, max_size=8),
)
valid_states = st.builds(
    GroundState,
    frame=frames,
    track_id=st.integers(0, 10**6),
    valid=st.just(True),
    x_m=finite,
    y_m=finite,
    vx_mps=st.none() | finite,
    vy_mps=st.none() | finite,
    speed_mps=st.none() | st.floats(0, 1e3),
    heading_rad=st.none() | finite,
    footprint_m=st.none() | st.lists(point, min_size=4, max_size=4),
)
invalid_states = st.builds(
    GroundState,
    frame=frames,
    track_id=st.integers(0, 10**6),
    valid=st.just(False),
    invalid_reason=st.sampled_from(["above the horizon", "behind the camera"]),
)
events = st.builds(
    Event,
    frame=frames,
    event_type=st.text(min_size=1),
    start_frame=st.integers(0, 1000),
    end_frame=st.integers(1000, 2000),
    track_ids=st.lists(st.integers(0, 10**6), min_size=1, max_size=3),
    score=unit,
    attributes=st.dictionaries(st.text(), finite, max_size=4),
)

ROUND_TRIPS = [
    pytest.param(FrameMeta, frame_metas, id="frame metadata survives Arrow"),
    pytest.param(Detection, detections, id="detections survive Arrow"),
    pytest.param(Track, tracks, id="tracks survive Arrow"),
    pytest.param(GroundState, valid_states | invalid_states, id="ground states survive Arrow"),
    pytest.param(Event, events, id="events survive Arrow"),
]


@pytest.mark.parametrize(("model", "strategy"), ROUND_TRIPS)
def test_record_to_arrow_and_back_is_lossless(model, strategy):
    @given(st.lists(strategy, max_size=6))
    def check(records):
        batch = to_batch(model, records)
        assert batch.schema.equals(arrow_schema(model), check_metadata=True)
        assert from_table(model, pa.Table.from_batches([batch], schema=batch.schema)) == records

    check()


def test_schema_carries_record_name_and_version():
    meta = arrow_schema(Track).metadata
    assert meta[b"traffic3d.record"] == b"Track"
    assert meta[b"traffic3d.schema_version"] == str(SCHEMA_VERSION).encode()


@pytest.mark.parametrize("model", [FrameMeta, Detection, Track, GroundState, Event, FrameLatency])
def test_every_column_of_a_log_says_what_it_is_in_its_arrow_metadata(model, tmp_path):
    schema = arrow_schema(model)
    for field in schema:
        assert field.metadata[b"description"].decode() == model.model_fields[field.name].description
    writer = LogWriter(tmp_path / "log.arrow", model)
    writer.close()
    finish_log(tmp_path / "log.arrow", model)
    with pa.ipc.open_file(tmp_path / "log.arrow") as reader:  # what any Arrow reader sees
        assert (
            reader.schema.field("frame").metadata[b"description"] == b"0-based frame index inside the project"
        )


def test_a_log_written_before_its_columns_were_described_is_read_and_appended_as_before(
    tmp_path, monkeypatch
):
    from traffic3d.core.runtime import eventlog

    described = arrow_schema(Track)
    bare = pa.schema([f.remove_metadata() for f in described], metadata=described.metadata)
    record = Track(frame=3, track_id=1, box_px=(0, 0, 10, 10), state="confirmed", class_name="car")
    with monkeypatch.context() as patched:  # the writer of a version before descriptions
        patched.setattr(eventlog, "arrow_schema", lambda model: bare)
        old = LogWriter(tmp_path / "old.arrow", Track)
        old.extend([record])
        old.close()
    with pa.ipc.open_stream(tmp_path / "old.arrow") as reader:
        assert reader.schema.field("frame").metadata is None
        batches = [b for b in reader if b.num_rows]
    assert read_records(tmp_path / "old.arrow", Track) == [record]
    writer = LogWriter(tmp_path / "new.arrow", Track)  # a rerun carrying the old batch over
    writer.write_batch(batches[0])
    writer.close()
    finish_log(tmp_path / "new.arrow", Track)
    assert read_records(tmp_path / "new.arrow", Track) == [record]


def test_schema_types_follow_annotations():
    schema = arrow_schema(Detection)
    assert schema.field("box_px").type == pa.list_(pa.float64(), 4)
    assert schema.field("contour_px").nullable
    assert not schema.field("frame").nullable
    assert schema.field("contour_px").type == pa.list_(pa.list_(pa.float64(), 2))


BAD_RECORDS = [
    pytest.param(
        lambda: Detection(frame=0, box_px=(0, 0, math.nan, 1), score=0.5, class_name="car"),
        id="a NaN coordinate is refused",
    ),
    pytest.param(
        lambda: Detection(frame=-1, box_px=(0, 0, 1, 1), score=0.5, class_name="car"),
        id="a negative frame is refused",
    ),
    pytest.param(
        lambda: Detection(frame=0, box_px=(0, 0, 1, 1), score=1.5, class_name="car"),
        id="a score above one is refused",
    ),
    pytest.param(
        lambda: GroundState(frame=0, track_id=1, valid=True), id="a valid ground state needs a position"
    ),
    pytest.param(
        lambda: GroundState(frame=0, track_id=1, valid=False), id="an invalid ground state needs a reason"
    ),
    pytest.param(
        lambda: GroundState(frame=0, track_id=1, valid=True, x_m=math.inf, y_m=0),
        id="an infinite position is refused",
    ),
    pytest.param(
        lambda: Event(frame=0, event_type="x", start_frame=5, end_frame=4, track_ids=[1], score=1),
        id="an event cannot end before it starts",
    ),
    pytest.param(
        lambda: Track(
            frame=0, track_id=0, box_px=(0, 0, 1, 1), state="x", class_name="car", velocity_pxps=(0, 0)
        ),
        id="an unknown track state is refused",
    ),
    pytest.param(
        lambda: FrameMeta(frame=0, source="s", timestamp_s=0, width_px=10, height_px=10, extra=1),
        id="an unknown field is refused",
    ),
]


@pytest.mark.parametrize("build", BAD_RECORDS)
def test_bad_record_is_refused_at_the_boundary(build):
    with pytest.raises(ValidationError):
        build()
