"""Import every domain's models so ``Base.metadata`` knows all tables (Alembic, tests)."""

from __future__ import annotations

import importlib

# Domain modules that define tables; each must import, or migrations and metadata would silently
# miss its tables.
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
        importlib.import_module(name)
