"""The FastAPI application factory.

Routers are listed by module path; each module exposes ``router``.  Owners of a
domain add their module here with a one-line edit.
"""

from __future__ import annotations

import importlib

from fastapi import FastAPI

ROUTER_MODULES: tuple[str, ...] = (
)


def create_app() -> FastAPI:
    app = FastAPI(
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
    return app


app = create_app()
