"""Subcommands of ``shaftlab``; see :mod:`app.cli` for the module contract."""
