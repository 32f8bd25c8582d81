"""A finished run's logs are Arrow IPC files: polars, pyarrow.feather and DuckDB read them as they
read any `.arrow` file; a live or killed run's logs stay appendable streams."""

import duckdb
import polars as pl
import pyarrow.dataset as ds
import pyarrow.feather as feather
import pytest

from traffic3d.core.errors import Traffic3dWarning
from traffic3d.core.runtime.config import load_config
from traffic3d.core.runtime.eventlog import IPC_FILE_MAGIC
from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.runner import run

from .conftest import chain_config, write_yaml


def test_a_finished_runs_logs_are_read_by_polars_feather_and_duckdb(tmp_path):
    config = write_yaml(tmp_path / "run.yaml", chain_config(tmp_path / "run", frames=60))
    run(load_config(config), tmp_path / "run", quiet=True)
    manifest = read_manifest(tmp_path / "run")
    for name, count in manifest.counts.items():
        path = tmp_path / "run" / f"{name}.arrow"
        assert path.read_bytes()[:6] == IPC_FILE_MAGIC, name
        assert pl.read_ipc(path).height == count, name
        assert feather.read_table(path).num_rows == count, name
    con = duckdb.connect()
    con.register("tracks", ds.dataset(tmp_path / "run" / "tracks.arrow", format="ipc"))  # scanned lazily
    per_track = con.sql("SELECT track_id, count(*) AS frames FROM tracks GROUP BY track_id").fetchall()
    assert sum(n for _, n in per_track) == manifest.counts["tracks"] and len(per_track) >= 3
    lazy = pl.scan_ipc(tmp_path / "run" / "ground.arrow").filter(pl.col("valid")).collect()
    assert lazy.height > 0


def test_query_joins_the_runs_of_an_archive_by_camera_and_leaves_unfinished_ones_out(tmp_path):
    """Two cameras' runs laid out as <camera>/<date>/<run>, one run killed before it ended."""
    import json

    from traffic3d.core.archive.query import connect, query

    from .test_cli import cli

    for camera in ("north", "south"):
        run_dir = tmp_path / "archive" / camera / "2026-12-15" / "run"
        config = write_yaml(tmp_path / f"{camera}.yaml", chain_config(run_dir, frames=60))
        run(load_config(config), run_dir, quiet=True)
    killed = tmp_path / "archive" / "north" / "2026-12-16" / "run"
    config = write_yaml(tmp_path / "killed.yaml", chain_config(killed, frames=60))
    run(load_config(config), killed, quiet=True)
    manifest = json.loads((killed / "manifest.json").read_text())
    manifest["status"] = "running"
    (killed / "manifest.json").write_text(json.dumps(manifest))
    _, rows = query(
        tmp_path / "archive", "SELECT camera, count(*) FROM events GROUP BY camera ORDER BY camera"
    )
    single = read_manifest(tmp_path / "archive" / "north" / "2026-12-15" / "run").counts["events"]
    assert rows == [("north", single), ("south", single)]
    con, runs = connect(tmp_path / "archive")
    assert sorted(r.run_id for r in runs if not r.completed) == ["north/2026-12-16/run"]
    joined = con.sql(
        "SELECT count(*) FROM events e JOIN frames f ON e.run_id = f.run_id AND e.start_frame = f.frame "
        "WHERE abs(f.timestamp_s - e.start_s) < 1e-9"
    ).fetchone()[0]
    assert joined == 2 * single
    code, out, err = cli(
        "query",
        tmp_path / "archive",
        "SELECT camera, count(*) AS n FROM tracks GROUP BY ALL",
        "--format",
        "csv",
    )
    assert code == 0 and out.splitlines()[0] == "camera,n" and len(out.splitlines()) == 3
    code, _, err = cli("query", tmp_path / "archive", "SELEKT 1")
    assert code == 2 and err.startswith("traffic3d: error: query: Parser Error") and err.count("\n") == 1


