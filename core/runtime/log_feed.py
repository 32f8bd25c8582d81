"""A run's logs read back as a chain's input: each frame with the records an upstream stage
gave for it.

`rerun` feeds the stages from `--from` on with the frames log and the log of the stage before
them, read from disk, and a resumed run replays its stages from its own logs the same way. Every
log of a run is committed in the same chunks of frames, in frame order, so the two logs are read
side by side one record batch at a time, and only the records of the frames at hand are turned
into models: memory holds a chunk, not the logs. (Read whole, an hour of a camera's tracks took a
rerun to 1.2 GB, and its resume to 1.1 GB; a day would not fit.)
"""

from collections.abc import Iterator

import pyarrow as pa
import pyarrow.compute as pc

from traffic3d.core.errors import FormatError
from traffic3d.core.runtime.eventlog import records_by_frame
from traffic3d.core.runtime.stages import FRAME_RECORD
from traffic3d.schemas import FrameMeta, Record
from traffic3d.schemas.arrow import arrow_schema, from_table


def frames_window(table: pa.Table | pa.RecordBatch, after: int, through: int | None):
    """The rows of a table or batch with `after < frame <= through` (no upper bound for None)."""
    mask = pc.greater(table.column("frame"), after)
    if through is not None:
        mask = pc.and_(mask, pc.less_equal(table.column("frame"), through))
    return table.filter(mask)


def batch_feed(
    frames: Iterator[pa.RecordBatch],
    records: Iterator[pa.RecordBatch],
    model: type[Record],
    after: int,
    through: int | None,
    name: str = "log",
) -> Iterator[tuple[FrameMeta, list]]:
    """Each frame of the `frames` batches with `after < frame <= through`, with its records from
    the `records` batches (records of `model`): each batch of frames, and the record batches up to
    its last frame, are all that is held. Records must come in frame order (as
    every log is written); a log that goes back raises a FormatError naming `name`."""
    schema = arrow_schema(model)
    pending: list[pa.RecordBatch] = []  # records read but not yet handed out
    newest = None  # the largest frame read from `records`
    exhausted = False
    for batch in frames:
        window = frames_window(pa.Table.from_batches([batch]), after, through)
        if not window.num_rows:
            if through is not None and batch.num_rows and pc.min(batch.column("frame")).as_py() > through:
                return
            continue
        metas = from_table(FRAME_RECORD, window)
        last = metas[-1].frame
        while not exhausted and (newest is None or newest <= last):
            nxt = next(records, None)
            if nxt is None:
                exhausted = True
            elif nxt.num_rows:
                first, newest_here = pc.min_max(nxt.column("frame")).values()
                if newest is not None and first.as_py() < newest:
                    raise FormatError(f"{name}: its records go back from frame {newest} to {first.as_py()}")
                newest = newest_here.as_py()
                pending.append(nxt)
        held = pa.Table.from_batches(pending, schema)
        now = pc.less_equal(held.column("frame"), last)
        pending = held.filter(pc.invert(now)).to_batches()
        here = frames_window(held.filter(now), after, through)
        yield from zip(metas, records_by_frame(here, model, [m.frame for m in metas]), strict=True)
