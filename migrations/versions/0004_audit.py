"""Audit trail.

Revision ID: 0004_audit
Revises: 0003_jobs
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004_audit"
down_revision = "0003_jobs"
branch_labels = None
depends_on = None

TS = sa.DateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "audit_events",
        sa.Column("id", sa.Integer, nullable=False),
        sa.Column("lab_id", sa.Integer, sa.ForeignKey("labs.id", ondelete="CASCADE",
                                                      name="fk_audit_events_lab_id_labs"), nullable=False),
        sa.Column("actor_user_id", sa.Integer, sa.ForeignKey("users.id", ondelete="SET NULL",
                                                             name="fk_audit_events_actor_user_id_users"),
                  nullable=True),
        sa.Column("actor_api_key_id", sa.Integer,
                  sa.ForeignKey("api_keys.id", ondelete="SET NULL", name="fk_audit_events_actor_api_key_id_api_keys"),
                  nullable=True),
        sa.Column("actor", sa.String(64), nullable=False),
        sa.Column("action", sa.String(64), nullable=False),
        sa.Column("resource_type", sa.String(64), nullable=False),
        sa.Column("resource_id", sa.String(64), nullable=True),
        sa.Column("details", sa.JSON, nullable=False),
        sa.Column("created_at", TS, nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_audit_events"),
    )
    op.create_index("ix_audit_events_lab_id_created_at", "audit_events", ["lab_id", "created_at"])


def downgrade() -> None:
    op.drop_index("ix_audit_events_lab_id_created_at", table_name="audit_events")
    op.drop_table("audit_events")
