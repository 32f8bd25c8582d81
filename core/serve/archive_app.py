"""Several cameras on one page: `traffic3d serve ARCHIVE|FLEET.yaml` serves a tile per run of
an archive (a fleet's archive while the fleet writes it), each tile the camera's latest frame
with its overlays and its event count, linking to that run's own page under `/runs/<k>/`.
Runs that appear later (a fleet still starting) are picked up on the next look."""

import html
from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import HTMLResponse

from traffic3d.core.archive.catalog import find_runs
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.run_view import RunView
from traffic3d.core.serve.token import require_token

TILES = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>traffic3d: {count} cameras</title>
<style>
body {{ margin: 0; font: 14px system-ui, sans-serif; background: #111; color: #ddd; }}
header {{ padding: 8px 12px; background: #222; }}
#tiles {{ display: grid; grid-template-columns: repeat(auto-fill, minmax(320px, 1fr)); gap: 8px; padding: 8px; }}
.tile {{ background: #1b1b1b; color: #ddd; text-decoration: none; padding: 4px; }}
.tile img {{ width: 100%; display: block; background: #000; }}
</style></head>
<body><header><b>traffic3d</b> {count} cameras</header><div id="tiles">{tiles}</div>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token");
const q = (path) => path + (token ? "?token=" + encodeURIComponent(token) : "");
for (const a of document.querySelectorAll("a.tile")) a.href = q(a.dataset.base);
async function refresh() {{
  for (const tile of document.querySelectorAll(".tile")) {{
    const base = tile.dataset.base;
    const run = await (await fetch(q(base + "api/run"))).json();
    const events = await (await fetch(q(base + "api/events"))).json();
    tile.querySelector("img").src = q(base + "api/frame/" + Math.max(0, (run.committed_frame || 0)) + ".jpg");
    tile.querySelector(".state").textContent = run.status + ", " + run.frames + " frames, " + events.length + " events";
  }}
}}
refresh(); setInterval(refresh, 1000);
</script></body></html>
"""


def make_archive_app(archive: Path, token: str | None = None) -> FastAPI:
    app = FastAPI(title="traffic3d", docs_url=None, redoc_url=None, openapi_url=None)
    mounted: dict[str, int] = {}

    def mount_new() -> None:
        for run in find_runs(archive):
            if run.run_id not in mounted:
                mounted[run.run_id] = len(mounted)
                app.mount(f"/runs/{mounted[run.run_id]}", make_app(RunView(run.directory), token))

    mount_new()

    require_token(app, token, exempt=lambda path: path.startswith("/runs/"))  # a run's app checks its own

    @app.get("/", response_class=HTMLResponse)
    def tiles() -> str:
        mount_new()
        cells = "".join(
            f'<a class="tile" data-base="/runs/{k}/"><img alt=""><div><b>{html.escape(run_id)}</b> '
            f'<span class="state"></span></div></a>'
            for run_id, k in mounted.items()
        )
        return TILES.format(count=len(mounted), tiles=cells)

    @app.get("/api/runs")
    def runs() -> list[dict]:
        mount_new()
        return [{"run_id": run_id, "path": f"/runs/{k}/"} for run_id, k in mounted.items()]

    return app
