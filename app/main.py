"""The FastAPI application factory.

Routers are listed by module path; each module exposes ``router``.  Owners of a
domain add their module here with a one-line edit.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import DataError

from app.core.db import ReadPathUnavailable, dispose_read_connections
from app.core.limits import RequestLimits
from app.core.settings import get_settings
from app.jobs import service as jobs_service
from app.shafts.errors import ConflictError, InputError, NotFoundError

# The shaft library first: routes are matched in order, and GET one shaft is the hottest request.
ROUTER_MODULES: tuple[str, ...] = (
    "app.shafts.routes",
    "app.labs.routes",
    "app.audit.routes",
    "app.analyses.routes",
    "app.jobs.routes",
    "app.optimisation.routes",
    "app.fitting.routes",
    "app.simulations.routes",
)

FRONTEND_DIR = Path(__file__).resolve().parent.parent / "frontend"
# Paths whose bodies may exceed max_upload_bytes (a whole rack in one request).
LARGE_BODY_PATHS = ("/api/v1/shafts/bulk",)


def _json_safe(value: Any) -> Any:
    """Echoed input without NaN/inf (not JSON) and without long echoes of a whole body."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def _install_error_handlers(app: FastAPI) -> None:
    """Domain errors -> 4xx in FastAPI's ``{"detail": [...]}`` shape, naming the field and the reason."""

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
        detail = []
        for err in jsonable_encoder(exc.errors()):
            if "input" in err and len(repr(err["input"])) > 200:
                err.pop("input")
            detail.append(_json_safe(err))
        return JSONResponse({"detail": detail}, status_code=422)

    # A number a route did not bound (e.g. an id beyond 64 bits) reaching the driver is still the
    # client's bad input: answer 422 rather than 500.  Routes should bound their ids themselves.
    @app.exception_handler(OverflowError)
    @app.exception_handler(DataError)
    async def _out_of_range(request: Request, exc: Exception) -> JSONResponse:
        return JSONResponse({"detail": [{"loc": ["request"], "type": "out_of_range",
                                         "msg": f"a value in the request is out of range for the database "
                                                f"({type(exc).__name__})"}]}, status_code=422)

    @app.exception_handler(InputError)
    async def _input_error(_request: Request, exc: InputError) -> JSONResponse:
        return JSONResponse({"detail": [exc.to_detail()]}, status_code=422)

    @app.exception_handler(NotFoundError)
    async def _not_found(_request: Request, exc: NotFoundError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=404)

    @app.exception_handler(ConflictError)
    async def _conflict(_request: Request, exc: ConflictError) -> JSONResponse:
        return JSONResponse({"detail": [exc.to_detail()]}, status_code=409)

    @app.exception_handler(ReadPathUnavailable)
    async def _database_unavailable(_request: Request, exc: ReadPathUnavailable) -> JSONResponse:
        return JSONResponse({"detail": f"database unavailable: {exc}; retry shortly"}, status_code=503,
                            headers={"Retry-After": "5"})


@asynccontextmanager
async def _lifespan(_app: FastAPI) -> AsyncIterator[None]:
    jobs_service.start_background_publishing()
    try:
        yield
    finally:
        await run_in_threadpool(jobs_service.stop_background_publishing)
        await dispose_read_connections()


def create_app() -> FastAPI:
    settings = get_settings()
    app = FastAPI(
        lifespan=_lifespan,
        title="ShaftLab",
        version="0.1.0",
        description="Golf-shaft EI profiles, lab-test predictions, swing simulation and optimisation jobs.",
        docs_url="/docs",
        openapi_url="/api/v1/openapi.json",
    )

    @app.get("/api/v1/health", tags=["meta"])
    def health() -> dict[str, str]:
        return {"status": "ok"}

    for name in ROUTER_MODULES:
        module = importlib.import_module(name)
        app.include_router(module.router)
    _install_error_handlers(app)

    def body_limit(path: str) -> int:
        if path in LARGE_BODY_PATHS:
            return settings.max_bulk_bytes
        return settings.max_upload_bytes

    app.add_middleware(RequestLimits, max_body_bytes=body_limit, max_json_depth=settings.max_json_depth)

    # UI (issue 7): the static frontend at "/", mounted last so the /api/v1 routes win.
    if (FRONTEND_DIR / "index.html").is_file():
        app.mount("/", StaticFiles(directory=FRONTEND_DIR, html=True), name="frontend")
    return app


app = create_app()
