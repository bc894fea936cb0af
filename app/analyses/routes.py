"""``GET /api/v1/shafts/{id}/analysis``: lab-test results of a shaft's latest measurement set."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path
from pydantic import BaseModel

from app.analyses import service
from app.core.db import SessionDep
from app.core.security import ReadPrincipal
from app.physics.profile import ProfileError
from app.shafts.errors import InputError
from app.shafts.schemas import UtcDatetime

router = APIRouter(prefix="/api/v1/shafts", tags=["analyses"])
ShaftId = Annotated[int, Path(ge=1, le=2**31 - 1, description="Shaft id")]


class AnalysisOut(BaseModel):
    shaft_id: int
    measurement_id: int
    analysis_id: int
    config_hash: str
    config: dict[str, Any]
    created_at: UtcDatetime
    result: dict[str, Any]


@router.get("/{shaft_id}/analysis", response_model=AnalysisOut,
            summary="Lab-test results (zonal cpm, kickpoints) of the shaft's latest measurement set")
def get_analysis(shaft_id: ShaftId, session: SessionDep, principal: ReadPrincipal) -> AnalysisOut:
    """Stored results of the thesis lab suite, computed and stored on first request."""
    try:
        measurement, analysis = service.latest_analysis(session, principal.lab_id, shaft_id)
    except ProfileError as err:
        raise InputError(("path", "shaft_id"), f"shaft {shaft_id} cannot be analysed: {err}") from None
    out = AnalysisOut(shaft_id=shaft_id, measurement_id=measurement.id, analysis_id=analysis.id,
                      config_hash=analysis.config_hash, config=analysis.config,
                      created_at=analysis.created_at, result=analysis.result)
    session.commit()
    return out
