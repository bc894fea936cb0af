"""``shaftlab db upgrade|downgrade [REV]``: run the Alembic migrations against DATABASE_URL."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("db", help="migrate the database (alembic upgrade/downgrade)",
                                   description="Run the migrations in migrations/ against the configured "
                                               "database (DATABASE_URL, default the SQLite file in DATA_DIR).")
    actions = parser.add_subparsers(dest="db_action", metavar="ACTION", required=True)
    up = actions.add_parser("upgrade", help="upgrade to REV (default head)")
    up.add_argument("revision", nargs="?", default="head")
    down = actions.add_parser("downgrade", help="downgrade to REV (e.g. base, 0002_library, -1)")
    down.add_argument("revision")
    actions.add_parser("current", help="print the database's current revision")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from alembic import command
    from alembic.util import CommandError

    from app.commands._common import fail
    from app.core.migrate import alembic_config
    from app.core.settings import get_settings

    settings = get_settings()
    if settings.is_sqlite:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    cfg = alembic_config(settings.resolved_database_url)
    try:
        if args.db_action == "upgrade":
            command.upgrade(cfg, args.revision)
        elif args.db_action == "downgrade":
            command.downgrade(cfg, args.revision)
        else:
            command.current(cfg)
    except CommandError as exc:
        return fail(f"db {args.db_action}: {exc}")
    return 0
