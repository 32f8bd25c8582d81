"""The operator's page reads a run's logs by frame through an index of their batches: what a
live log appends is indexed as it comes (a batch half written waits for its other half), a log
rewritten as a file when its run completes is indexed again, a damaged batch ends the index with
a warning, and only the batches asked for become records."""

import warnings

import pytest

from traffic3d.core.runtime import log_index
from traffic3d.core.runtime.eventlog import LogWarning, LogWriter, finish_log
from traffic3d.core.runtime.log_index import FrameIndexedLog
from traffic3d.schemas import GroundState, Track


def _track(frame: int, track_id: int) -> Track:
    return Track(
        frame=frame,
        track_id=track_id,
        box_px=(frame, 0.0, frame + 10.0, 10.0),
        state="confirmed",
        class_name="car",
    )


def _expected(frames, per_frame=3):
    return {f: [_track(f, k) for k in range(per_frame)] for f in frames}


def _write_chunks(writer, chunks, per_frame=3):
    for chunk in chunks:
        writer.extend([_track(f, k) for f in chunk for k in range(per_frame)])
        writer.flush()


def test_a_live_log_is_indexed_as_it_grows_and_again_when_its_run_completes(tmp_path):
    path = tmp_path / "tracks.arrow"
    writer = LogWriter(path, Track)
    log = FrameIndexedLog(path, Track, cached_batches=2)
    log.update()
    assert len(log) == 0 and log.get(0) == []
    chunks = [range(8 * k, 8 * k + 8) for k in range(12)]
    for k in range(0, 12, 3):
        _write_chunks(writer, chunks[k : k + 3])
        log.update()
        assert len(log) == k + 3
        for f in (0, 8 * k, 8 * k + 23):
            assert log.get(f) == _expected([f])[f]
    assert log.get(96) == [] and log.get(-1) == [] and log.get(96, default=["none"]) == ["none"]
    writer.close()
    finish_log(path, Track)  # the run completed: a file, replacing the stream
    log.update()
    assert len(log) == 12 and all(log.get(f) == _expected([f])[f] for f in range(0, 96, 7))


def test_a_batch_half_written_waits_for_its_other_half(tmp_path):
    whole, torn = tmp_path / "whole.arrow", tmp_path / "torn.arrow"
    writer = LogWriter(whole, Track)
    _write_chunks(writer, [range(0, 8)])
    size = whole.stat().st_size
    _write_chunks(writer, [range(8, 16)])
    writer.close()
    data = whole.read_bytes()
    middle = size + (len(data) - size) // 2
    torn.write_bytes(data[:middle])
    log = FrameIndexedLog(torn, Track)
    log.update()
    assert len(log) == 1 and log.get(3) == _expected([3])[3] and log.get(9) == []
    with torn.open("ab") as handle:
        handle.write(data[middle:])
    log.update()
    assert len(log) == 2 and log.get(9) == _expected([9])[9]


@pytest.mark.parametrize("form", ["stream", "file"])
def test_a_damaged_batch_ends_the_index_with_a_warning_and_what_came_before_is_shown(tmp_path, form):
    """The second of three batches carries a checksum its bytes do not match."""
    import pyarrow as pa

    from traffic3d.core.runtime.eventlog import CHECKSUM_KEY, _checksum
    from traffic3d.schemas.arrow import arrow_schema, to_batch

    path = tmp_path / "tracks.arrow"
    schema = arrow_schema(Track)
    batches = [
        to_batch(Track, [_track(f, k) for f in range(8 * c, 8 * c + 8) for k in range(3)]) for c in range(3)
    ]
    with pa.OSFile(str(path), "wb") as sink:
        writer = pa.ipc.new_stream(sink, schema) if form == "stream" else pa.ipc.new_file(sink, schema)
        for c, batch in enumerate(batches):
            crc = "0" if c == 1 else _checksum(batch)
            writer.write_batch(batch, custom_metadata={CHECKSUM_KEY: crc})
        writer.close()
    log = FrameIndexedLog(path, Track)
    where = "batch 1" if form == "file" else "the batch at byte"
    with pytest.warns(
        LogWarning,
        match=rf"tracks.arrow: {where}.* is damaged: its checksum differs; the records after it are not shown",
    ):
        log.update()
    assert log.get(3) == _expected([3])[3] and log.get(10) == [] and log.get(20) == []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log.update()  # the index stays ended, without a second warning


