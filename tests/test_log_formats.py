"""A finished run's logs are Arrow IPC files: polars, pyarrow.feather and DuckDB read them as they
read any `.arrow` file; a live or killed run's logs stay appendable streams."""

import duckdb
import polars as pl
import pyarrow.dataset as ds
import pyarrow.feather as feather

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