def test_an_archive_leaves_out_what_cannot_be_read_says_so_and_lists_it_in_runs(tmp_path):
    """Three cameras' runs: one whose manifest another schema version wrote, one whose events log
    was cut in half after it completed, one whole. The query counts the whole ones' records, warns
    once a problem, and the runs view names each problem; the page tiles the readable runs."""
    import json

    from fastapi.testclient import TestClient

    from traffic3d.core.serve.archive_app import make_archive_app

    from .test_cli import cli

    archive = tmp_path / "archive"
    for camera in ("east", "north", "south"):
        run_dir = archive / camera / "2026-12-15" / "run"
        run(
            load_config(write_yaml(tmp_path / f"{camera}.yaml", chain_config(run_dir, frames=60))),
            run_dir,
            quiet=True,
        )
    north = archive / "north" / "2026-12-15" / "run" / "manifest.json"
    north.write_text(json.dumps({**json.loads(north.read_text()), "schema_version": 99}))
    events = archive / "east" / "2026-12-15" / "run" / "events.arrow"
    events.write_bytes(events.read_bytes()[: events.stat().st_size // 2])
    single = read_manifest(archive / "south" / "2026-12-15" / "run").counts

    code, out, err = cli(
        "query", archive, "SELECT camera, count(*) AS n FROM events GROUP BY ALL", "--format", "csv"
    )
    assert code == 0 and out.splitlines() == ["camera,n", f"south,{single['events']}"]
    left_out_north, left_out_east = err.splitlines()  # one line each
    assert left_out_north == (
        f"traffic3d: warning: run north/2026-12-15/run left out: {north}: written with record schema version 99, "
        "this traffic3d reads record schema version 3"
    )
    # after our words, pyarrow's own reason, whose wording changes between its versions
    assert left_out_east.startswith(
        f"traffic3d: warning: run east/2026-12-15/run: its events left out: {events}: not a whole Arrow file log ("
    )
    code, out, _ = cli(
        "query",
        archive,
        "SELECT camera, count(*) AS n FROM tracks GROUP BY ALL ORDER BY 1",
        "--format",
        "csv",
    )
    assert out.splitlines() == ["camera,n", f"east,{single['tracks']}", f"south,{single['tracks']}"]
    code, out, _ = cli(
        "query",
        archive,
        "SELECT camera, status, problem IS NULL AS fine FROM runs ORDER BY 1",
        "--format",
        "csv",
    )
    assert out.splitlines() == [
        "camera,status,fine",
        "east,completed,False",
        "north,unreadable,False",
        "south,completed,True",
    ]

    with pytest.warns(Traffic3dWarning, match="run north/2026-12-15/run left out"):
        page = TestClient(make_archive_app(archive))
        tiled = page.get("/api/runs").json()  # each look at the archive warns again (the CLI prints it once)
    assert [r["run_id"] for r in tiled] == [
        "east/2026-12-15/run",
        "south/2026-12-15/run",
    ]

    for camera in ("east", "south"):
        manifest = archive / camera / "2026-12-15" / "run" / "manifest.json"
        manifest.write_text("{")
    code, _, err = cli("query", archive, "SELECT 1")
    assert code == 2 and err.splitlines()[-1].startswith(
        f"traffic3d: error: archive {archive}: no run can be read (3 tried; "
    )


def test_the_vehicles_view_is_one_row_a_track_on_the_road_with_its_times_speed_and_travel(tmp_path):
    """Every field of the view against the run's ground and frames logs read directly."""
    import math
    import statistics
    from datetime import datetime, timedelta

    from traffic3d.core.archive.query import connect
    from traffic3d.core.runtime.eventlog import read_records
    from traffic3d.schemas import FrameMeta, GroundState

    run_dir = tmp_path / "archive" / "north" / "2026-12-15" / "run"
    config = write_yaml(tmp_path / "north.yaml", chain_config(run_dir, frames=60))
    run(load_config(config), run_dir, quiet=True)
    started = datetime.fromisoformat(read_manifest(run_dir).started_at).replace(tzinfo=None)
    times = {m.frame: m.timestamp_s for m in read_records(run_dir / "frames.arrow", FrameMeta)}
    by_track: dict[int, list[GroundState]] = {}
    for state in read_records(run_dir / "ground.arrow", GroundState):
        if state.valid:
            by_track.setdefault(state.track_id, []).append(state)
    con, _ = connect(tmp_path / "archive")
    rows = con.sql(
        "SELECT track_id, first_frame, last_frame, road_states, first_seen, last_seen, median_speed_mps, "
        "travel_m, travel_heading_rad FROM vehicles ORDER BY track_id"
    ).fetchall()
    assert [r[0] for r in rows] == sorted(by_track) and len(rows) >= 3
    for track_id, first, last, states, seen, gone, speed, travel, heading in rows:
        track = sorted(by_track[track_id], key=lambda s: s.frame)
        assert (first, last, states) == (track[0].frame, track[-1].frame, len(track))
        assert abs((seen - started - timedelta(seconds=times[first])).total_seconds()) < 1e-5
        assert abs((gone - started - timedelta(seconds=times[last])).total_seconds()) < 1e-5
        speeds = [s.speed_mps for s in track if s.speed_mps is not None]
        assert speed == pytest.approx(statistics.median(speeds))
        dx, dy = track[-1].x_m - track[0].x_m, track[-1].y_m - track[0].y_m
        assert travel == pytest.approx(math.hypot(dx, dy)) and heading == pytest.approx(math.atan2(dy, dx))
