"""`traffic3d query ARCHIVE "SQL"`: DuckDB over every completed run's logs.

Views, one row per record with the run's `run_id` and `camera` in front:

    runs        run_id, camera, started_at, status, frames, fps, source, problem
    frames      frame, source, timestamp_s, width_px, height_px, and `frame_time`: the run's
                start time plus timestamp_s (UTC)
    detections  frame, box_px, score, class_name, ...
    tracks      frame, track_id, box_px, state, class_name, velocity_pxps, ...
    ground      frame, track_id, valid, x_m, y_m, vx_mps, vy_mps, speed_mps, heading_rad, ...
    events      event_type, start_frame, end_frame, track_ids, score, attributes, start_s,
                end_s, and `event_time`: the run's start time plus start_s (UTC)
    vehicles    one row a vehicle track on the road: track_id, first_frame, last_frame,
                road_states, first_seen, last_seen (UTC), median_speed_mps, max_speed_mps, its
                first and last road positions, travel_m and travel_heading_rad between them
                (volumes and speed percentiles, by direction, come from it: see `VEHICLES`)

Each log is scanned lazily through a pyarrow dataset (DuckDB reads Arrow IPC files that way);
nothing is copied. Join on (run_id, frame) or (run_id, track_id).

What cannot be read is left out with a one-line warning and kept in `runs`: a run whose manifest
cannot be read has the status `unreadable`, and `problem` says why, as it does for a completed
run's log that is not a whole Arrow file of its record type (that log's rows are left out, the
run's other logs kept). `SELECT run_id, problem FROM runs WHERE problem IS NOT NULL` lists them.
"""

import warnings
from pathlib import Path

import pyarrow as pa
import pyarrow.dataset as ds

from traffic3d.core.archive.catalog import ArchivedRun, UnreadableRun, open_archive
from traffic3d.core.errors import ConfigError, FormatError, Traffic3dWarning
from traffic3d.core.runtime.eventlog import check_log_file
from traffic3d.core.runtime.stages import EVENTS, FRAME_RECORD, FRAMES_LOG, STAGES
from traffic3d.schemas import Record
from traffic3d.schemas.arrow import arrow_schema

LOGS: dict[str, type[Record]] = {FRAMES_LOG: FRAME_RECORD, **{stage.log: stage.record for stage in STAGES}}
# the wall-clock time of a view's rows: (its column, the seconds into the run it is read from)
TIME_COLUMNS = {EVENTS.log: ("event_time", "start_s"), FRAMES_LOG: ("frame_time", "timestamp_s")}

# One row a vehicle track on the road: what counts and speed statistics are made of (a track the
# tracker broke in two is two rows). Its speed is the median of its states', and its way across
# the view is from its first road position to its last (`travel_heading_rad`, counter-clockwise
# from the road frame's +x, splits the directions of a road).
VEHICLES = """
CREATE VIEW vehicles AS
SELECT *,
    sqrt(pow(last_x_m - first_x_m, 2) + pow(last_y_m - first_y_m, 2)) AS travel_m,
    atan2(last_y_m - first_y_m, last_x_m - first_x_m) AS travel_heading_rad
FROM (
    SELECT g.run_id, g.camera, g.track_id,
        min(g.frame) AS first_frame, max(g.frame) AS last_frame, count(*) AS road_states,
        min(f.frame_time) AS first_seen, max(f.frame_time) AS last_seen,
        median(g.speed_mps) AS median_speed_mps, max(g.speed_mps) AS max_speed_mps,
        arg_min(g.x_m, g.frame) AS first_x_m, arg_min(g.y_m, g.frame) AS first_y_m,
        arg_max(g.x_m, g.frame) AS last_x_m, arg_max(g.y_m, g.frame) AS last_y_m
    FROM ground g JOIN frames f ON f.run_id = g.run_id AND f.frame = g.frame
    WHERE g.valid
    GROUP BY g.run_id, g.camera, g.track_id
)
"""


