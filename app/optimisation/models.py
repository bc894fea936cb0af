"""Optimisation studies and every design they evaluated (issue 6).

The Optuna study itself (trials, parameters, sampler state) lives in Optuna's own tables, in the
``optuna`` schema of the app's PostgreSQL database (or a sibling SQLite file when embedded; see
:mod:`app.optimisation.engine`). These two tables are ShaftLab's durable, queryable record: one
row per study and one row per finished trial, unique on ``(study_id, trial_number)``.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Boolean, Float, ForeignKey, Index, Integer, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, utcnow
from app.jobs import models as _jobs_models  # noqa: F401  (jobs: foreign-key target)


class OptimisationStudy(Base):
    """One optimisation problem and its run: ``lanes`` jobs of kind ``optimisation`` share it.

    ``problem`` is the validated request (:class:`app.optimisation.schemas.StudyIn`) as JSON;
    ``baseline`` the baseline design's evaluation, stored by the first chunk that runs.
    """

    __tablename__ = "optimisation_studies"
    __table_args__ = (Index("ix_optimisation_studies_lab_id_created_at", "lab_id", "created_at"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    lab_id: Mapped[int] = mapped_column(ForeignKey("labs.id", ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(String(200))
    optuna_study_name: Mapped[str] = mapped_column(String(120), unique=True)
    problem: Mapped[dict[str, Any]] = mapped_column(JSON)
    n_trials: Mapped[int] = mapped_column(Integer)
    lanes: Mapped[int] = mapped_column(Integer)
    job_ids: Mapped[list[int]] = mapped_column(JSON, default=list)
    baseline: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    created_by_user_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)


class OptimisationDesign(Base):
    """One finished trial: the variables, the built profile, the responses and the scores.

    ``objective_0`` repeats the first objective value as a column, for ordering.
    """

    __tablename__ = "optimisation_designs"
    __table_args__ = (
        UniqueConstraint("study_id", "trial_number"),
        Index("ix_optimisation_designs_study_id_lane_chunk_index", "study_id", "lane", "chunk_index"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("optimisation_studies.id", ondelete="CASCADE"))
    lab_id: Mapped[int] = mapped_column(ForeignKey("labs.id", ondelete="CASCADE"))
    job_id: Mapped[int | None] = mapped_column(ForeignKey("jobs.id", ondelete="SET NULL"))
    lane: Mapped[int] = mapped_column(Integer)
    chunk_index: Mapped[int] = mapped_column(Integer)
    trial_number: Mapped[int] = mapped_column(Integer)
    variables: Mapped[dict[str, float]] = mapped_column(JSON)
    design: Mapped[dict[str, Any]] = mapped_column(JSON)
    responses: Mapped[dict[str, Any]] = mapped_column(JSON)
    per_swing: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    constraints: Mapped[dict[str, float]] = mapped_column(JSON)
    objective_values: Mapped[list[float]] = mapped_column(JSON)
    objective_0: Mapped[float] = mapped_column(Float)
    feasible: Mapped[bool] = mapped_column(Boolean)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
