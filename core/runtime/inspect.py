"""What a run directory holds: per log, its record count, schema and the config hash behind it.
Each log is read a batch at a time (its checksums checked, its rows counted), so a day's run is
inspected in a batch's memory."""

from pathlib import Path
from typing import Any

import pyarrow as pa

from traffic3d.core.runtime.manifest import read_manifest
from traffic3d.core.runtime.run_logs import log_batches
from traffic3d.core.runtime.stages import FRAME_RECORD, FRAMES_LOG, STAGES
from traffic3d.core.runtime.stills import kept_frames
from traffic3d.schemas.arrow import arrow_schema


def inspect_run(run_dir: Path) -> dict[str, Any]:
    """What a run directory holds: each log's records, bytes, schema and config hash, and the manifest's
    state."""
    manifest = read_manifest(run_dir)
    logs: dict[str, Any] = {}
    for stage_name, log, model in [("source", FRAMES_LOG, FRAME_RECORD)] + [
        (s.name, s.log, s.record) for s in STAGES
    ]:
        path = run_dir / f"{log}.arrow"
        if not path.exists():
            continue
        rows, schema = 0, arrow_schema(model)
        for batch in log_batches(run_dir, log, model, manifest):
            rows, schema = rows + batch.num_rows, batch.schema
        logs[log] = {
            "stage": stage_name,
            "records": rows,
            "bytes": path.stat().st_size,
            "config_hash": manifest.stage_hashes.get(stage_name, "")[:16],
            "schema": _schema_text(schema),
            "descriptions": {
                f.name: f.metadata[b"description"].decode()
                for f in schema
                if f.metadata and b"description" in f.metadata
            },
        }
    return {
        "run_dir": str(run_dir),
        "status": manifest.status.value,
        "frames": manifest.frames,
        "committed_frame": manifest.committed_frame,
        "plugins": {k: [p.name for p in v] for k, v in manifest.plugins.items()},
        "logs": logs,
        # what the source recorded of itself: frames that did not come, the camera's moves
        "source_gaps": manifest.runtime.get("stream_gap_count", 0),
        "view_changes": manifest.runtime.get("view_changes", []),
        "stills": len(kept_frames(run_dir)),  # a live source's pictures, for its page
    }


def _schema_text(schema: pa.Schema) -> list[str]:
    return [f"{f.name}: {f.type}{'' if f.nullable else ' not null'}" for f in schema]
