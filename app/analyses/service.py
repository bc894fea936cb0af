"""Lab-test results of measurement sets, computed once per (measurement set, configuration).

:func:`analyse_measurement` is the one entry point: the analysis route calls it on demand,
and the job system calls it after an upload.  It is idempotent; the unique constraint on
``(measurement_set_id, config_hash)`` keeps one row even when two callers race.
"""

from __future__ import annotations

import hashlib
import json

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.analyses.models import Analysis
from app.core.db import utcnow
from app.physics.labtests import LabSuiteConfig, run_lab_suite
from app.shafts.errors import NotFoundError
from app.shafts.models import MeasurementSet, Shaft
from app.shafts.service import get_shaft, insert_unless_exists, latest_measurement, profile_of


def config_hash(config: LabSuiteConfig) -> str:
    """sha256 of the configuration's canonical JSON (``LabSuiteConfig.to_dict``, sorted keys)."""
    return hashlib.sha256(json.dumps(config.to_dict(), sort_keys=True).encode()).hexdigest()


def _stored(session: Session, measurement_id: int, digest: str) -> Analysis | None:
    return session.scalar(select(Analysis).where(Analysis.measurement_set_id == measurement_id,
                                                 Analysis.config_hash == digest))


def analyse_measurement(session: Session, measurement_id: int, config: LabSuiteConfig | None = None, *,
                        lab_id: int | None = None) -> Analysis:
    """The stored lab-suite result of a measurement set, computing and storing it if missing.

    Parameters
    ----------
    session : Session
        Not committed here: the caller's transaction (request or job) commits.
    measurement_id : int
        The measurement set; its shaft's length, mass and balance point complete the profile.
    config : LabSuiteConfig or None
        None: the thesis defaults.
    lab_id : int or None
        When given, a measurement set of another lab is reported as not found.

    Returns
    -------
    Analysis
        ``result`` is ``LabSuiteResult.to_dict()`` (physics issue 2 contract).

    Raises
    ------
    NotFoundError
        No such measurement set (in ``lab_id``).
    app.physics.profile.ProfileError
        The shaft cannot be analysed with this configuration (e.g. a test length longer than
        the shaft); ``.field`` names the configuration or shaft field.
    """
    config = config or LabSuiteConfig()
    measurement = session.get(MeasurementSet, measurement_id)
    if measurement is None or (lab_id is not None and measurement.lab_id != lab_id):
        raise NotFoundError("measurement set", measurement_id)
    digest = config_hash(config)
    existing = _stored(session, measurement_id, digest)
    if existing is not None:
        return existing
    shaft = session.get(Shaft, measurement.shaft_id)
    result = run_lab_suite(profile_of(shaft, measurement), config).to_dict()
    values = {"lab_id": measurement.lab_id, "measurement_set_id": measurement_id, "config_hash": digest,
              "config": config.to_dict(), "result": result, "created_at": utcnow()}
    new_id = insert_unless_exists(session, Analysis, values, ("measurement_set_id", "config_hash"))
    if new_id is None:
        # Another caller stored the same analysis meanwhile; theirs is as good as ours.
        return _stored(session, measurement_id, digest)
    return session.get(Analysis, new_id)


def latest_analysis(session: Session, lab_id: int, shaft_id: int,
                    config: LabSuiteConfig | None = None) -> tuple[MeasurementSet, Analysis]:
    """The analysis of the shaft's latest measurement set, computed if missing.

    Raises
    ------
    NotFoundError
        The shaft is not in the lab, or has no measurement set yet.
    """
    get_shaft(session, lab_id, shaft_id)
    measurement = latest_measurement(session, lab_id, shaft_id)
    if measurement is None:
        raise NotFoundError("measurement set of shaft", shaft_id)
    return measurement, analyse_measurement(session, measurement.id, config, lab_id=lab_id)
