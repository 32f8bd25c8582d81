"""The event log: batches survive a torn tail; damage before it, and other schema versions, are
refused with the file and the batch named."""

import pyarrow as pa
import pytest

from traffic3d.core.errors import FormatError
from traffic3d.core.runtime.eventlog import (
    LogWarning,
    LogWriter,
    read_records,
    read_table,
    records_by_frame,
)
from traffic3d.schemas import Detection, Track
from traffic3d.schemas.arrow import arrow_schema


def _detections(frame: int, n: int = 3) -> list[Detection]:
    return [Detection(frame=frame, box_px=(i, 0, i + 1, 1), score=0.5, class_name="car") for i in range(n)]


def _write(path, frames=5):
    writer = LogWriter(path, Detection)
    for f in range(frames):
        writer.extend(_detections(f))
        writer.flush()
    return writer


def test_every_flushed_batch_is_readable_before_the_log_is_closed(tmp_path):
    path = tmp_path / "detections.arrow"
    writer = _write(path)
    assert read_table(path, Detection).num_rows == 15  # no close(): as after a SIGKILL
    writer.close()
    assert read_records(path, Detection)[-1] == _detections(4)[-1]


def test_a_torn_tail_after_the_committed_rows_is_left_out_with_a_warning(tmp_path):
    path = tmp_path / "detections.arrow"
    _write(path).close()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 200])
    with pytest.warns(LogWarning, match="torn batch after the 12 committed rows"):
        table = read_table(path, Detection, committed_rows=9)
    assert table.num_rows == 12


def test_a_log_cut_before_its_committed_rows_is_an_error_naming_the_batch(tmp_path):
    path = tmp_path / "detections.arrow"
    _write(path).close()
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=r"detections.arrow: batch \d \(after \d+ rows\) cannot be read"):
        read_table(path, Detection, committed_rows=15)
    with pytest.raises(FormatError, match="cannot be read"):
        read_table(path, Detection)  # no committed count: the log must be whole


@pytest.mark.parametrize("offset", [0.3, 0.5, 0.7, 0.9])
def test_flipped_bytes_inside_a_log_are_an_error_not_a_shorter_log(tmp_path, offset):
    path = tmp_path / "detections.arrow"
    _write(path).close()
    data = bytearray(path.read_bytes())
    at = int(len(data) * offset)
    data[at : at + 4] = bytes(b ^ 0x5A for b in data[at : at + 4])
    path.write_bytes(bytes(data))
    with pytest.raises(FormatError, match=r"detections.arrow: (batch|not an Arrow)"):
        read_table(path, Detection, committed_rows=15)


def test_a_log_with_no_batch_yet_is_an_empty_log(tmp_path):
    path = tmp_path / "detections.arrow"
    LogWriter(path, Detection)  # never flushed nor closed: a run killed before its first batch
    assert read_table(path, Detection, committed_rows=0).num_rows == 0


def test_a_missing_log_is_a_one_line_error(tmp_path):
    with pytest.raises(FormatError, match=r"log .*detections.arrow does not exist"):
        read_table(tmp_path / "detections.arrow", Detection)


def test_a_log_of_another_schema_version_is_refused(tmp_path):
    path = tmp_path / "detections.arrow"
    schema = arrow_schema(Detection).with_metadata(
        {"traffic3d.record": "Detection", "traffic3d.schema_version": "0"}
    )
    with pa.OSFile(str(path), "wb") as sink, pa.ipc.new_stream(sink, schema):
        pass
    with pytest.raises(FormatError, match="schema version 0"):
        read_table(path, Detection)


def test_a_log_of_another_record_type_is_refused(tmp_path):
    path = tmp_path / "detections.arrow"
    _write(path).close()
    with pytest.raises(FormatError, match="holds Detection records, expected Track"):
        read_table(path, Track)


def test_a_file_that_is_not_a_log_is_refused(tmp_path):
    path = tmp_path / "detections.arrow"
    path.write_text("hello")
    with pytest.raises(FormatError, match="not an Arrow stream log"):
        read_table(path, Detection)


def test_records_are_grouped_by_frame_with_empty_frames_kept(tmp_path):
    path = tmp_path / "detections.arrow"
    writer = LogWriter(path, Detection)
    writer.extend(_detections(0, 2) + _detections(3, 1))
    writer.close()
    groups = list(records_by_frame(read_table(path, Detection), Detection, [0, 1, 2, 3]))
    assert [len(g) for g in groups] == [2, 0, 0, 1]
