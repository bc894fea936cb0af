"""REST routes of the simulations (issues 5, 17): ``POST /api/v1/simulations/{flight,impact,swing,fit-golfer}``,
``GET /api/v1/simulations/golfers``.

Thin and synchronous: parse, authorise, compute, return.  Nothing is stored, so the ``read`` scope
suffices (as for the fitting computations).  A swing takes a shaft of the caller's lab
(``shaft_id``; another lab's is a 404) or inline points.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.core.security import ReadPrincipal
from app.core.uow import SessionDep
from app.simulations import service
from app.simulations.schemas import FitGolferIn, FlightIn, ImpactIn, SwingIn

router = APIRouter(tags=["simulations"])


@router.post("/api/v1/simulations/flight", response_model=dict[str, Any],
             summary="Ball flight from ball speed, launch, spin, air and wind")
def flight(body: FlightIn, principal: ReadPrincipal) -> dict[str, Any]:
    return service.flight(body)


@router.post("/api/v1/simulations/impact", response_model=dict[str, Any],
             summary="Club-ball impact from club data, then the flight")
def impact(body: ImpactIn, principal: ReadPrincipal) -> dict[str, Any]:
    return service.impact(body)


@router.post("/api/v1/simulations/swing", response_model=dict[str, Any],
             summary="A golfer's swing with a shaft (one drive for every shaft of a length), impact and flight")
def swing(body: SwingIn, session: SessionDep, principal: ReadPrincipal) -> dict[str, Any]:
    return service.swing(session, principal.lab_id, body)


@router.post("/api/v1/simulations/fit-golfer", response_model=dict[str, Any],
             summary="Fit a golfer's drive to a delivery measured with this shaft")
def fit_golfer(body: FitGolferIn, session: SessionDep, principal: ReadPrincipal) -> dict[str, Any]:
    return service.fit_golfer(session, principal.lab_id, body)


@router.get("/api/v1/simulations/golfers", response_model=list[dict[str, Any]],
            summary="Golfer presets: published deliveries per club and their sources")
def golfers(principal: ReadPrincipal) -> list[dict[str, Any]]:
    return service.golfer_presets()
