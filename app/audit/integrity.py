"""Database integrity check: orphans, cross-lab references and self-inconsistent rows.

Generic over ``Base.metadata``, so tables added by any domain are checked without editing this
module:

* every non-null foreign key points at an existing row (SQLite enforces foreign keys only on
  connections that enabled them, and a migration or raw SQL can bypass them);
* a row with a ``lab_id`` that references another row with a ``lab_id`` belongs to the same lab
  (a measurement set in lab A of a shaft in lab B would be a cross-lab leak at rest);

plus the library's own invariants where its tables exist: a measurement set's ``point_count``
equals the lengths of its ``position_mm`` and ``ei_nm2`` arrays, whose values are finite, with
positions strictly increasing, and a job's progress never exceeds its total.

Used by the hostile-input tests (schemathesis, fuzzing) and the load benchmark after they run.
"""

from __future__ import annotations

import math

from sqlalchemy import Table, and_, func, select
from sqlalchemy.orm import Session

from app.core.db import Base
from app.core.models_registry import import_all_models


def _foreign_key_problems(session: Session, table: Table) -> list[str]:
    problems = []
    for fk in table.foreign_keys:
        child, parent = fk.parent, fk.column
        target = parent.table.alias()
        target_col = target.c[parent.name]
        orphans = session.scalar(
            select(func.count()).select_from(table.outerjoin(target, child == target_col))
            .where(child.is_not(None), target_col.is_(None)))
        if orphans:
            problems.append(f"{table.name}.{child.name}: {orphans} row(s) point at a missing "
                            f"{parent.table.name}.{parent.name}")
        if "lab_id" in table.c and "lab_id" in parent.table.c and parent.table.name != "labs":
            mismatched = session.scalar(
                select(func.count()).select_from(table.join(target, child == target_col))
                .where(table.c.lab_id != target.c.lab_id))
            if mismatched:
                problems.append(f"{table.name}.{child.name}: {mismatched} row(s) reference a "
                                f"{parent.table.name} row of another lab")
    return problems


def _measurement_problems(session: Session, table: Table) -> list[str]:
    problems = []
    for row in session.execute(select(table.c.id, table.c.point_count, table.c.position_mm, table.c.ei_nm2)):
        positions, ei = list(row.position_mm or []), list(row.ei_nm2 or [])
        if not (row.point_count == len(positions) == len(ei)):
            problems.append(f"measurement_sets {row.id}: point_count {row.point_count} but "
                            f"{len(positions)} positions and {len(ei)} EI values")
            continue
        values = positions + ei
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values):
            problems.append(f"measurement_sets {row.id}: non-finite or non-numeric values")
        elif any(b <= a for a, b in zip(positions, positions[1:], strict=False)):
            problems.append(f"measurement_sets {row.id}: positions not strictly increasing")
    return problems


def integrity_problems(session: Session) -> list[str]:
    """Every integrity problem found in the database, one line each; empty when all is well."""
    import_all_models()
    problems: list[str] = []
    bind = session.get_bind()
    existing = set(bind.dialect.get_table_names(session.connection()))
    for table in Base.metadata.sorted_tables:
        if table.name not in existing:
            continue
        problems += _foreign_key_problems(session, table)
        if table.name == "measurement_sets" and {"point_count", "position_mm", "ei_nm2"} <= set(table.c.keys()):
            problems += _measurement_problems(session, table)
        if table.name == "jobs" and {"progress_done", "progress_total"} <= set(table.c.keys()):
            over = session.scalar(select(func.count()).select_from(table).where(
                and_(table.c.progress_total > 0, table.c.progress_done > table.c.progress_total)))
            if over:
                problems.append(f"jobs: {over} job(s) with progress_done > progress_total")
    return problems
