"""The web app of `traffic3d calibrate LINES.yaml --label --frame IMG -o CAMERA.yaml` (FastAPI):
a page to label a camera's lines on one of its frames by clicking, calibrated as it is labelled.

    GET  /                the page (served from the package: no CDN)
    GET  /api/frame.jpg   the frame
    GET  /api/lines       the lines file as the session began (the file on disk, or an empty one)
    GET  /api/edges       the frame's long smooth edges, polylines of pixels, for the `edge` tool
    POST /api/solve       a lines file (JSON): the camera's report, the overlay (JPEG, base64) and
                          the image-to-road mapping for the pointer's readout, or 400 with the
                          one-line reason it gives no camera
    POST /api/save        the same, then both files written: where they went, or 400

The lines file and the camera go only where the command line named them; nothing in a request
is a path. With a token, every request must carry it, as with `traffic3d serve`.
"""

import base64
from typing import Annotated, Any

from fastapi import Body, FastAPI
from fastapi.responses import JSONResponse, Response

from traffic3d.core.calibration.labelling import LabelSession, road_mapping
from traffic3d.core.errors import Traffic3dError
from traffic3d.core.serve.page_app import page_app


def make_labeller_app(session: LabelSession, token: str | None = None) -> FastAPI:
    """The labelling page of `calibrate --label`: the frame, the traced edges, and an API that calibrates the
    lines after each click and saves them."""
    app = page_app("traffic3d labeller", "labeller.html", token)

    @app.get("/api/frame.jpg")
    def frame() -> Response:
        return Response(session.frame_jpeg(), media_type="image/jpeg")

    @app.get("/api/lines")
    def lines() -> dict:
        return {"lines": session.initial, "path": str(session.lines_path), "camera": str(session.camera_path)}

    @app.get("/api/edges")
    def edges() -> dict:
        return {"edges": session.edges()}

    @app.post("/api/solve")
    def solve(raw: Annotated[Any, Body()]) -> Response:
        try:
            result, report, overlay = session.solve(raw)
        except Traffic3dError as exc:
            return JSONResponse({"error": str(exc)}, 400)
        on_road = report["points"][0]["image_px"] if "points" in report else None
        return JSONResponse(
            {
                "report": report,
                "overlay": base64.b64encode(overlay).decode("ascii"),
                "road": road_mapping(result, on_road),
            }
        )

    @app.post("/api/save")
    def save(raw: Annotated[Any, Body()]) -> Response:
        try:
            return JSONResponse({"saved": session.save(raw)})
        except Traffic3dError as exc:
            return JSONResponse({"error": str(exc)}, 400)

    return app
