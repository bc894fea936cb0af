"""The shaft library's operations.  Every function takes a ``Session`` and the caller's
``lab_id`` and touches only that lab's rows; none commits (the route commits once, so a
request is one transaction).

Physical meaning of an EI profile (EI > 0, positions strictly increasing and on the
shaft, at least 3 points, a reproducible balance point) is checked by
:func:`app.physics.profile.profile_from_points`, never re-implemented here.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
from collections.abc import Sequence
from datetime import UTC, datetime, timedelta
from typing import Any

from pydantic import TypeAdapter, ValidationError
from sqlalchemy import bindparam, delete, func, or_, select
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session

from app.core.csv_safe import csv_safe_cell
from app.core.db import as_utc
from app.core.errors import (
    MASS_TABLE_API_FIELDS,
    PROFILE_API_FIELDS,
    ConflictError,
    InputError,
    NotFoundError,
    plain_message,
    profile_input_error,
)
from app.core.read_path import read_rows
from app.physics.profile import (
    MIN_MEASUREMENTS,
    EIProfile,
    ProfileError,
    check_mass_table,
    profile_from_points,
)
from app.physics.units import MM_PER_IN, g_per_in_to_kg_per_m, g_to_kg
from app.shafts.csv import (
    FILE_LOC,
    ParsedCsv,
    check_json_points,
    check_points,
    locate_profile_error,
)
from app.shafts.models import IdempotencyKey, MeasurementSet, Shaft, ShaftTag
from app.shafts.schemas import (
    EXPORT_FORMAT,
    BulkImport,
    LibraryExport,
    MassProfile,
    MeasurementIn,
    MeasurementOut,
    MeasurementSummary,
    ShaftFields,
    ShaftImport,
    ShaftOut,
    ShaftUpdate,
)


def insert_unless_exists(session: Session, model: type, values: dict[str, Any], unique: Sequence[str]) -> int | None:
    """``INSERT .. ON CONFLICT (unique) DO NOTHING RETURNING id``: the new id, or None if a row exists.

    Concurrency-safe on both databases without savepoints (which pysqlite mishandles):
    PostgreSQL makes a concurrent inserter of the same key wait for the first transaction and
    then do nothing; SQLite serialises writers, so the second sees the committed row.
    """
    insert = pg_insert if session.get_bind().dialect.name == "postgresql" else sqlite_insert
    stmt = insert(model).values(**values).on_conflict_do_nothing(index_elements=list(unique))
    return session.execute(stmt.returning(model.id)).scalar_one_or_none()


# --- physics bridge --------------------------------------------------------------------------


def build_profile(length_in: float, mass_g: float, balance_point_in: float | None,
                  position_mm: Sequence[float], ei_nm2: Sequence[float],
                  mass_profile: Sequence[Any] | None = None, mapping: str = "regions") -> EIProfile:
    """An :class:`EIProfile` from shaft metadata in fitters' units and EI points.

    Parameters
    ----------
    length_in, mass_g : float
        Shaft length (in) and mass (g).
    balance_point_in : float or None
        Balance point from the tip (in); None gives a uniform mass per length.
    position_mm, ei_nm2 : sequence of float
        Measurement positions from the tip (mm) and EI (N m^2).
    mass_profile : sequence of ``MassPoint`` or of dicts with ``position_in``, ``mass_g_per_in``, or None
        A tabulated mass per length (the shaft's ``mass_profile``).
    mapping : {"regions", "linear"}
        How the points become EI(x) (a stored shaft's is "regions").

    Raises
    ------
    ProfileError
        From :func:`profile_from_points`, naming the field and the 1-based point.
    """
    stations, values = _mass_table_si(mass_profile)
    return profile_from_points(
        list(position_mm), list(ei_nm2),
        length_mm=length_in * MM_PER_IN,
        mass_kg=g_to_kg(mass_g),
        balance_point_mm=None if balance_point_in is None else balance_point_in * MM_PER_IN,
        mass_position_mm=stations, mass_per_length_kg_per_m=values, mapping=mapping,
    )


def _mass_table_si(mass_profile: Sequence[Any] | None) -> tuple[list[float] | None, list[float] | None]:
    """A ``mass_profile`` (``MassPoint`` models or their dicts) as stations (mm) and kg/m, or (None, None)."""
    if mass_profile is None:
        return None, None
    table = [dict(p) if isinstance(p, dict) else p.model_dump() for p in mass_profile]
    return ([p["position_in"] * MM_PER_IN for p in table],
            [g_per_in_to_kg_per_m(p["mass_g_per_in"]) for p in table])


def check_shaft_mass_table(meta: Shaft | ShaftFields, loc: tuple = ("body",), parsed: ParsedCsv | None = None) -> None:
    """A shaft's ``mass_profile`` against its length, mass and balance point, with or without a
    measurement set (the points are checked with the table again when one comes).

    ``parsed``: the CSV the table came from (its mass column, :func:`file_mass_profile`); its
    points' meaning is checked first (a file in the wrong units gets the unit hint, not the
    table's sum), and a table error names the file's row and column.
    """
    if meta.mass_profile is None:
        return
    from_file = parsed is not None and parsed.mass_column is not None
    if from_file:
        check_points(parsed, meta.length_in * MM_PER_IN)
    stations, values = _mass_table_si(meta.mass_profile)
    try:
        check_mass_table(stations, values, length_mm=meta.length_in * MM_PER_IN, mass_kg=g_to_kg(meta.mass_g),
                         balance_point_mm=None if meta.balance_point_in is None else meta.balance_point_in * MM_PER_IN)
    except ProfileError as err:
        if from_file and err.field in MASS_TABLE_API_FIELDS:
            raise locate_profile_error(parsed, err) from None
        raise profile_input_error(err, loc=loc) from None


_MASS_PROFILE = TypeAdapter(MassProfile)


def file_mass_profile(meta: ShaftFields, parsed: ParsedCsv) -> ShaftFields:
    """``meta`` with the CSV's mass column as its ``mass_profile`` (``meta`` itself without one).

    Raises
    ------
    InputError
        At the file's row and column when the table breaks ``MassProfile``'s rules (at most 500
        stations, each on the schema's ranges); its meaning is checked on store.
    """
    table = parsed.mass_profile
    # Under 3 points the file fails on its EI points ("at least 3 measurements"): that error, not the
    # table's "at least 2 stations", is the one to read first.
    if table is None or len(parsed.position_mm) < MIN_MEASUREMENTS:
        return meta
    try:
        return meta.model_copy(update={"mass_profile": _MASS_PROFILE.validate_python(table)})
    except ValidationError as err:
        first = err.errors()[0]
        loc = first["loc"]
        index = loc[0] if loc and isinstance(loc[0], int) else None
        if index is None and first["type"] == "too_long":
            index = first["ctx"]["max_length"]  # the first station past the limit
        row = parsed.rows[index] if index is not None and index < len(parsed.rows) else None
        field = loc[1] if len(loc) > 1 else "mass_g_per_in"
        raise InputError(FILE_LOC, f"mass per length: {plain_message(first)}", row=row,
                         column=parsed.column_for(str(field))) from None


def mass_at_points(mass_profile: Sequence[Any] | None, position_mm: Sequence[float], *,
                   tol_mm: float = 1e-6) -> list[float] | None:
    """The table's mass per length (g/in) at ``position_mm`` when its stations are those points
    (within ``tol_mm``: by default 1e-6 mm, the float noise of in <-> mm), else None: a table elsewhere
    is not forced onto the points (the JSON export carries it whole)."""
    if not mass_profile or len(mass_profile) != len(position_mm):
        return None
    table = [dict(p) if isinstance(p, dict) else p.model_dump() for p in mass_profile]
    if all(math.isclose(t["position_in"] * MM_PER_IN, float(p), rel_tol=0.0, abs_tol=tol_mm)
           for t, p in zip(table, position_mm, strict=True)):
        return [float(t["mass_g_per_in"]) for t in table]
    return None


# Half the CSV export's 0.01 mm position step, and float noise.
EXPORT_POSITION_TOLERANCE_MM = 0.0051


def _check_file_mass(shaft: Shaft, parsed: ParsedCsv) -> None:
    """A measurement CSV's mass column on an existing shaft must be the shaft's table at the same
    stations: a measurement set is immutable and belongs to the shaft, so it does not change the
    shaft's mass table (``PATCH mass_profile`` does); a re-uploaded export passes."""
    column = parsed.mass_column
    fix = "a measurement set does not change the shaft's mass table: PATCH the shaft's mass_profile, or leave " \
          "the column out"
    if not shaft.mass_profile:
        raise InputError(FILE_LOC, f"this shaft has no mass_profile; {fix}", row=0, column=column)
    # The CSV export rounds positions to 0.01 mm: its own file, posted back, matches within half a step.
    stored = mass_at_points(shaft.mass_profile, parsed.position_mm, tol_mm=EXPORT_POSITION_TOLERANCE_MM)
    if stored is None:
        stations = [float(p["position_in"]) * MM_PER_IN for p in shaft.mass_profile]
        if len(stations) != len(parsed.position_mm):
            why = f"has {len(stations)} stations, this file {len(parsed.position_mm)} rows"
        else:
            far = max(range(len(stations)), key=lambda i: abs(stations[i] - parsed.position_mm[i]))
            why = (f"has a station at {stations[far]:.3f} mm where this file's row {parsed.rows[far]} is at "
                   f"{parsed.position_mm[far]:.3f} mm")
        raise InputError(FILE_LOC, f"the shaft's mass_profile {why}; {fix}", row=0, column=column)
    for row, want, got in zip(parsed.rows, stored, parsed.mass_g_per_in, strict=True):
        if not math.isclose(want, got, rel_tol=1e-9, abs_tol=1e-12):
            raise InputError(FILE_LOC, f"{got:g} g/in, but the shaft's mass_profile has {want:g} g/in here; {fix}",
                             row=row, column=column)


def profile_of(shaft: Shaft, measurement: MeasurementSet) -> EIProfile:
    """The EI profile of ``shaft`` as measured in ``measurement``."""
    return build_profile(shaft.length_in, shaft.mass_g, shaft.balance_point_in,
                         measurement.position_mm, measurement.ei_nm2, shaft.mass_profile)


def _check_points(meta: Shaft | ShaftFields, position_mm: list[float], ei_nm2: list[float], *,
                  points_loc: tuple, parsed: ParsedCsv | None) -> None:
    # Meaning before form (issue 13): every implausible row at once, with a unit hint.
    length_mm = meta.length_in * MM_PER_IN if meta.length_in and meta.length_in > 0 else None
    if parsed is not None:
        check_points(parsed, length_mm)
    else:
        check_json_points(position_mm, ei_nm2, length_mm, points_loc)
    try:
        build_profile(meta.length_in, meta.mass_g, meta.balance_point_in, position_mm, ei_nm2, meta.mass_profile)
    except ProfileError as err:
        if parsed is not None and err.field not in _SHAFT_PROFILE_ERRORS:
            raise locate_profile_error(parsed, err) from None
        raise profile_input_error(err, points_loc=points_loc) from None


# --- reading ---------------------------------------------------------------------------------


def _measurement_stats(session: Session, shaft_ids: Sequence[int]) -> dict[int, tuple[int, int]]:
    """``{shaft_id: (measurement_count, latest_measurement_id)}``; latest = last uploaded."""
    if not shaft_ids:
        return {}
    rows = session.execute(
        select(MeasurementSet.shaft_id, func.count(), func.max(MeasurementSet.id))
        .where(MeasurementSet.shaft_id.in_(shaft_ids))
        .group_by(MeasurementSet.shaft_id)
    ).all()
    return {shaft_id: (count, latest) for shaft_id, count, latest in rows}


def _out(shaft: Shaft, stats: tuple[int, int] | None) -> ShaftOut:
    count, latest = stats or (0, None)
    return ShaftOut(
        id=shaft.id, name=shaft.name, manufacturer=shaft.manufacturer, model=shaft.model, flex=shaft.flex,
        length_in=shaft.length_in, mass_g=shaft.mass_g, balance_point_in=shaft.balance_point_in,
        tip_diameter_in=shaft.tip_diameter_in, butt_diameter_in=shaft.butt_diameter_in,
        torque_deg=shaft.torque_deg, mass_profile=shaft.mass_profile, notes=shaft.notes, tags=shaft.tags,
        created_at=shaft.created_at, updated_at=shaft.updated_at,
        latest_measurement_id=latest, measurement_count=count,
    )


def shaft_out(session: Session, shaft: Shaft) -> ShaftOut:
    """The API view of one shaft, with its measurement count and latest measurement id."""
    return _out(shaft, _measurement_stats(session, [shaft.id]).get(shaft.id))


def shafts_out(session: Session, shafts: Sequence[Shaft]) -> list[ShaftOut]:
    """The API view of several shafts, with one query for all their measurement statistics."""
    stats = _measurement_stats(session, [s.id for s in shafts])
    return [_out(s, stats.get(s.id)) for s in shafts]


# The read paths (GET one, list) are Core statements on the tables, not ORM queries: about 3x
# less CPU per request, which is what GET latency under concurrent load is made of.
_S = Shaft.__table__.c
_M = MeasurementSet.__table__.c
_T = ShaftTag.__table__.c
_SHAFT_COLUMNS = [c for c in Shaft.__table__.c if c.name != "lab_id"]
_SHAFT_OUT = select(
    *_SHAFT_COLUMNS,
    select(func.count()).where(_M.shaft_id == _S.id).scalar_subquery().label("measurement_count"),
    select(func.max(_M.id)).where(_M.shaft_id == _S.id).scalar_subquery().label("latest_measurement_id"),
)
# One row per tag (one with a NULL tag for an untagged shaft): the whole view in one statement.
_ONE_SHAFT_OUT = (_SHAFT_OUT.add_columns(_T.tag)
                  .outerjoin(ShaftTag.__table__, _T.shaft_id == _S.id)
                  .where(_S.id == bindparam("shaft_id"), _S.lab_id == bindparam("lab_id"))
                  .order_by(_T.tag))
_TAGS_OF = (select(_T.shaft_id, _T.tag).where(_T.shaft_id.in_(bindparam("shaft_ids", expanding=True)))
            .order_by(_T.tag))


def _outs_from_rows(session: Session, rows: Sequence[Any]) -> list[ShaftOut]:
    tags: dict[int, list[str]] = {row["id"]: [] for row in rows}
    if tags:
        for shaft_id, tag in session.execute(_TAGS_OF, {"shaft_ids": list(tags)}):
            tags[shaft_id].append(tag)
    return [ShaftOut(**row, tags=tags[row["id"]]) for row in rows]


async def read_shaft_out(lab_id: int, shaft_id: int) -> ShaftOut:
    """:func:`get_shaft` and :func:`shaft_out` in one statement on the event loop
    (:func:`app.core.read_path.read_rows`): the hot read path."""
    rows = await read_rows(_ONE_SHAFT_OUT, {"shaft_id": shaft_id, "lab_id": lab_id})
    if not rows:
        raise NotFoundError("shaft", shaft_id)
    fields = rows[0]._asdict()
    del fields["tag"]
    return ShaftOut(**fields, tags=[row.tag for row in rows if row.tag is not None])


def get_shaft(session: Session, lab_id: int, shaft_id: int) -> Shaft:
    """The lab's shaft ``shaft_id``; :class:`NotFoundError` for a missing or another lab's shaft."""
    shaft = session.scalar(select(Shaft).where(Shaft.id == shaft_id, Shaft.lab_id == lab_id))
    if shaft is None:
        raise NotFoundError("shaft", shaft_id)
    return shaft


def _filters(lab_id: int, q: str | None, manufacturer: str | None, flex: str | None,
             tag: str | None) -> list:
    where = [_S.lab_id == lab_id]
    if q:
        pattern = f"%{_escape_like(q.strip().lower())}%"
        where.append(or_(func.lower(_S.name).like(pattern, escape="\\"),
                         func.lower(_S.manufacturer).like(pattern, escape="\\")))
    # Manufacturer and tag match a part, as the search box does (issue 13: "Project" finds
    # "Project X"); flex stays whole, or "X" would also find "TX".
    if manufacturer:
        where.append(func.lower(_S.manufacturer).like(_contains(manufacturer), escape="\\"))
    if flex:
        where.append(func.lower(_S.flex) == flex.strip().lower())
    if tag:
        where.append(_S.id.in_(select(_T.shaft_id).where(_T.lab_id == lab_id,
                                                          func.lower(_T.tag).like(_contains(tag), escape="\\"))))
    return where


def _contains(text: str) -> str:
    return f"%{_escape_like(text.strip().lower())}%"


def _escape_like(text: str) -> str:
    return text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")


def list_shafts(session: Session, lab_id: int, *, q: str | None = None, manufacturer: str | None = None,
                flex: str | None = None, tag: str | None = None, sort: str = "name", page: int = 1,
                page_size: int = 50) -> tuple[list[ShaftOut], int]:
    """One page of the lab's shafts, filtered and sorted, and the total number that match.

    ``q`` matches a case-insensitive substring of the name or the manufacturer; ``manufacturer``
    a substring of the manufacturer and ``tag`` of any tag (case-insensitive); ``flex`` the
    whole label, case-insensitively.
    ``sort`` is a field name, ``-`` in front for descending; ties go by id.
    """
    where = _filters(lab_id, q, manufacturer, flex, tag)
    total = session.scalar(select(func.count()).select_from(Shaft.__table__).where(*where)) or 0
    column = _S[sort.lstrip("-")]
    order = (column.desc(), _S.id.desc()) if sort.startswith("-") else (column.asc(), _S.id.asc())
    rows = session.execute(_SHAFT_OUT.where(*where).order_by(*order)
                           .offset((page - 1) * page_size).limit(page_size)).mappings().all()
    return _outs_from_rows(session, rows), total


def list_measurements(session: Session, lab_id: int, shaft_id: int) -> list[MeasurementSummary]:
    """The shaft's measurement sets, oldest first, without their points."""
    get_shaft(session, lab_id, shaft_id)
    rows = session.scalars(select(MeasurementSet).where(MeasurementSet.shaft_id == shaft_id,
                                                        MeasurementSet.lab_id == lab_id)
                           .order_by(MeasurementSet.id)).all()
    return [MeasurementSummary(id=m.id, shaft_id=m.shaft_id, external_id=m.external_id,
                               measured_at=m.measured_at, source=m.source, point_count=m.point_count,
                               created_at=m.created_at) for m in rows]


def measurement_out(m: MeasurementSet) -> MeasurementOut:
    return MeasurementOut(
        id=m.id, shaft_id=m.shaft_id, external_id=m.external_id, measured_at=m.measured_at, source=m.source,
        points=[{"position_mm": p, "ei_nm2": e} for p, e in zip(m.position_mm, m.ei_nm2, strict=True)],
        point_count=m.point_count, measured_frequencies=m.measured_frequencies, created_at=m.created_at,
    )


def get_measurement(session: Session, lab_id: int, shaft_id: int, measurement_id: int) -> MeasurementSet:
    m = session.scalar(select(MeasurementSet).where(
        MeasurementSet.id == measurement_id, MeasurementSet.shaft_id == shaft_id, MeasurementSet.lab_id == lab_id))
    if m is None:
        raise NotFoundError("measurement set", measurement_id)
    return m


def latest_measurement(session: Session, lab_id: int, shaft_id: int) -> MeasurementSet | None:
    return session.scalar(select(MeasurementSet).where(MeasurementSet.shaft_id == shaft_id,
                                                       MeasurementSet.lab_id == lab_id)
                          .order_by(MeasurementSet.id.desc()).limit(1))


# --- writing ---------------------------------------------------------------------------------


def _set_tags(session: Session, shaft: Shaft, tags: list[str]) -> None:
    shaft.tag_rows = [ShaftTag(tag=t, lab_id=shaft.lab_id) for t in sorted(set(tags))]


def _content_hash(position_mm: list[float], ei_nm2: list[float], frequencies: list[dict] | None) -> str:
    doc = {"position_mm": position_mm, "ei_nm2": ei_nm2, "measured_frequencies": frequencies}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def add_measurement(session: Session, lab_id: int, shaft: Shaft, data: MeasurementIn, *,
                    parsed: ParsedCsv | None = None,
                    points_loc: tuple = ("body", "points")) -> tuple[MeasurementSet, bool]:
    """Store a new immutable measurement set on ``shaft``.

    Parameters
    ----------
    data : MeasurementIn
        The points (mm from the tip, N m^2) and their provenance.
    parsed : ParsedCsv or None
        The CSV the points came from, so errors name its row and column.
    points_loc : tuple
        Where the points are in a JSON request, for error locations.

    Returns
    -------
    (MeasurementSet, created)
        ``created`` is False when ``data.external_id`` was already stored on this shaft with
        the same points: the retry gets the original set, never a duplicate.

    Raises
    ------
    InputError
        Points without physical meaning for this shaft (from the physics validation).
    ConflictError
        ``external_id`` already used on this shaft for different points.
    """
    position_mm = [p.position_mm for p in data.points]
    ei_nm2 = [p.ei_nm2 for p in data.points]
    _check_points(shaft, position_mm, ei_nm2, points_loc=points_loc, parsed=parsed)
    if parsed is not None and parsed.mass_column is not None:
        _check_file_mass(shaft, parsed)
    freqs = [f.model_dump() for f in data.measured_frequencies] if data.measured_frequencies else None
    digest = _content_hash(position_mm, ei_nm2, freqs)
    if data.external_id is not None:
        existing = _by_external_id(session, shaft.id, data.external_id)
        if existing is not None:
            return _replay_external(existing, digest), False
    values = {"lab_id": lab_id, "shaft_id": shaft.id, "external_id": data.external_id,
              "measured_at": data.measured_at, "source": data.source or "", "position_mm": position_mm,
              "ei_nm2": ei_nm2, "point_count": len(position_mm), "measured_frequencies": freqs,
              "content_hash": digest, "created_at": datetime.now(UTC)}
    if data.external_id is None:
        m = MeasurementSet(**values)
        session.add(m)
        session.flush()
        return m, True
    # The unique (shaft_id, external_id) constraint, not the lookup above, is what stops a
    # concurrent retry from storing a duplicate.
    new_id = insert_unless_exists(session, MeasurementSet, values, ("shaft_id", "external_id"))
    if new_id is None:
        return _replay_external(_by_external_id(session, shaft.id, data.external_id), digest), False
    return session.get(MeasurementSet, new_id), True


def _by_external_id(session: Session, shaft_id: int, external_id: str) -> MeasurementSet | None:
    return session.scalar(select(MeasurementSet).where(MeasurementSet.shaft_id == shaft_id,
                                                       MeasurementSet.external_id == external_id))


def _replay_external(existing: MeasurementSet, digest: str) -> MeasurementSet:
    if existing.content_hash != digest:
        raise ConflictError(("body", "external_id"),
                            f"external_id {existing.external_id!r} is already measurement set {existing.id} "
                            "of this shaft, with different points; measurement sets are immutable")
    return existing


def _new_shaft(session: Session, lab_id: int, data: ShaftFields, loc: tuple = ("body",),
               parsed: ParsedCsv | None = None) -> Shaft:
    check_shaft_mass_table(data, loc, parsed)
    values = data.model_dump(exclude={"tags", "measurement", "measurements", "predictions"})
    shaft = Shaft(lab_id=lab_id, **values)
    session.add(shaft)
    _set_tags(session, shaft, data.tags)
    session.flush()
    return shaft


def create_shaft(session: Session, lab_id: int, data: ShaftFields, measurement: MeasurementIn | None = None, *,
                 parsed: ParsedCsv | None = None, loc: tuple = ("body",)) -> ShaftOut:
    """A new shaft, with its first measurement set when given; returns its API view.

    A bad measurement raises after the shaft was flushed; the caller's rollback (one
    transaction per request) removes both.
    """
    shaft = _new_shaft(session, lab_id, data, parsed=parsed)
    stats = None
    if measurement is not None:
        m, _created = add_measurement(session, lab_id, shaft, measurement, parsed=parsed,
                                      points_loc=(*loc, "measurement", "points"))
        stats = (1, m.id)
    # A new shaft's statistics are known: no query for them.
    return _out(shaft, stats)


# Profile errors that name a shaft field (else the points no longer fit the length).
_SHAFT_PROFILE_ERRORS = frozenset(PROFILE_API_FIELDS) | frozenset(MASS_TABLE_API_FIELDS)
# The shaft fields an EI profile is built from: a change re-checks every measurement set and
# makes the stored analyses stale.
PROFILE_FIELDS = frozenset({"length_in", "mass_g", "balance_point_in", "mass_profile"})


def update_shaft(session: Session, lab_id: int, shaft_id: int, data: ShaftUpdate) -> Shaft:
    """Change the given fields.  A new length, mass, balance point or mass table must still fit every
    stored measurement set (they are immutable, so the shaft must stay consistent with them)."""
    shaft = get_shaft(session, lab_id, shaft_id)
    changes = data.model_dump(exclude_unset=True)
    tags = changes.pop("tags", None)
    for name, value in changes.items():
        setattr(shaft, name, value)
    if shaft.balance_point_in is not None and shaft.balance_point_in >= shaft.length_in:
        raise InputError(("body", "balance_point_in"),
                         f"balance point {shaft.balance_point_in:g} in must be < length_in {shaft.length_in:g} in")
    if PROFILE_FIELDS & changes.keys():
        check_shaft_mass_table(shaft)
        for m in session.scalars(select(MeasurementSet).where(MeasurementSet.shaft_id == shaft.id)):
            try:
                profile_of(shaft, m)
            except ProfileError as err:
                located = profile_input_error(err).loc if err.field in _SHAFT_PROFILE_ERRORS else ("body", "length_in")
                raise InputError(located, f"does not fit measurement set {m.id}: {err}") from None
    if tags is not None:
        _set_tags(session, shaft, tags)
    shaft.updated_at = datetime.now(UTC)
    session.flush()
    return shaft


def delete_shaft(session: Session, lab_id: int, shaft_id: int) -> None:
    """Delete the shaft with its tags, measurement sets and analyses."""
    shaft = get_shaft(session, lab_id, shaft_id)
    # Measurement sets and analyses go by ON DELETE CASCADE (SQLite enforces it: foreign_keys=ON).
    session.delete(shaft)
    session.flush()


def bulk_import(session: Session, lab_id: int, body: BulkImport, *, max_shafts: int) -> list[Shaft]:
    """Create every shaft of ``body`` (with its measurement history) or none (the rack's
    re-analysis job is queued by :func:`app.flows.import_rack`).

    Raises
    ------
    InputError
        Located at ``("body", "shafts", index, ...)`` for the first bad item.
    """
    if len(body.shafts) > max_shafts:
        raise InputError(("body", "shafts"), f"{len(body.shafts)} shafts; at most {max_shafts} per request "
                         "(max_bulk_shafts)")
    shafts = []
    for i, item in enumerate(body.shafts):
        shaft = _new_shaft(session, lab_id, item, ("body", "shafts", i))
        for j, m in enumerate(item.measurements):
            try:
                add_measurement(session, lab_id, shaft, m,
                                points_loc=("body", "shafts", i, "measurements", j, "points"))
            except ConflictError as err:
                raise InputError(("body", "shafts", i, "measurements", j, "external_id"), err.msg) from None
        shafts.append(shaft)
    return shafts


# --- export ----------------------------------------------------------------------------------


def _as_import(shaft: Shaft, measurements: list[MeasurementSet]) -> ShaftImport:
    return ShaftImport(
        name=shaft.name, manufacturer=shaft.manufacturer, model=shaft.model, flex=shaft.flex,
        length_in=shaft.length_in, mass_g=shaft.mass_g, balance_point_in=shaft.balance_point_in,
        tip_diameter_in=shaft.tip_diameter_in, butt_diameter_in=shaft.butt_diameter_in,
        torque_deg=shaft.torque_deg, mass_profile=shaft.mass_profile, notes=shaft.notes, tags=shaft.tags,
        measurements=[MeasurementIn(
            points=[{"position_mm": p, "ei_nm2": e} for p, e in zip(m.position_mm, m.ei_nm2, strict=True)],
            external_id=m.external_id, measured_at=m.measured_at, source=m.source or None,
            measured_frequencies=m.measured_frequencies) for m in measurements],
    )


def export_json(session: Session, lab_id: int, shaft_id: int | None = None) -> LibraryExport:
    """The lab's library (or one shaft) with full measurement history, in the bulk-import format."""
    stmt = select(Shaft).where(Shaft.lab_id == lab_id).order_by(Shaft.id)
    if shaft_id is not None:
        get_shaft(session, lab_id, shaft_id)
        stmt = stmt.where(Shaft.id == shaft_id)
    shafts = session.scalars(stmt).all()
    by_shaft: dict[int, list[MeasurementSet]] = {s.id: [] for s in shafts}
    if shafts:
        for m in session.scalars(select(MeasurementSet).where(MeasurementSet.lab_id == lab_id,
                                                              MeasurementSet.shaft_id.in_(by_shaft))
                                 .order_by(MeasurementSet.id)):
            by_shaft[m.shaft_id].append(m)
    return LibraryExport(format=EXPORT_FORMAT, exported_at=datetime.now(UTC),
                         shafts=[_as_import(s, by_shaft[s.id]) for s in shafts])


LIBRARY_CSV_COLUMNS = ("id", "name", "manufacturer", "model", "flex", "length_in", "mass_g", "balance_point_in",
                       "tip_diameter_in", "butt_diameter_in", "torque_deg", "tags", "notes",
                       "measurement_count", "latest_measurement_id", "created_at", "updated_at")


def export_library_csv(session: Session, lab_id: int) -> str:
    """One row per shaft of the lab: metadata (fitters' units), tags joined by ``|``."""
    shafts = session.scalars(select(Shaft).where(Shaft.lab_id == lab_id).order_by(Shaft.id)).all()
    stats = _measurement_stats(session, [s.id for s in shafts])
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(LIBRARY_CSV_COLUMNS)
    for s in shafts:
        row = _out(s, stats.get(s.id)).model_dump()
        row["tags"] = "|".join(row["tags"])
        writer.writerow(["" if row[c] is None else csv_safe_cell(row[c]) for c in LIBRARY_CSV_COLUMNS])
    return out.getvalue()


# --- idempotency -----------------------------------------------------------------------------


def request_fingerprint(method: str, path: str, payload: Any) -> str:
    """sha256 of a request's method, path and canonical JSON payload (bytes are hashed first)."""
    def default(obj: Any) -> Any:
        if isinstance(obj, bytes):
            return hashlib.sha256(obj).hexdigest()
        if isinstance(obj, datetime):
            return obj.isoformat()
        raise TypeError(type(obj).__name__)

    doc = json.dumps([method.upper(), path, payload], sort_keys=True, default=default)
    return hashlib.sha256(doc.encode()).hexdigest()


IDEMPOTENCY_KEY_TTL = timedelta(hours=24)


def claim_idempotency_key(session: Session, lab_id: int, key: str,
                          fingerprint: str) -> IdempotencyKey | tuple[int, Any]:
    """Claim ``key`` for this request, or return the stored ``(status, body)`` of its first use.

    A key is remembered for :data:`IDEMPOTENCY_KEY_TTL` (24 h); after that it counts as new.

    Returns
    -------
    IdempotencyKey or (int, object)
        A new row to complete with :func:`complete_idempotency_key` before commit; or the
        original response when the key was used before with the same request.

    Raises
    ------
    InputError
        The key was used before with a different request (loc ``("header", "Idempotency-Key")``).
    """
    if not 1 <= len(key) <= 255:
        raise InputError(("header", "Idempotency-Key"), "must be 1 to 255 characters")
    stored = _stored_key(session, lab_id, key)
    if stored is not None and as_utc(stored.created_at) < datetime.now(UTC) - IDEMPOTENCY_KEY_TTL:
        # Retries come within minutes; a day-old key is a new request, and the table stays bounded.
        session.execute(delete(IdempotencyKey).where(IdempotencyKey.id == stored.id))
        stored = None
    if stored is None:
        # A concurrent first use holds this unique key until it commits; then we read it back.
        new_id = insert_unless_exists(
            session, IdempotencyKey,
            {"lab_id": lab_id, "key": key, "request_hash": fingerprint, "created_at": datetime.now(UTC)},
            ("lab_id", "key"))
        if new_id is not None:
            return session.get(IdempotencyKey, new_id)
        stored = _stored_key(session, lab_id, key)
    if stored.request_hash != fingerprint:
        raise InputError(("header", "Idempotency-Key"),
                         "this key was already used for a different request; use a new key")
    return stored.status_code, stored.response_body


def _stored_key(session: Session, lab_id: int, key: str) -> IdempotencyKey | None:
    return session.scalar(select(IdempotencyKey).where(IdempotencyKey.lab_id == lab_id,
                                                       IdempotencyKey.key == key))


def complete_idempotency_key(session: Session, row: IdempotencyKey, status_code: int, body: Any) -> None:
    """Record the response of the request that claimed ``row`` (same transaction as its work)."""
    row.status_code = status_code
    row.response_body = body
    session.flush()
