"""Library and shaft exports with the lab-test predictions, rounded to the instruments' precision.

Issue 13: the exports printed binary-float noise (``0.3350000000000001``) and carried no
predictions. Here every number is rounded to a fixed number of decimals per quantity
(:data:`DECIMALS`), a step no coarser than the instrument that measures it, so the rounding never
removes a measured digit:

=====================  ========  =================================================
quantity               decimals  instrument
=====================  ========  =================================================
length, balance (in)   3         rule / balance jig, 1/32 in = 0.031 in
diameter (in)          4         calipers, 0.0005 in
mass (g)               2         scale, 0.1 g
torque (deg)           2         torque rig, 0.1 deg
position (mm)          2         EI machine carriage, 0.1 mm
EI (N m^2)             3         EI machine, about 0.1 % of 1-1,000 N m^2
frequency (cpm)        1         frequency analyser, 1 cpm
kickpoint (mm)         1         FE prediction; shown in 0.1 mm
=====================  ========  =================================================

The predictions are those of ``GET /shafts/{id}/analysis`` without a query: the lab's default
standard fitted to the shaft, for its latest measurement set (computed and stored when missing,
so the caller commits).
"""

from __future__ import annotations

import csv
import io
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analyses.service import shaft_analysis
from app.core.csv_safe import csv_safe_cell
from app.core.errors import NotFoundError
from app.physics.profile import ProfileError
from app.shafts import service
from app.shafts.csv import write_ei_csv
from app.shafts.models import Shaft

DECIMALS: dict[str, int] = {
    "length_in": 3, "balance_point_in": 3, "tip_diameter_in": 4, "butt_diameter_in": 4, "mass_g": 2,
    "torque_deg": 2, "position_mm": 2, "ei_nm2": 3, "cantilever_mm": 1, "cpm": 1,
    "buckling_kickpoint_mm": 1, "static_kickpoint_mm": 1, "chart_cpm": 1,
}


def rounded(key: str, value: Any) -> Any:
    """``value`` rounded to the decimals of ``key`` (unchanged when ``key`` has none or it is not a float).

    ``round`` of a float gives the shortest repr of the nearest double, so ``0.33500000000000002``
    prints as ``0.335``.
    """
    if isinstance(value, float) and key in DECIMALS:
        return round(value, DECIMALS[key])
    return value


def round_tree(doc: Any, key: str | None = None) -> Any:
    """A JSON document with every float under a key of :data:`DECIMALS` rounded (recursively)."""
    if isinstance(doc, dict):
        return {k: round_tree(v, k) for k, v in doc.items()}
    if isinstance(doc, list):
        return [round_tree(v, key) for v in doc]
    return rounded(key, doc) if key is not None else doc


def predictions(session: Session, lab_id: int, shaft_id: int) -> dict[str, Any]:
    """The lab-test predictions of a shaft's latest measurement set, as an export carries them.

    Returns ``{"standard", "zones": [{"cantilever_mm", "cpm"}], "flex",
    "buckling_kickpoint_mm", "static_kickpoint_mm"}`` (kickpoints from the tip), or
    ``{"unavailable": reason}`` for a shaft with no measurement or one the suite cannot analyse.
    """
    try:
        analysis = shaft_analysis(session, lab_id, shaft_id)
    except NotFoundError:
        return {"unavailable": "no measurement set"}
    except ProfileError as err:
        return {"unavailable": f"{err.field}: {err}" if getattr(err, "field", None) else str(err)}
    result = analysis.result

    def kick(test: str) -> float | None:
        return None if not result.get(test) else 1e3 * result[test]["max_deflection_from_tip_m"]

    return round_tree({
        "standard": (result.get("standard") or {}).get("name"),
        "zones": [{"cantilever_mm": z["cantilever_mm"], "cpm": z["cpm"]} for z in result.get("zonal", [])],
        "flex": (result.get("flex") or {}).get("label"),
        "buckling_kickpoint_mm": kick("buckling"),
        "static_kickpoint_mm": kick("static"),
    })


