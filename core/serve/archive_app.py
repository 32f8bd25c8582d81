"""Several cameras on one page: `traffic3d serve ARCHIVE|FLEET.yaml` serves a tile per camera of
an archive (a fleet's archive while the fleet writes it): the camera's latest run, its newest
frame with its overlays, its event count and its latest event (and, for a run gone silent, for
how long), linking to that run's own page under `/runs/<k>/`, and under it links to the
camera's earlier runs (a fleet's archive holds a run a camera a day). Every run has its page;
runs that appear later (a fleet still starting, a new day) are picked up on the next look, the
page drawing itself again. A tile asks only for its run's summary each second."""

import html
from datetime import UTC, datetime
from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import HTMLResponse

from traffic3d.core.archive.catalog import find_runs
from traffic3d.core.serve.alerts import AlertsFile, AlertWatcher
from traffic3d.core.serve.app import make_app
from traffic3d.core.serve.run_view import RunView
from traffic3d.core.serve.token import require_token

TILES = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>traffic3d: {count}</title>
<style>
body {{ margin: 0; font: 14px system-ui, sans-serif; background: #111; color: #ddd; }}
header {{ padding: 8px 12px; background: #222; }}
#tiles {{ display: grid; grid-template-columns: repeat(auto-fill, minmax(320px, 1fr)); gap: 8px; padding: 8px; }}
.tile {{ display: block; background: #1b1b1b; color: #ddd; text-decoration: none; padding: 4px; }}
.tile img {{ width: 100%; display: block; background: #000; }}
.earlier {{ font-size: 12px; color: #999; }}
.latest {{ font-size: 12px; }}
.silent {{ font-size: 12px; color: #f55; font-weight: bold; }}
.collision {{ color: #f55; }} .near_miss {{ color: #fa3; }}
.earlier a {{ color: #9cf; margin-right: 6px; }}
</style></head>
<body><header><b>traffic3d</b> {count}</header><div id="tiles">{tiles}</div>
<script>
"use strict";
const token = new URLSearchParams(location.search).get("token");
const q = (path) => path + (token ? "?token=" + encodeURIComponent(token) : "");
for (const a of document.querySelectorAll("a[data-base]")) a.href = q(a.dataset.base);
function kind(type) {{ return type.includes("collision") ? "collision" : type.includes("near_miss") ? "near_miss" : ""; }}
async function refresh() {{
  const runs = await (await fetch(q("/api/runs"))).json();  // a camera or a day that appeared: draw the page again
  if (runs.length !== {runs}) {{ location.reload(); return; }}
  for (const tile of document.querySelectorAll(".tile")) {{
    const base = tile.dataset.base;
    const run = await (await fetch(q(base + "api/run"))).json();
    tile.querySelector("img").src = q(base + "api/frame/" + Math.max(0, (run.committed_frame || 0)) + ".jpg");
    tile.querySelector(".state").textContent = run.status + ", " + run.frames + " frames, " + run.events + " events";
    const silent = tile.querySelector(".silent");  // a live camera that stopped, or a run that died
    silent.textContent = run.silent ? "no frame for " + Math.round(run.last_written_s_ago) + " s: is the run alive?" : "";
    const e = run.latest_event, latest = tile.querySelector(".latest");  // the camera's newest event, at a glance
    latest.className = "latest " + (e ? kind(e.event_type) : "");
    latest.textContent = e ? "latest: " + e.event_type.replace("vehicle_", "") + " #" + e.track_ids.join("+") +
      (e.start_s != null ? " at " + e.start_s.toFixed(1) + " s" : " at frame " + e.start_frame) : "no event yet";
  }}
}}
refresh(); setInterval(refresh, 1000);
</script></body></html>
"""


EARLIER_SHOWN = 10  # a camera's earlier runs linked under its tile, newest first


def make_archive_app(archive: Path, token: str | None = None, alerts: AlertsFile | None = None) -> FastAPI:
    """The page over a whole archive: one tile a camera (its latest run, with links to earlier ones), each
    run's page mounted under it as runs appear. With `alerts`, every run that is running when it
    is found, or that started after the page did, has its events sent by the rules, each alert
    saying its `camera` and `run_id` (a finished run's past events are not sent again)."""
    app = FastAPI(title="traffic3d", docs_url=None, redoc_url=None, openapi_url=None)
    mounted: dict[str, int] = {}
    runs_of: dict[str, list[tuple[str, str]]] = {}  # camera: (started_at, run_id) of its runs
    watchers: list[AlertWatcher] = []
    opened = datetime.now(UTC)

    def watcher_for(run, view: RunView) -> AlertWatcher | None:
        started = datetime.fromisoformat(run.manifest.started_at)
        if alerts is None or (run.completed and started < opened):
            return None
        context = {"camera": run.camera, "run_id": run.run_id}
        watcher = AlertWatcher(
            run.directory, alerts, started, positions=view.positions, picture=view.frame_jpeg, context=context
        )
        watchers.append(watcher.start())
        return watcher

    def mount_new() -> None:
        for run in find_runs(archive, allow_empty=True):  # a fleet's page may open before its first run
            if run.run_id not in mounted:
                mounted[run.run_id] = len(mounted)
                view = RunView(run.directory)
                app.mount(f"/runs/{mounted[run.run_id]}", make_app(view, token, watcher_for(run, view)))
                runs_of.setdefault(run.camera, []).append((run.manifest.started_at, run.run_id))
                runs_of[run.camera].sort(reverse=True)

    mount_new()

    require_token(app, token, exempt=lambda path: path.startswith("/runs/"))  # a run's app checks its own

    def tile(camera: str) -> str:
        (_, latest), *earlier = runs_of[camera]
        links = "".join(
            f'<a data-base="/runs/{mounted[run_id]}/">{html.escape(started[:10])}</a>'
            for started, run_id in earlier[:EARLIER_SHOWN]
        )
        more = f" and {len(earlier) - EARLIER_SHOWN} more" if len(earlier) > EARLIER_SHOWN else ""
        run = (
            "" if latest == camera else f" {html.escape(latest.removeprefix(camera + '/'))}"
        )  # a run folder is its own camera
        return (
            f'<div><a class="tile" data-base="/runs/{mounted[latest]}/"><img alt=""><div><b>'
            f'{html.escape(camera)}</b>{run} <span class="state"></span></div>'
            '<div class="latest"></div><div class="silent"></div></a>'
            + (f'<div class="earlier">earlier: {links}{more}</div>' if earlier else "")
            + "</div>"
        )

    @app.get("/", response_class=HTMLResponse)
    def tiles() -> str:
        mount_new()
        cameras = f"{len(runs_of)} camera{'' if len(runs_of) == 1 else 's'}"
        return TILES.format(count=cameras, runs=len(mounted), tiles="".join(tile(c) for c in sorted(runs_of)))

    @app.get("/api/runs")
    def runs() -> list[dict]:
        mount_new()
        return [{"run_id": run_id, "path": f"/runs/{k}/"} for run_id, k in mounted.items()]

    app.state.alert_watchers = watchers  # stopped by whoever serves the app (`serve.server`)
    return app
