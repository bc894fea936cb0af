"""Shaft library: shafts, shaft tags, measurement sets, analyses and idempotency keys.

Revision ID: 0002_library
Revises: 0001_identity
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002_library"
down_revision = "0001_identity"
branch_labels = None
depends_on = None

TS = sa.DateTime(timezone=True)


def _lab_fk(table: str) -> sa.ForeignKeyConstraint:
    return sa.ForeignKeyConstraint(["lab_id"], ["labs.id"], name=f"fk_{table}_lab_id_labs", ondelete="CASCADE")


def upgrade() -> None:
    op.create_table(
        "shafts",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(length=200), nullable=False),
        sa.Column("manufacturer", sa.String(length=120), nullable=False),
        sa.Column("model", sa.String(length=120), nullable=False),
        sa.Column("flex", sa.String(length=32), nullable=False),
        sa.Column("length_in", sa.Float(), nullable=False),
        sa.Column("mass_g", sa.Float(), nullable=False),
        sa.Column("balance_point_in", sa.Float(), nullable=True),
        sa.Column("tip_diameter_in", sa.Float(), nullable=True),
        sa.Column("butt_diameter_in", sa.Float(), nullable=True),
        sa.Column("torque_deg", sa.Float(), nullable=True),
        sa.Column("notes", sa.Text(), nullable=False),
        sa.Column("created_at", TS, nullable=False),
        sa.Column("updated_at", TS, nullable=False),
        _lab_fk("shafts"),
        sa.PrimaryKeyConstraint("id", name="pk_shafts"),
    )
    op.create_index("ix_shafts_lab_id_created_at", "shafts", ["lab_id", "created_at"])
    op.create_index("ix_shafts_lab_id_flex", "shafts", ["lab_id", "flex"])
    op.create_index("ix_shafts_lab_id_manufacturer", "shafts", ["lab_id", "manufacturer"])
    op.create_index("ix_shafts_lab_id_name", "shafts", ["lab_id", "name"])

    op.create_table(
        "shaft_tags",
        sa.Column("shaft_id", sa.Integer(), nullable=False),
        sa.Column("tag", sa.String(length=64), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        _lab_fk("shaft_tags"),
        sa.ForeignKeyConstraint(["shaft_id"], ["shafts.id"], name="fk_shaft_tags_shaft_id_shafts",
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("shaft_id", "tag", name="pk_shaft_tags"),
    )
    op.create_index("ix_shaft_tags_lab_id_tag", "shaft_tags", ["lab_id", "tag"])

    op.create_table(
        "measurement_sets",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("shaft_id", sa.Integer(), nullable=False),
        sa.Column("external_id", sa.String(length=120), nullable=True),
        sa.Column("measured_at", TS, nullable=True),
        sa.Column("source", sa.String(length=200), nullable=False),
        sa.Column("position_mm", sa.JSON(), nullable=False),
        sa.Column("ei_nm2", sa.JSON(), nullable=False),
        sa.Column("point_count", sa.Integer(), nullable=False),
        sa.Column("measured_frequencies", sa.JSON(), nullable=True),
        sa.Column("content_hash", sa.String(length=64), nullable=False),
        sa.Column("created_at", TS, nullable=False),
        _lab_fk("measurement_sets"),
        sa.ForeignKeyConstraint(["shaft_id"], ["shafts.id"], name="fk_measurement_sets_shaft_id_shafts",
                                ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name="pk_measurement_sets"),
        sa.UniqueConstraint("shaft_id", "external_id", name="uq_measurement_sets_shaft_id_external_id"),
    )
    op.create_index("ix_measurement_sets_lab_id", "measurement_sets", ["lab_id"])
    op.create_index("ix_measurement_sets_shaft_id_id", "measurement_sets", ["shaft_id", "id"])

    op.create_table(
        "analyses",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("measurement_set_id", sa.Integer(), nullable=False),
        sa.Column("config_hash", sa.String(length=64), nullable=False),
        sa.Column("config", sa.JSON(), nullable=False),
        sa.Column("result", sa.JSON(), nullable=False),
        sa.Column("created_at", TS, nullable=False),
        _lab_fk("analyses"),
        sa.ForeignKeyConstraint(["measurement_set_id"], ["measurement_sets.id"],
                                name="fk_analyses_measurement_set_id_measurement_sets", ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id", name="pk_analyses"),
        sa.UniqueConstraint("measurement_set_id", "config_hash", name="uq_analyses_measurement_set_id_config_hash"),
    )
    op.create_index("ix_analyses_lab_id", "analyses", ["lab_id"])

    op.create_table(
        "idempotency_keys",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("lab_id", sa.Integer(), nullable=False),
        sa.Column("key", sa.String(length=255), nullable=False),
        sa.Column("request_hash", sa.String(length=64), nullable=False),
        sa.Column("status_code", sa.Integer(), nullable=True),
        sa.Column("response_body", sa.JSON(), nullable=True),
        sa.Column("created_at", TS, nullable=False),
        _lab_fk("idempotency_keys"),
        sa.PrimaryKeyConstraint("id", name="pk_idempotency_keys"),
        sa.UniqueConstraint("lab_id", "key", name="uq_idempotency_keys_lab_id_key"),
    )


def downgrade() -> None:
    op.drop_table("idempotency_keys")
    op.drop_index("ix_analyses_lab_id", table_name="analyses")
    op.drop_table("analyses")
    op.drop_index("ix_measurement_sets_shaft_id_id", table_name="measurement_sets")
    op.drop_index("ix_measurement_sets_lab_id", table_name="measurement_sets")
    op.drop_table("measurement_sets")
    op.drop_index("ix_shaft_tags_lab_id_tag", table_name="shaft_tags")
    op.drop_table("shaft_tags")
    op.drop_index("ix_shafts_lab_id_name", table_name="shafts")
    op.drop_index("ix_shafts_lab_id_manufacturer", table_name="shafts")
    op.drop_index("ix_shafts_lab_id_flex", table_name="shafts")
    op.drop_index("ix_shafts_lab_id_created_at", table_name="shafts")
    op.drop_table("shafts")