def _quote(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def _duckdb():
    """DuckDB, the `query` extra's engine."""
    try:
        import duckdb
    except ImportError:
        raise ConfigError("traffic3d query needs DuckDB: pip install -e '.[query]'") from None
    return duckdb


def connect(archive: Path):
    """A DuckDB connection with the archive's views, and the runs found (completed or not)."""
    duckdb = _duckdb()
    runs, unreadable = open_archive(archive)
    con = duckdb.connect()
    problems: dict[str, str] = {}
    done = [r for r in runs if r.completed]
    for name, model in LOGS.items():
        parts = []
        for k, run in enumerate(done):
            path = run.directory / f"{name}.arrow"
            if not path.is_file():
                continue
            try:
                check_log_file(path, model)
            except FormatError as exc:
                warnings.warn(f"run {run.run_id}: its {name} left out: {exc}", Traffic3dWarning, stacklevel=2)
                problems[run.run_id] = "; ".join(filter(None, [problems.get(run.run_id), str(exc)]))
                continue
            table = f"{name}_{k}"
            con.register(table, ds.dataset(path, format="ipc"))
            clock = TIME_COLUMNS.get(name)
            extra = (
                f", TIMESTAMP {_quote(run.started_at.strftime('%Y-%m-%d %H:%M:%S.%f'))}"
                f" + to_microseconds(CAST(round({clock[1]} * 1e6) AS BIGINT)) AS {clock[0]}"
                if clock
                else ""
            )
            parts.append(
                f"SELECT {_quote(run.run_id)} AS run_id, {_quote(run.camera)} AS camera, *{extra} FROM {table}"
            )
        if not parts:  # an empty view of the right columns
            con.register(f"{name}_empty", arrow_schema(model).empty_table())
            extra = f", CAST(NULL AS TIMESTAMP) AS {TIME_COLUMNS[name][0]}" if name in TIME_COLUMNS else ""
            parts.append(
                f"SELECT CAST(NULL AS VARCHAR) AS run_id, CAST(NULL AS VARCHAR) AS camera, *{extra} FROM {name}_empty WHERE false"
            )
        con.execute(f"CREATE VIEW {name} AS " + " UNION ALL ".join(parts))
    con.register("runs_table", _runs_table(runs, unreadable, problems))
    con.execute("CREATE VIEW runs AS SELECT * FROM runs_table")
    con.execute(VEHICLES)
    return con, runs


def _runs_table(
    runs: list[ArchivedRun], unreadable: list[UnreadableRun], problems: dict[str, str]
) -> pa.Table:
    """One row a run: the readable ones from their manifests, then the unreadable ones."""
    none = [None] * len(unreadable)
    return pa.table(
        {
            "run_id": [r.run_id for r in runs] + [r.run_id for r in unreadable],
            "camera": [r.camera for r in runs] + [r.camera for r in unreadable],
            "started_at": pa.array(
                [r.started_at.replace(tzinfo=None) for r in runs] + none, pa.timestamp("us")
            ),
            "status": [str(r.manifest.status) for r in runs] + ["unreadable"] * len(unreadable),
            "frames": pa.array([r.manifest.frames for r in runs] + none, pa.int64()),
            "fps": pa.array(
                [r.manifest.source.fps if r.manifest.source else None for r in runs] + none, pa.float64()
            ),
            "source": pa.array(
                [r.manifest.source.description if r.manifest.source else None for r in runs] + none,
                pa.string(),
            ),
            "problem": pa.array(
                [problems.get(r.run_id) for r in runs] + [r.reason for r in unreadable], pa.string()
            ),
        }
    )


def query(archive: Path, sql: str) -> tuple[list[str], list[tuple]]:
    """The column names and rows of `sql` over the archive."""
    con, _ = connect(archive)
    duckdb = _duckdb()
    try:
        result = con.sql(sql)
        if result is None:
            return [], []
        return list(result.columns), result.fetchall()
    except (duckdb.Error, pa.ArrowException) as exc:
        raise ConfigError(f"query: {str(exc).splitlines()[0]}") from None
