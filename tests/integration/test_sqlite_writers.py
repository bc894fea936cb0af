"""SQLite write transactions of one process take turns on a lock (app.core.db._queue_sqlite_writers):
taken at the first write, given back on every way a transaction ends, never leaked (issue 3)."""

from __future__ import annotations

import threading

import pytest
from sqlalchemy import insert, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.core import db
from app.labs.models import Lab

# The shared app_env fixture on the SQLite session database only.
pytestmark = pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)


@pytest.fixture()
def engine(app_env):
    return db.get_engine()


def _lab(name: str) -> dict:
    return {"name": name, "created_at": db.utcnow()}


def test_a_read_does_not_take_the_lock_a_write_does_until_commit(engine):
    lock = db.sqlite_write_lock(engine)
    assert lock is not None and db.sqlite_write_lock(db.read_engine()) is None
    with Session(engine) as s:
        s.execute(select(Lab.id)).all()
        assert not lock.locked()
        s.execute(insert(Lab).values(**_lab("writers-commit")))
        assert lock.locked()
        s.commit()
        assert not lock.locked()


def test_the_lock_is_given_back_at_commit_not_only_when_the_connection_returns(engine):
    lock = db.sqlite_write_lock(engine)
    with engine.connect() as conn:
        conn.execute(insert(Lab).values(**_lab("writers-connection-1")))
        assert lock.locked()
        conn.commit()
        assert not lock.locked()  # still checked out
        conn.execute(insert(Lab).values(**_lab("writers-connection-2")))
        assert lock.locked()
        conn.rollback()
        assert not lock.locked()


@pytest.mark.parametrize("ending", ["rollback", "close", "integrity_error"])
def test_every_other_ending_gives_the_lock_back(engine, ending):
    lock = db.sqlite_write_lock(engine)
    name = f"writers-{ending}"
    s = Session(engine)
    s.execute(insert(Lab).values(**_lab(name)))
    assert lock.locked()
    if ending == "rollback":
        s.rollback()
    elif ending == "close":
        s.close()
    else:
        with pytest.raises(IntegrityError):
            s.execute(insert(Lab).values(**_lab(name)))  # the name is unique
        assert lock.locked()
        s.rollback()
    assert not lock.locked()
    s.close()
    with db.session_scope() as s2:  # and the next writer is not kept waiting
        s2.execute(insert(Lab).values(**_lab(f"{name}-next")))


def test_a_second_writer_waits_for_the_first_commit(engine):
    lock = db.sqlite_write_lock(engine)
    order: list[str] = []
    holding = threading.Event()

    def second() -> None:
        holding.wait()
        with db.session_scope() as s:
            s.execute(insert(Lab).values(**_lab("writers-second")))
            order.append("second wrote")

    t = threading.Thread(target=second)
    t.start()
    with Session(engine) as s:
        s.execute(insert(Lab).values(**_lab("writers-first")))
        holding.set()
        t.join(timeout=0.3)
        assert t.is_alive(), "the second writer went ahead while the first held the lock"
        order.append("first committing")
        s.commit()
    t.join(timeout=10)
    assert order == ["first committing", "second wrote"] and not lock.locked()
