"""The web app of `traffic3d serve` (FastAPI): the page, the run's frames with overlays, the
bird's-eye view's data, and the event feed as server-sent events.

    GET /                      the page (served from the package: no CDN)
    GET /api/run               the run: status, frames, fps, size, events so far, where its vehicles have been
    GET /api/frame/{n}.jpg     frame n with boxes, ids, km/h, 3D boxes and event labels (?grid=1:
                               and the road's metre grid from the run's camera, to check it)
    GET /api/ground/{n}        the vehicles on the road at frame n (footprints too), their trails, and whether the
                               camera had left its calibrated view (`camera_moved`, `view_zoom`)
    GET /api/events            every event so far (?type= to filter)
    GET /api/events/stream     the events as server-sent events, each as soon as it is written
    GET /api/alerts            the alerts sent so far

Only frame numbers come from a request, never a path, so nothing outside the run can be
reached. With a token, every request must carry it (`?token=` or `Authorization: Bearer`).
"""

import asyncio
import json

from fastapi import FastAPI, HTTPException, Query, Request
from fastapi.responses import Response, StreamingResponse

from traffic3d.core.serve.jsonl_tail import JsonlTail
from traffic3d.core.serve.page_app import page_app
from traffic3d.core.serve.run_view import RunView

POLL_S = 0.05  # how often the event stream looks for new lines
KEEP_ALIVE_S = 2.0


def make_app(view: RunView, token: str | None = None, alerts=None) -> FastAPI:
    """The operator's page over one run (live or finished): the page itself, and the API it polls for the
    run's summary, frames, tracks, events and the video frame."""
    app = page_app("traffic3d", "index.html", token)

    @app.get("/api/run")
    def run() -> dict:
        return view.summary()

    @app.get("/api/frame/{frame}.jpg")
    def frame(frame: int, grid: bool = False) -> Response:
        if frame < 0 or frame >= max(view.summary()["frames"], 1):
            raise HTTPException(404, f"frame {frame} is not in the run")
        return Response(view.frame_jpeg(frame, grid), media_type="image/jpeg")

    @app.get("/api/ground/{frame}")
    def ground(frame: int) -> dict:
        if frame < 0:
            raise HTTPException(404, f"frame {frame} is not in the run")
        return view.ground_at(frame)

    @app.get("/api/events")
    def events(type: str | None = Query(None)) -> list[dict]:
        return [e for e in view.events() if type is None or e["event_type"] == type]

    @app.get("/api/alerts")
    def sent_alerts() -> list[dict]:
        return alerts.sent if alerts is not None else []

    @app.get("/api/events/stream")
    async def stream(request: Request) -> StreamingResponse:
        async def lines():
            tail = JsonlTail(view.run_dir / "events.jsonl")
            idle = 0
            while not await request.is_disconnected():
                for event in tail.new_records():
                    yield f"data: {json.dumps(event)}\n\n"
                idle += 1
                if idle * POLL_S >= KEEP_ALIVE_S:
                    idle = 0
                    yield ": keep-alive\n\n"
                await asyncio.sleep(POLL_S)

        return StreamingResponse(
            lines(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"}
        )

    return app
