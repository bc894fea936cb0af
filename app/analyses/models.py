"""Stored lab-test results: one row per (measurement set, lab-suite configuration)."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import JSON, ForeignKey, Index, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from app.core.db import Base, utcnow


class Analysis(Base):
    __tablename__ = "analyses"
    __table_args__ = (
        UniqueConstraint("measurement_set_id", "config_hash"),
        Index("ix_analyses_lab_id", "lab_id"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    lab_id: Mapped[int] = mapped_column(ForeignKey("labs.id", ondelete="CASCADE"))
    measurement_set_id: Mapped[int] = mapped_column(ForeignKey("measurement_sets.id", ondelete="CASCADE"))
    # sha256 of the canonical JSON of the LabSuiteConfig, so equal configs share one row.
    config_hash: Mapped[str] = mapped_column(String(64))
    config: Mapped[dict] = mapped_column(JSON)
    # LabSuiteResult.to_dict(), JSON-safe by the physics contract.
    result: Mapped[dict] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
