"""A rerun reads its input logs a batch at a time: the same frames with the same records as the
logs read whole, with only a batch's records turned into models at once, whatever the logs' size."""

import itertools

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from traffic3d.core.errors import FormatError
from traffic3d.core.runtime import log_feed
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.log_feed import batch_feed, frames_window
from traffic3d.core.runtime.run_logs import log_batches, read_log
from traffic3d.core.runtime.runner import rerun, run
from traffic3d.core.runtime.stages import FRAME_RECORD, FRAMES_LOG, STAGES
from traffic3d.schemas import Track
from traffic3d.schemas.arrow import to_batch

from .conftest import chain_config, write_yaml


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """120 frames, three tracks a frame, committed every 8 frames: 15 batches a log."""
    tmp = tmp_path_factory.mktemp("feed")
    run(
        load_config(write_yaml(tmp / "run.yaml", chain_config(tmp / "run", frames=120))),
        tmp / "run",
        quiet=True,
    )
    return tmp / "run"


def table_feed(frames_table, model, table, after, through):
    """The reference: both logs read whole, each frame's records picked from them."""
    from traffic3d.core.runtime.eventlog import records_by_frame
    from traffic3d.schemas.arrow import from_table

    frames = from_table(FRAME_RECORD, frames_window(frames_table, after, through))
    records = records_by_frame(frames_window(table, after, through), model, [f.frame for f in frames])
    return zip(frames, records, strict=True)


def _both(run_dir, stage, after, through):
    from traffic3d.core.runtime.manifest import read_manifest

    m = read_manifest(run_dir)
    whole = table_feed(
        read_log(run_dir, FRAMES_LOG, FRAME_RECORD, m),
        stage.record,
        read_log(run_dir, stage.log, stage.record, m),
        after,
        through,
    )
    batched = batch_feed(
        log_batches(run_dir, FRAMES_LOG, FRAME_RECORD, m),
        log_batches(run_dir, stage.log, stage.record, m),
        stage.record,
        after,
        through,
    )
    return list(whole), list(batched)


@pytest.mark.parametrize("stage", STAGES[:-1], ids=lambda s: s.log)
@pytest.mark.parametrize(
    "after, through", [(-1, None), (-1, 119), (20, 70), (23, 24), (63, 64), (200, None), (5, 5)]
)
def test_a_batch_feed_gives_what_the_logs_read_whole_give(run_dir, stage, after, through):
    whole, batched = _both(run_dir, stage, after, through)
    assert batched == whole
    expected = max(0, min(119 if through is None else through, 119) - after) if after < 119 else 0
    assert len(batched) == expected and all(frame.frame > after for frame, _ in batched)
    if stage.log == "tracks" and batched:
        assert sum(len(records) for _, records in batched) >= 2 * len(batched)  # the records came too


def test_only_a_batch_of_records_is_made_into_models_at_once(run_dir, monkeypatch):
    from traffic3d.core.runtime.manifest import read_manifest

    made = []
    real = log_feed.records_by_frame

    def counting(table, model, frames):
        made.append(table.num_rows)
        return real(table, model, frames)

    monkeypatch.setattr(log_feed, "records_by_frame", counting)
    m = read_manifest(run_dir)
    tracker = STAGES[1]
    batches = [b.num_rows for b in log_batches(run_dir, tracker.log, tracker.record, m)]
    feed = batch_feed(
        log_batches(run_dir, FRAMES_LOG, FRAME_RECORD, m),
        log_batches(run_dir, tracker.log, tracker.record, m),
        Track,
        -1,
        None,
    )
    assert sum(len(records) for _, records in feed) == sum(batches) == m.counts["tracks"]
    assert len(made) >= 10 and max(made) <= max(batches) and sum(made) == sum(batches)


def test_a_rerun_and_a_resume_never_read_a_log_whole(run_dir, tmp_path, monkeypatch):
    """A rerun, a resumed rerun and a resumed run read their logs a batch at a time: reading
    one whole is refused here (every whole read goes through `read_table`), and each ends with
    the same logs as the run."""
    import json
    import shutil

    import traffic3d.core.runtime.eventlog as eventlog
    import traffic3d.core.runtime.run_logs as run_logs
    import traffic3d.core.runtime.runner as runner
    from traffic3d.core.runtime.runner import resume

    from .test_runner import logs_of

    whole = eventlog.read_table

    def refused(path, *args, **kwargs):  # but the events: few, and the ActEV output is made of them all
        if not str(path).endswith("events.arrow"):
            raise AssertionError(f"{path} was read whole")
        return whole(path, *args, **kwargs)

    def interrupted(directory, frame):
        path = directory / "manifest.json"
        path.write_text(
            json.dumps({**json.loads(path.read_text()), "status": "interrupted", "committed_frame": frame})
        )

    expected = logs_of(run_dir)
    rerun(run_dir, "tracker", tmp_path / "re", [])  # before the refusal: a whole rerun to resume
    killed = tmp_path / "killed"
    shutil.copytree(run_dir, killed)
    config = json.loads((killed / "manifest.json").read_text())["config"]
    config["output"]["dir"] = str(killed)
    interrupted(killed, 57)
    manifest = json.loads((killed / "manifest.json").read_text())
    (killed / "manifest.json").write_text(json.dumps({**manifest, "config": config}))
    interrupted(tmp_path / "re", 50)
    for module, name in [
        (run_logs, "read_log"),
        (eventlog, "read_table"),
        (runner, "read_log"),
        (runner, "read_table"),
    ]:
        monkeypatch.setattr(module, name, refused, raising=False)
    rerun(run_dir, "tracker", tmp_path / "again", [])
    resume(tmp_path / "re")
    resume(killed)
    monkeypatch.undo()
    assert logs_of(tmp_path / "again") == logs_of(tmp_path / "re") == logs_of(killed) == expected


