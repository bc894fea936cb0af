"""Migrations upgrade and downgrade cleanly on SQLite and PostgreSQL, and match the models (issue 3)."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import create_engine, inspect

from app.core.db import Base
from app.core.migrate import downgrade, upgrade
from app.core.models_registry import import_all_models

KINDS = ["sqlite", pytest.param("postgresql", marks=pytest.mark.pg)]
LIBRARY_TABLES = {"shafts", "shaft_tags", "measurement_sets", "analyses", "idempotency_keys"}


def drift(url: str) -> list:
    """Differences between the migrated database and ``Base.metadata`` (alembic autogenerate compare)."""
    import_all_models()
    engine = create_engine(url)
    try:
        with engine.connect() as conn:
            ctx = MigrationContext.configure(conn, opts={"compare_type": True, "render_as_batch": True})
            return compare_metadata(ctx, Base.metadata)
    finally:
        engine.dispose()


def _table_of(diff) -> str:
    """The table an autogenerate difference is about."""
    if isinstance(diff, list):  # column modifications: [("modify_type", schema, table, column, ...)]
        return diff[0][2]
    kind, obj = diff[0], diff[1]
    if kind in ("add_column", "remove_column"):
        return diff[2]
    if kind in ("add_table", "remove_table"):
        return obj.name
    return obj.table.name  # indexes, constraints, foreign keys


def library_drift(url: str) -> list:
    return [d for d in drift(url) if _table_of(d) in LIBRARY_TABLES]


def tables(url: str) -> set[str]:
    engine = create_engine(url)
    try:
        return set(inspect(engine).get_table_names())
    finally:
        engine.dispose()


@pytest.mark.parametrize("kind", KINDS)
def test_upgrade_downgrade_upgrade_and_library_matches_models(fresh_database, kind):
    with fresh_database(kind) as url:
        upgrade(url, "head")
        assert LIBRARY_TABLES <= tables(url)
        assert library_drift(url) == []
        downgrade(url, "base")
        assert tables(url) <= {"alembic_version"}
        upgrade(url, "head")
        assert library_drift(url) == []


@pytest.mark.parametrize("kind", KINDS)
def test_whole_schema_matches_models(fresh_database, kind):
    """Every domain's models against the whole migration chain: a model without its migration fails here."""
    with fresh_database(kind) as url:
        upgrade(url, "head")
        assert drift(url) == []


@pytest.mark.parametrize("kind", KINDS)
def test_library_revision_steps_alone(fresh_database, kind):
    with fresh_database(kind) as url:
        upgrade(url, "0002_library")
        assert LIBRARY_TABLES <= tables(url)
        downgrade(url, "0001_identity")
        assert not LIBRARY_TABLES & tables(url)
        assert {"labs", "api_keys"} <= tables(url)


def test_shaftlab_db_command(tmp_path, monkeypatch, capsys):
    from app.cli import main
    from app.core.db import reset_engine

    url = f"sqlite:///{tmp_path / 'cli.db'}"
    monkeypatch.setenv("DATABASE_URL", url)
    reset_engine()
    try:
        assert main(["db", "upgrade"]) == 0
        assert LIBRARY_TABLES <= tables(url)
        assert main(["db", "downgrade", "0001_identity"]) == 0
        assert not LIBRARY_TABLES & tables(url)
        assert main(["db", "upgrade", "0002_library"]) == 0
        assert LIBRARY_TABLES <= tables(url)
        assert main(["db", "downgrade", "no-such-revision"]) == 2
        assert "no-such-revision" in capsys.readouterr().err
    finally:
        reset_engine()
