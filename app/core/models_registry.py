"""Import every domain's models so ``Base.metadata`` knows all tables (Alembic, tests)."""

from __future__ import annotations

import importlib

# Domain packages whose ``models`` module defines tables. A package listed here but not yet
# written is skipped, so domains can land one at a time.
MODEL_MODULES = (
    "app.labs.models",
    "app.audit.models",
    "app.shafts.models",
    "app.analyses.models",
    "app.jobs.models",
    "app.optimisation.models",
    "app.fitting.models",
)


def import_all_models() -> None:
    for name in MODEL_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not name.startswith(exc.name):
                raise
