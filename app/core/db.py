"""Engine, sessions and the declarative base.

One engine per process, created lazily from :class:`app.core.settings.Settings`.
SQLite gets WAL mode, a busy timeout and enforced foreign keys, so the embedded
default behaves like the PostgreSQL deployment where it matters (integrity,
concurrent reader + writer processes).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Annotated

from fastapi import Depends
from sqlalchemy import DateTime, MetaData, create_engine, event
from sqlalchemy.engine import Engine
from sqlalchemy.orm import DeclarativeBase, Session, sessionmaker

from app.core.settings import get_settings

# Stable constraint names, so Alembic migrations are identical on SQLite and PostgreSQL.
NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map = {datetime: DateTime(timezone=True)}


def utcnow() -> datetime:
    return datetime.now(UTC)


_engine: Engine | None = None
_sessionmaker: sessionmaker[Session] | None = None


# Connections per process.  Above the 40 threads of FastAPI's threadpool plus headroom: a request
# holds its connection until its session dependency is torn down, and that teardown itself needs
# a pool thread, so a pool smaller than the number of requests in flight can deadlock until the
# pool timeout (seen with 32 concurrent clients and the default 5 + 10).
POOL_SIZE = 10
POOL_MAX_OVERFLOW = 40
# An SQLite connection is a file handle, but opening one runs the PRAGMAs below (WAL among them):
# keep as many open as requests can be in flight (anyio's threadpool has 40 threads) instead of
# opening and closing overflow connections under load.
SQLITE_POOL_SIZE = 50
SQLITE_POOL_MAX_OVERFLOW = 10


def make_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30},
                               pool_size=SQLITE_POOL_SIZE, max_overflow=SQLITE_POOL_MAX_OVERFLOW)

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(dbapi_conn, _record):  # noqa: ANN001
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.close()

        return engine
    return create_engine(url, pool_pre_ping=True, pool_size=POOL_SIZE, max_overflow=POOL_MAX_OVERFLOW)


def get_engine() -> Engine:
    global _engine, _sessionmaker
    if _engine is None:
        settings = get_settings()
        if settings.is_sqlite:
            settings.data_dir.mkdir(parents=True, exist_ok=True)
        _engine = make_engine(settings.resolved_database_url)
        _sessionmaker = sessionmaker(bind=_engine, expire_on_commit=False)
    return _engine


def reset_engine() -> None:
    """Forget the cached engine (tests switch databases by changing settings)."""
    global _engine, _sessionmaker
    if _engine is not None:
        _engine.dispose()
    _engine = None
    _sessionmaker = None
    get_settings.cache_clear()


def session_factory() -> sessionmaker[Session]:
    get_engine()
    assert _sessionmaker is not None
    return _sessionmaker


@contextmanager
def session_scope() -> Iterator[Session]:
    """A session that commits on success and rolls back on any error (worker and CLI use)."""
    session = session_factory()()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def get_session() -> Iterator[Session]:
    """FastAPI dependency: one session, hence one transaction, per request.

    The route (or its service) calls ``session.commit()`` itself before it returns,
    so a client never sees a 2xx for a transaction that did not commit; anything
    left uncommitted is rolled back here.
    """
    session = session_factory()()
    try:
        yield session
    finally:
        # close() rolls back whatever is open, and unlike rollback() it also copes with a session
        # left mid-commit by an error (e.g. a pool timeout), which would otherwise raise here.
        session.close()


SessionDep = Annotated[Session, Depends(get_session)]
