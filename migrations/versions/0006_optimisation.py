"""Optimisation studies and evaluated designs (issue 6); the ``optuna`` schema on PostgreSQL.

Revision ID: 0006_optimisation
Revises: 0005_fitting
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0006_optimisation"
down_revision = "0005_fitting"
branch_labels = None
depends_on = None

TS = sa.DateTime(timezone=True)


def upgrade() -> None:
    if op.get_bind().dialect.name == "postgresql":
        # Optuna's own tables (and its own alembic_version) live apart from ours.
        op.execute("CREATE SCHEMA IF NOT EXISTS optuna")
    op.create_table(
        "optimisation_studies",
        sa.Column("id", sa.Integer, nullable=False),
        sa.Column("lab_id", sa.Integer, sa.ForeignKey("labs.id", ondelete="CASCADE",
                                                      name="fk_optimisation_studies_lab_id_labs"), nullable=False),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("optuna_study_name", sa.String(120), nullable=False),
        sa.Column("problem", sa.JSON, nullable=False),
        sa.Column("n_trials", sa.Integer, nullable=False),
        sa.Column("lanes", sa.Integer, nullable=False),
        sa.Column("job_ids", sa.JSON, nullable=False),
        sa.Column("baseline", sa.JSON, nullable=True),
        sa.Column("created_by_user_id", sa.Integer,
                  sa.ForeignKey("users.id", ondelete="SET NULL", name="fk_optimisation_studies_created_by_user_id_users"),
                  nullable=True),
        sa.Column("created_at", TS, nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_optimisation_studies"),
        sa.UniqueConstraint("optuna_study_name", name="uq_optimisation_studies_optuna_study_name"),
    )
    op.create_index("ix_optimisation_studies_lab_id_created_at", "optimisation_studies", ["lab_id", "created_at"])
    op.create_table(
        "optimisation_designs",
        sa.Column("id", sa.Integer, nullable=False),
        sa.Column("study_id", sa.Integer,
                  sa.ForeignKey("optimisation_studies.id", ondelete="CASCADE",
                                name="fk_optimisation_designs_study_id_optimisation_studies"), nullable=False),
        sa.Column("lab_id", sa.Integer, sa.ForeignKey("labs.id", ondelete="CASCADE",
                                                      name="fk_optimisation_designs_lab_id_labs"), nullable=False),
        sa.Column("job_id", sa.Integer, sa.ForeignKey("jobs.id", ondelete="SET NULL",
                                                      name="fk_optimisation_designs_job_id_jobs"), nullable=True),
        sa.Column("lane", sa.Integer, nullable=False),
        sa.Column("chunk_index", sa.Integer, nullable=False),
        sa.Column("trial_number", sa.Integer, nullable=False),
        sa.Column("variables", sa.JSON, nullable=False),
        sa.Column("design", sa.JSON, nullable=False),
        sa.Column("responses", sa.JSON, nullable=False),
        sa.Column("per_swing", sa.JSON, nullable=False),
        sa.Column("constraints", sa.JSON, nullable=False),
        sa.Column("objective_values", sa.JSON, nullable=False),
        sa.Column("objective_0", sa.Float, nullable=False),
        sa.Column("feasible", sa.Boolean, nullable=False),
        sa.Column("created_at", TS, nullable=False),
        sa.PrimaryKeyConstraint("id", name="pk_optimisation_designs"),
        sa.UniqueConstraint("study_id", "trial_number", name="uq_optimisation_designs_study_id_trial_number"),
    )
    op.create_index("ix_optimisation_designs_study_id_lane_chunk_index", "optimisation_designs",
                    ["study_id", "lane", "chunk_index"])


def downgrade() -> None:
    op.drop_index("ix_optimisation_designs_study_id_lane_chunk_index", table_name="optimisation_designs")
    op.drop_table("optimisation_designs")
    op.drop_index("ix_optimisation_studies_lab_id_created_at", table_name="optimisation_studies")
    op.drop_table("optimisation_studies")
    if op.get_bind().dialect.name == "postgresql":
        op.execute("DROP SCHEMA IF EXISTS optuna CASCADE")
