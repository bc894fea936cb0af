"""Errors of the shaft library that name where the bad input is and why.

The routes turn an :class:`InputError` into a 422 whose ``detail`` follows FastAPI's
validation format, plus ``row`` and ``column`` for CSV files (docs/architecture.md,
"Service contract"): ``{"loc": ["body", "file"], "row": 3, "column": "ei_nm2", "msg": "..."}``.
"""

from __future__ import annotations

from typing import Any


class InputError(ValueError):
    """Bad input, with its location.

    Parameters
    ----------
    loc : tuple
        FastAPI-style location, e.g. ``("body", "file")`` or
        ``("body", "measurement", "points", 2, "ei_nm2")``.
    msg : str
        What is wrong, in words.
    row : int or None
        1-based CSV data row (the header is row 0), for file input.
    column : str or None
        CSV column name as written in the file's header, for file input.
    """

    def __init__(self, loc: tuple, msg: str, *, row: int | None = None, column: str | None = None):
        self.loc = tuple(loc)
        self.msg = msg
        self.row = row
        self.column = column
        super().__init__(msg)

    def to_detail(self) -> dict[str, Any]:
        detail: dict[str, Any] = {"loc": list(self.loc), "msg": self.msg, "type": "value_error"}
        if self.row is not None:
            detail["row"] = self.row
        if self.column is not None:
            detail["column"] = self.column
        return detail


class NotFoundError(LookupError):
    """A resource that does not exist in the caller's lab (another lab's resource included)."""

    def __init__(self, what: str, ident: Any):
        self.what = what
        self.ident = ident
        super().__init__(f"{what} {ident} not found")


class ConflictError(ValueError):
    """A request that contradicts stored state, e.g. an ``external_id`` reused with other points."""

    def __init__(self, loc: tuple, msg: str):
        self.loc = tuple(loc)
        self.msg = msg
        super().__init__(msg)

    def to_detail(self) -> dict[str, Any]:
        return {"loc": list(self.loc), "msg": self.msg, "type": "conflict"}