def _tracks(frames):
    return to_batch(
        Track,
        [
            Track(frame=f, track_id=1, box_px=(0.0, 0.0, 1.0, 1.0), state="confirmed", class_name="car")
            for f in frames
        ],
    )


def test_records_that_go_back_in_frame_are_refused_with_the_log_named():
    frames = [
        FRAME_RECORD(frame=f, source="s", timestamp_s=f / 10, width_px=4, height_px=4) for f in range(6)
    ]
    feed = batch_feed(
        iter([to_batch(FRAME_RECORD, frames)]),
        iter([_tracks([0, 1, 4]), _tracks([2, 3])]),
        Track,
        -1,
        None,
        "tracks.arrow",
    )
    with pytest.raises(FormatError, match=r"tracks.arrow: its records go back from frame 4 to 2"):
        list(feed)


@pytest.mark.parametrize("first, end", [(0, 120), (20, 21), (30, 77), (119, 500), (200, 300)])
def test_a_window_of_a_log_is_its_rows_in_those_frames_read_a_batch_at_a_time(run_dir, first, end):
    import pyarrow.compute as pc

    from traffic3d.core.runtime.manifest import read_manifest
    from traffic3d.core.runtime.run_logs import read_log_window

    m = read_manifest(run_dir)
    for stage in STAGES:
        whole = read_log(run_dir, stage.log, stage.record, m)
        frames = whole.column("frame")
        expected = whole.filter(pc.and_(pc.greater_equal(frames, first), pc.less(frames, end)))
        assert read_log_window(run_dir, stage.log, stage.record, m, first, end).equals(expected)


def test_the_birds_eye_view_of_frames_with_no_valid_road_position_is_drawn_about_the_origin():
    from traffic3d.core.tools.render import BirdsEye
    from traffic3d.schemas import GroundState

    invalid = GroundState(frame=0, track_id=1, valid=False, invalid_reason="no camera")
    bev = BirdsEye([invalid], 400)
    assert tuple(bev.centre) == (0.0, 0.0) and bev.background().shape == (400, 400, 3)


@settings(max_examples=150, deadline=None)
@example(counts=[2] * 8, frame_cuts=[5], record_cuts=[(4, 1)], after=-1, span=None)  # frame 4 split at a cut
@given(
    counts=st.lists(st.integers(0, 3), min_size=1, max_size=30),
    frame_cuts=st.lists(st.integers(0, 30), max_size=5),
    record_cuts=st.lists(st.tuples(st.integers(0, 30), st.integers(0, 3)), max_size=6),
    after=st.integers(-1, 32),
    span=st.one_of(st.none(), st.integers(0, 35)),
)
def test_a_batch_feed_is_the_whole_logs_feed_however_the_logs_are_cut_into_batches(
    counts, frame_cuts, record_cuts, after, span
):
    """Any cut of either log into batches: a record cut is a frame and a place among its records,
    so that one frame's records split over two batches, at a cut of the frames or not."""
    import pyarrow as pa

    def table(model, rows):
        return pa.Table.from_batches([to_batch(model, rows)])

    def cut(whole: pa.Table, at: list[int]) -> list[pa.RecordBatch]:
        edges = sorted({0, whole.num_rows, *(min(a, whole.num_rows) for a in at)})
        return [b for lo, hi in itertools.pairwise(edges) for b in whole.slice(lo, hi - lo).to_batches()]

    frames = [
        FRAME_RECORD(frame=f, source="s", timestamp_s=f / 10, width_px=4, height_px=4)
        for f in range(len(counts))
    ]
    records = [
        Track(frame=f, track_id=k, box_px=(0.0, 0.0, 1.0, 1.0), state="confirmed", class_name="car")
        for f, n in enumerate(counts)
        for k in range(n)
    ]
    starts = [0, *itertools.accumulate(counts)]  # where each frame's records begin
    record_at = [
        starts[min(f, len(counts) - 1)] + min(k, counts[min(f, len(counts) - 1)]) for f, k in record_cuts
    ]
    frames_table, records_table = table(FRAME_RECORD, frames), table(Track, records)
    through = None if span is None else after + span
    expected = list(table_feed(frames_table, Track, records_table, after, through))
    fed = batch_feed(
        iter(cut(frames_table, frame_cuts)), iter(cut(records_table, record_at)), Track, after, through
    )
    assert list(fed) == expected
