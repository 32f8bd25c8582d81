"""A web app that serves one page of the package's `static/` folder at `/` (no CDN, no API
docs), guarded by a token when it has one: what the run's page and the labelling page share."""

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import HTMLResponse

from traffic3d.core.serve.token import require_token

STATIC = Path(__file__).resolve().parent / "static"


def page_app(title: str, page: str, token: str | None = None) -> FastAPI:
    """The app with `static/<page>` at `/`; the caller adds its API routes."""
    app = FastAPI(title=title, docs_url=None, redoc_url=None, openapi_url=None)
    require_token(app, token)

    @app.get("/", response_class=HTMLResponse)
    def served() -> str:
        return (STATIC / page).read_text(encoding="utf-8")

    return app