def test_only_the_batches_asked_for_become_records_and_a_few_are_kept(tmp_path, monkeypatch):
    path = tmp_path / "tracks.arrow"
    writer = LogWriter(path, Track)
    _write_chunks(writer, [range(8 * k, 8 * k + 8) for k in range(40)])
    writer.close()
    decoded = []
    real = log_index.from_table
    monkeypatch.setattr(
        log_index, "from_table", lambda model, batch: decoded.append(batch.num_rows) or real(model, batch)
    )
    log = FrameIndexedLog(path, Track, cached_batches=4)
    log.update()
    assert len(log) == 40 and decoded == []  # indexing makes no record
    for f in (100, 101, 103, 100):
        log.get(f)
    assert decoded == [24]  # one batch of 8 frames x 3 tracks, once
    for f in range(0, 320, 8):
        log.get(f)
    assert len(log._cache) == 4 and len(decoded) == 41


def test_a_frame_whose_records_two_batches_share_is_read_whole_from_both(tmp_path):
    path = tmp_path / "tracks.arrow"
    writer = LogWriter(path, Track)
    records = [_track(f, k) for f in range(16) for k in range(3)]
    for part in (records[:26], records[26:]):  # frame 8's three records: two in one batch, one in the next
        writer.extend(part)
        writer.flush()
    log = FrameIndexedLog(path, Track, cached_batches=1)
    log.update()
    assert len(log) == 2
    for f in (7, 8, 9, 15):
        assert log.get(f) == _expected([f])[f]


@pytest.mark.parametrize(
    "read_bytes",
    [64, 1500, 1 << 20],
    ids=["chunks smaller than a batch", "a few batches a chunk", "one chunk"],
)
def test_a_live_log_is_indexed_the_same_whatever_the_chunk_it_is_read_in(tmp_path, monkeypatch, read_bytes):
    monkeypatch.setattr(log_index, "READ_BYTES", read_bytes)
    path = tmp_path / "tracks.arrow"
    writer = LogWriter(path, Track)
    _write_chunks(writer, [range(8 * k, 8 * k + 8) for k in range(10)])
    log = FrameIndexedLog(path, Track)
    log.update()
    _write_chunks(writer, [range(80, 88)])
    writer.close()  # the stream's end marker too
    log.update()
    assert len(log) == 11 and all(log.get(f) == _expected([f])[f] for f in range(0, 88, 3))


def _state(frame: int, track_id: int, valid: bool) -> GroundState:
    if not valid:
        return GroundState(frame=frame, track_id=track_id, valid=False, invalid_reason="above the horizon")
    return GroundState(
        frame=frame, track_id=track_id, valid=True, x_m=frame - 40.0 * track_id, y_m=2.0 * frame
    )


def test_the_range_of_the_road_positions_is_kept_as_a_log_is_indexed_live_and_as_a_file(tmp_path):
    path = tmp_path / "ground.arrow"
    writer = LogWriter(path, GroundState)
    log = FrameIndexedLog(path, GroundState, extent_of=("x_m", "y_m"))
    writer.extend([_state(f, 0, valid=False) for f in range(5)])  # no position yet
    writer.flush()
    log.update()
    assert log.extent() == {}
    for first in (5, 20):
        writer.extend([_state(f, k, valid=True) for f in range(first, first + 15) for k in range(2)])
        writer.flush()
    log.update()
    assert log.extent() == {"x_m": (5.0 - 40.0, 34.0), "y_m": (10.0, 68.0)}
    writer.close()
    finish_log(path, GroundState)
    log.update()
    assert log.extent() == {"x_m": (5.0 - 40.0, 34.0), "y_m": (10.0, 68.0)}
