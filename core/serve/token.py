"""The token a served page needs when it is bound beyond this machine: `?token=` or
`Authorization: Bearer`, compared in constant time."""

import hmac
from collections.abc import Callable

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse


def require_token(
    app: FastAPI, token: str | None, exempt: Callable[[str], bool] = lambda path: False
) -> None:
    """Refuse, with 401, every request to `app` without the token (None: no token needed);
    `exempt(path)` names paths another app checks itself."""
    if token is None:
        return

    @app.middleware("http")
    async def _token(request: Request, call_next):
        if not exempt(request.url.path):
            given = request.query_params.get("token") or request.headers.get(
                "authorization", ""
            ).removeprefix("Bearer ")
            if not hmac.compare_digest(given.encode(), token.encode()):
                return JSONResponse({"error": "a token is needed (?token= or Authorization: Bearer)"}, 401)
        return await call_next(request)
