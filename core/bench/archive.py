"""`traffic3d bench archive -o OUT`: SQL over a synthetic archive of many cameras.

Writes `cameras` runs of `hours` each, laid out as `traffic3d fleet` lays them out
(`<camera>/<date>/<run>`), with the logs a finished run has (Arrow IPC files): frames, tracks
and ground at `rate_hz` for `vehicles` vehicles in view, and events at `events_per_hour`. Then
times `traffic3d query`'s views: opening the archive, and three queries (median of 3 each).
Writes `OUT/archive.json`.
"""

import argparse
import statistics
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pyarrow as pa

from traffic3d.core.archive.query import connect
from traffic3d.core.bench import write_result
from traffic3d.core.runtime.eventlog import LogWriter, finish_log
from traffic3d.core.runtime.manifest import Manifest, RunStatus, SourceEntry, write_manifest
from traffic3d.core.runtime.stages import EVENTS, FRAME_RECORD, FRAMES_LOG, PROJECTOR, TRACKER
from traffic3d.schemas.arrow import arrow_schema

EVENT_TYPES = (
    "vehicle_turns_left",
    "vehicle_turns_right",
    "vehicle_makes_u_turn",
    "vehicle_starts",
    "vehicle_stops",
    "vehicle_near_miss",
    "vehicle_collision",
)
QUERIES = {
    "events per type per camera per hour": (
        "SELECT camera, event_type, date_trunc('hour', event_time) AS hour, count(*) AS n "
        "FROM events GROUP BY ALL"
    ),
    "vehicles over 20 m/s per camera": (
        "SELECT camera, count(DISTINCT track_id) AS vehicles FROM ground WHERE speed_mps > 20 GROUP BY camera"
    ),
    "volume and 85th-percentile speed per camera per quarter hour": (
        "SELECT camera, time_bucket(INTERVAL 15 MINUTE, first_seen) AS quarter, count(*) AS vehicles, "
        "quantile_cont(median_speed_mps, 0.85) AS v85_mps FROM vehicles GROUP BY ALL"
    ),
    "near misses at one camera in one half hour": (
        "SELECT * FROM events WHERE camera = 'cam007' AND event_type = 'vehicle_near_miss' "
        "AND event_time BETWEEN TIMESTAMP '2026-01-05 08:00:00' AND TIMESTAMP '2026-01-05 08:30:00'"
    ),
}


def _write(path: Path, model, columns: dict) -> int:
    schema = arrow_schema(model)
    table = pa.table(
        {f.name: columns.get(f.name, pa.nulls(len(next(iter(columns.values()))), f.type)) for f in schema},
        schema=schema,
    )
    writer = LogWriter(path, model)
    writer.write_table(table)
    writer.close()
    finish_log(path, model)
    return table.num_rows


