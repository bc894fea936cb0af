"""Fitting tools: frequency machines and their calibrations.

Revision ID: 0005_fitting
Revises: 0004_audit
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0005_fitting"
down_revision = "0004_audit"
branch_labels = None
depends_on = None

TS = sa.DateTime(timezone=True)


def _lab_fk(table: str) -> sa.ForeignKeyConstraint:
    return sa.ForeignKeyConstraint(["lab_id"], ["labs.id"], name=f"fk_{table}_lab_id_labs", ondelete="CASCADE")


def upgrade() -> None:
    op.create_table(
        "frequency_machines",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("description", sa.Text(), nullable=False),
        sa.Column("clamp_from_butt_mm", sa.Float(), nullable=False),
        sa.Column("tip_mass_g", sa.Float(), nullable=False),
        sa.Column("machine_model", sa.JSON(), nullable=False),
        sa.Column("calibrated_at", TS, nullable=True),
        sa.Column("created_at", TS, nullable=False),
        sa.Column("updated_at", TS, nullable=False),
        _lab_fk("frequency_machines"),
        sa.PrimaryKeyConstraint("id", name="pk_frequency_machines"),
    )
    op.create_index("ix_frequency_machines_lab_id_name", "frequency_machines", ["lab_id", "name"])
    op.create_table(
        "machine_calibrations",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("machine_id", sa.Integer(), nullable=False),
        sa.Column("clamp_model", sa.String(length=32), nullable=False),
        sa.Column("sigma_cpm", sa.Float(), nullable=False),
        sa.Column("readings", sa.JSON(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_at", TS, nullable=False),
        _lab_fk("machine_calibrations"),
        sa.ForeignKeyConstraint(["machine_id"], ["frequency_machines.id"],
                                name="fk_machine_calibrations_machine_id_frequency_machines", ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name="pk_machine_calibrations"),
    )
    op.create_index("ix_machine_calibrations_machine_id_id", "machine_calibrations", ["machine_id", "id"])
    op.create_index("ix_machine_calibrations_lab_id", "machine_calibrations", ["lab_id"])


def downgrade() -> None:
    op.drop_index("ix_machine_calibrations_lab_id", table_name="machine_calibrations")
    op.drop_index("ix_machine_calibrations_machine_id_id", table_name="machine_calibrations")
    op.drop_table("machine_calibrations")
    op.drop_index("ix_frequency_machines_lab_id_name", table_name="frequency_machines")
    op.drop_table("frequency_machines")