def _shaft_ids(session: Session, lab_id: int, shaft_id: int | None) -> list[int]:
    stmt = select(Shaft.id).where(Shaft.lab_id == lab_id).order_by(Shaft.id)
    if shaft_id is not None:
        stmt = stmt.where(Shaft.id == shaft_id)
    return list(session.scalars(stmt))


def export_json(session: Session, lab_id: int, shaft_id: int | None = None) -> dict[str, Any]:
    """:func:`app.shafts.service.export_json` (the re-importable bulk format), rounded, each shaft
    with its ``predictions`` (ignored when the export is imported again)."""
    doc = service.export_json(session, lab_id, shaft_id).model_dump(mode="json")
    for item, sid in zip(doc["shafts"], _shaft_ids(session, lab_id, shaft_id), strict=True):
        item["predictions"] = predictions(session, lab_id, sid)
    return round_tree(doc)


def export_library_csv(session: Session, lab_id: int) -> str:
    """One row per shaft: the metadata columns of :data:`service.LIBRARY_CSV_COLUMNS`, then the
    predictions: standard, flex, one ``cpm_<L>mm`` column per zone length any shaft used (blank
    where a shaft is too short for it), kickpoints (mm from tip) and why a shaft has none."""
    shafts = session.scalars(select(Shaft).where(Shaft.lab_id == lab_id).order_by(Shaft.id)).all()
    outs = service.shafts_out(session, shafts)
    preds = [predictions(session, lab_id, s.id) for s in shafts]
    zones = sorted({z["cantilever_mm"] for p in preds for z in p.get("zones", [])}, reverse=True)
    zone_columns = [f"cpm_{z:g}mm" for z in zones]
    columns = [*service.LIBRARY_CSV_COLUMNS, "predicted_standard", "predicted_flex", *zone_columns,
               "buckling_kickpoint_mm", "static_kickpoint_mm", "predictions_unavailable"]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for shaft_out, pred in zip(outs, preds, strict=True):
        row = {k: rounded(k, v) for k, v in shaft_out.model_dump(mode="json").items()}
        row["tags"] = "|".join(row["tags"])
        row["predicted_standard"] = pred.get("standard")
        row["predicted_flex"] = pred.get("flex")
        by_zone = {z["cantilever_mm"]: z["cpm"] for z in pred.get("zones", [])}
        row.update({col: by_zone.get(z) for col, z in zip(zone_columns, zones, strict=True)})
        row["buckling_kickpoint_mm"] = pred.get("buckling_kickpoint_mm")
        row["static_kickpoint_mm"] = pred.get("static_kickpoint_mm")
        row["predictions_unavailable"] = pred.get("unavailable")
        writer.writerow(["" if row[c] is None else csv_safe_cell(row[c]) for c in columns])
    return out.getvalue()


def export_shaft_csv(session: Session, lab_id: int, shaft_id: int) -> str:
    """The shaft's latest EI profile as ``position_mm,ei_nm2`` (the upload reads it back), rounded.

    A ``mass_g_per_in`` column follows when the shaft's ``mass_profile`` has its stations at these
    points (an uploaded file's mass column, or a table posted at the same positions), written as
    stored (g/in, not rounded) so the upload reads the same table back.  A table at other stations
    is left out rather than interpolated onto the points, which would change it: the JSON export
    carries it whole.
    """
    shaft = service.get_shaft(session, lab_id, shaft_id)
    m = service.latest_measurement(session, lab_id, shaft_id)
    if m is None:
        raise NotFoundError("measurement set of shaft", shaft_id)
    return write_ei_csv([rounded("position_mm", float(p)) for p in m.position_mm],
                        [rounded("ei_nm2", float(e)) for e in m.ei_nm2],
                        service.mass_at_points(shaft.mass_profile, m.position_mm))