def _camera_run(
    run_dir: Path,
    camera: int,
    hours: float,
    rate_hz: float,
    vehicles: int,
    events_per_hour: int,
    start: datetime,
) -> None:
    rng = np.random.default_rng(camera)
    run_dir.mkdir(parents=True, exist_ok=True)
    frames = int(hours * 3600 * rate_hz)
    index = np.arange(frames, dtype=np.int64)
    counts = {}
    counts[FRAMES_LOG] = _write(
        run_dir / f"{FRAMES_LOG}.arrow",
        FRAME_RECORD,
        {
            "frame": index,
            "source": pa.array(np.full(frames, f"camera:cam{camera:03d}")),
            "timestamp_s": index / rate_hz,
            "width_px": np.full(frames, 1920),
            "height_px": np.full(frames, 1080),
        },
    )
    frame = np.repeat(index, vehicles)
    track = (frame // int(60 * rate_hz)) * vehicles + np.tile(
        np.arange(vehicles), frames
    )  # a new set each minute
    speed = np.abs(rng.normal(14, 5, len(frame)))
    heading = rng.uniform(-np.pi, np.pi, len(frame))
    boxes = rng.uniform(0, 1000, (len(frame), 4))
    boxes[:, 2:] = boxes[:, :2] + 60
    counts[TRACKER.log] = _write(
        run_dir / f"{TRACKER.log}.arrow",
        TRACKER.record,
        {
            "frame": frame,
            "track_id": track,
            "box_px": pa.FixedSizeListArray.from_arrays(pa.array(boxes.ravel()), 4),
            "state": pa.array(np.full(len(frame), "confirmed")),
            "class_name": pa.array(np.full(len(frame), "car")),
        },
    )
    counts[PROJECTOR.log] = _write(
        run_dir / f"{PROJECTOR.log}.arrow",
        PROJECTOR.record,
        {
            "frame": frame,
            "track_id": track,
            "valid": np.ones(len(frame), bool),
            "x_m": rng.uniform(-50, 50, len(frame)),
            "y_m": rng.uniform(0, 100, len(frame)),
            "vx_mps": speed * np.cos(heading),
            "vy_mps": speed * np.sin(heading),
            "speed_mps": speed,
            "heading_rad": heading,
        },
    )
    n = int(events_per_hour * hours)
    start_frame = np.sort(rng.integers(0, max(frames - 10, 1), n))
    end_frame = start_frame + rng.integers(1, 10, n)
    counts[EVENTS.log] = _write(
        run_dir / f"{EVENTS.log}.arrow",
        EVENTS.record,
        {
            "frame": end_frame,
            "event_type": pa.array(rng.choice(EVENT_TYPES, n)),
            "start_frame": start_frame,
            "end_frame": end_frame,
            "track_ids": pa.array([[int(t)] for t in rng.integers(0, 1000, n)], pa.list_(pa.int64())),
            "score": rng.uniform(0.5, 1, n),
            "attributes": pa.array([[] for _ in range(n)], pa.map_(pa.string(), pa.float64())),
            "start_s": start_frame / rate_hz,
            "end_s": end_frame / rate_hz,
        },
    )
    manifest = Manifest(
        config={"synthetic_archive": True},
        config_file="bench archive",
        plugins={},
        stage_hashes={},
        source=SourceEntry(
            description=f"camera:cam{camera:03d}", fps=rate_hz, width_px=1920, height_px=1080, live=True
        ),
        started_at=start.isoformat(),
        status=RunStatus.COMPLETED,
        frames=frames,
        counts=counts,
    )
    write_manifest(run_dir, manifest)


def _size_bytes(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def bench_archive(
    out: Path,
    cameras: int = 100,
    hours: float = 1.0,
    rate_hz: float = 1.0,
    vehicles: int = 8,
    events_per_hour: int = 600,
) -> dict:
    """Build an archive of `cameras` synthetic camera-hours (ground states, tracks and events at `rate_hz`, as
    finished runs), then time opening it and the README's example queries over it."""
    archive = out / "archive"
    start = datetime(2026, 1, 5, 7, 30, tzinfo=UTC)
    began = time.perf_counter()
    for camera in range(cameras):
        day = start.date().isoformat()
        _camera_run(
            archive / f"cam{camera:03d}" / day / "run",
            camera,
            hours,
            rate_hz,
            vehicles,
            events_per_hour,
            start + timedelta(seconds=camera),
        )
    written_s = time.perf_counter() - began
    opened = []
    for _ in range(3):
        t = time.perf_counter()
        con, _ = connect(archive)
        opened.append(time.perf_counter() - t)
    timings = {}
    for name, sql in QUERIES.items():
        seconds = []
        for _ in range(3):
            t = time.perf_counter()
            rows = con.sql(sql).fetchall()
            seconds.append(time.perf_counter() - t)
        timings[name] = {"seconds_median": round(statistics.median(seconds), 4), "rows": len(rows)}
    result = {
        "cameras": cameras,
        "hours_each": hours,
        "rows": {
            "events": int(con.sql("SELECT count(*) FROM events").fetchone()[0]),
            "ground": int(con.sql("SELECT count(*) FROM ground").fetchone()[0]),
            "tracks": int(con.sql("SELECT count(*) FROM tracks").fetchone()[0]),
        },
        "archive_bytes": _size_bytes(archive),
        "write_seconds": round(written_s, 1),
        "open_seconds_median": round(statistics.median(opened), 4),
        "queries": timings,
    }
    return write_result(out, "archive", result)


HELP = "SQL over a synthetic archive of many cameras: open and query times, size"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `traffic3d bench archive`."""
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--cameras", type=int, default=100)
    parser.add_argument("--hours", type=float, default=1.0)


def main(args: argparse.Namespace) -> int:
    """Run `traffic3d bench archive` with the parsed arguments; returns the exit code."""
    bench_archive(args.output, args.cameras, args.hours)
    return 0
