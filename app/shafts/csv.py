"""EI-profile CSV files as measuring machines write them.

Tolerant of form, strict about meaning:

- separator ``,`` or ``;``, sniffed from the header line; with ``;`` a decimal comma
  (``30,5``) is read as ``30.5``, as European machines write it;
- an optional UTF-8 byte-order mark, CRLF or LF line ends, blank lines anywhere;
- case-insensitive header names with the unit in the name: a position column
  ``position_mm``, ``position_in`` or ``position_m`` (distance from the tip) and an EI
  column ``ei_nm2`` or ``ei_lbf_in2``;
- an optional mass-per-length column, the shaft's tabulated mass at the EI rows' positions (the
  ``mass_profile`` of the shaft an upload creates): ``mass_g_per_in``, ``mass_g_per_mm`` or
  ``mass_kg_per_m`` (:data:`MASS_COLUMNS`).  When the header has one, every data row needs a
  value there: a number >= 0 and at most ``MAX_MASS_G_PER_IN`` (50 g/in) once converted;
- other columns (a machine's load, deflection or temperature readings) are ignored and
  reported in :attr:`ParsedCsv.ignored_columns`; two columns for the same quantity
  (``position_mm`` and ``position_in``, ``mass_g_per_in`` and ``mass_kg_per_m``) are ambiguous and
  rejected.

Rejected with the 1-based data row (header = row 0) and the column as written in the
header: empty files, text that is not UTF-8, missing columns, rows with the wrong number
of cells, cells that are not plain decimal numbers (``NaN``, ``inf``, ``1_000``, empty),
and more than ``max_rows`` data rows.  Every bad row is reported at once, up to
``MAX_REPORTED_ROWS`` (:class:`~app.core.errors.InputErrors`).  The physical meaning
(:func:`check_points`, issue 13: EI within 1-1,000 N m^2, positions strictly increasing, on
the shaft and reaching past 70 mm, with a hint when the numbers look like another unit:
"looks like lbf in^2: use the `ei_lbf_in2` header") is checked with the shaft's length, and
:func:`app.physics.profile.profile_from_points` checks the rest; :func:`locate_profile_error`
turns its :class:`~app.physics.profile.ProfileError` into the CSV's row and column.  The mass
table is checked on store as a JSON-posted ``mass_profile`` is (it must integrate to the shaft's
mass within 1 %), its errors at the file's row and mass column
(:func:`app.shafts.service.check_shaft_mass_table`).
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from app.core.errors import InputError, InputErrors
from app.physics.plausibility import UNIT_WORDS, implausible_points
from app.physics.profile import ProfileError
from app.physics.units import MM_PER_IN, kg_per_m_to_g_per_in, lbf_in2_to_nm2, m_to_mm

FILE_LOC = ("body", "file")
# Most bad rows one 422 lists: enough to fix a rack file in one go, short enough to read.
MAX_REPORTED_ROWS = 20

# Header name -> factor or function giving the SI-at-the-API value (mm, N m^2).
POSITION_COLUMNS = {
    "position_mm": lambda v: v,
    "position_in": lambda v: v * MM_PER_IN,
    "position_m": m_to_mm,
}
EI_COLUMNS = {
    "ei_nm2": lambda v: v,
    "ei_lbf_in2": lbf_in2_to_nm2,
}
# Mass per length -> g/in, the unit of the API's ``mass_profile`` (``MassPoint.mass_g_per_in``), so a
# ``mass_g_per_in`` file is stored exactly as written.
MASS_COLUMNS = {
    "mass_g_per_in": lambda v: v,
    "mass_g_per_mm": lambda v: v * MM_PER_IN,
    "mass_kg_per_m": kg_per_m_to_g_per_in,
}
MASS_UNIT_WORDS = {"mass_g_per_in": "g/in", "mass_g_per_mm": "g/mm", "mass_kg_per_m": "kg/m"}
# ``MassPoint.mass_g_per_in``'s bound: 50 g/in is over ten times a steel shaft's 2.5-3.5 g/in.
MAX_MASS_G_PER_IN = 50.0

# Plain decimal numbers only: float() would also take "nan", "inf" and "1_000".
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_DECIMAL_COMMA = re.compile(r"[+-]?\d+,\d+(?:[eE][+-]?\d+)?")
_NON_FINITE = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}


@dataclass(frozen=True)
class ParsedCsv:
    """An EI-profile CSV, converted to the API's units.

    Attributes
    ----------
    position_mm : list of float
        Positions from the tip (mm), in file order.
    ei_nm2 : list of float
        Bending stiffness (N m^2), in file order.
    rows : list of int
        The 1-based data row each point came from (blank lines keep their number).
    position_column, ei_column : str
        The header names the values were read from (``"position_in"`` ...).
    ignored_columns : tuple of str
        Other header names, whose values were not read.
    separator : str
        ``","`` or ``";"``.
    mass_g_per_in : list of float or None
        Mass per length (g/in, the ``mass_profile`` unit) at each point's position, in file order;
        None when the file has no mass column.
    mass_column : str or None
        The header name the mass per length was read from (``"mass_kg_per_m"`` ...), or None.
    """

    position_mm: list[float]
    ei_nm2: list[float]
    rows: list[int]
    position_column: str
    ei_column: str
    ignored_columns: tuple[str, ...]
    separator: str
    mass_g_per_in: list[float] | None = None
    mass_column: str | None = None

    def column_for(self, field: str) -> str:
        """The header name of the file column that holds the API field ``field`` (also the physics'
        mass-table fields and the ``mass_profile`` entry's)."""
        mass = self.mass_column or field
        return {"position_mm": self.position_column, "ei_nm2": self.ei_column,
                "mass_position_mm": self.position_column, "position_in": self.position_column,
                "mass_per_length_kg_per_m": mass, "mass_g_per_in": mass}.get(field, field)

    @property
    def mass_profile(self) -> list[dict[str, float]] | None:
        """The mass column as a shaft's ``mass_profile`` (``[{"position_in", "mass_g_per_in"}]``, one
        station per point), or None without one."""
        if self.mass_g_per_in is None:
            return None
        return [{"position_in": p / MM_PER_IN, "mass_g_per_in": m}
                for p, m in zip(self.position_mm, self.mass_g_per_in, strict=True)]

    @property
    def position_unit(self) -> str:
        return self.position_column.removeprefix("position_")

    @property
    def ei_unit(self) -> str:
        return self.ei_column.removeprefix("ei_")


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n")
        raise InputError(FILE_LOC, f"not UTF-8 text (byte {exc.start})", row=line) from None


def _checked_rows(reader: Any) -> Iterator[list[str]]:
    """``reader``'s rows; a ``csv.Error`` (a cell longer than ``csv.field_size_limit()``, 131,072
    characters, or a NUL) is the file's fault: an :class:`InputError` at its row (issue 15)."""
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise InputError(FILE_LOC, f"unreadable CSV row: {exc} (a cell holds at most "
                                       f"{csv.field_size_limit()} characters)", row=max(0, reader.line_num - 1)) from None
        yield cells


def _sniff_separator(header: str) -> str:
    # The header holds only names, so whichever separator it contains is the one.
    if ";" in header and "," not in header:
        return ";"
    if "," in header:
        return ","
    raise InputError(
        FILE_LOC,
        "header must name a position and an EI column separated by ',' or ';', "
        f"e.g. 'position_mm,ei_nm2'; got {header.strip()[:80]!r}",
        row=0,
    )


def _pick_column(header: list[str], accepted: dict, quantity: str, *, optional: bool = False) -> int | None:
    found = [i for i, name in enumerate(header) if name in accepted]
    if not found and optional:
        return None
    if not found:
        names = ", ".join(accepted)
        raise InputError(FILE_LOC, f"missing the {quantity} column: the header needs one of {names}",
                         row=0, column=next(iter(accepted)))
    if len(found) > 1:
        both = " and ".join(header[i] for i in found)
        raise InputError(FILE_LOC, f"ambiguous {quantity}: the header has both {both}",
                         row=0, column=header[found[1]])
    return found[0]


def _number(cell: str, separator: str, row: int, column: str) -> float:
    text = cell.strip()
    if separator == ";" and _DECIMAL_COMMA.fullmatch(text):
        text = text.replace(",", ".")
    if _NUMBER.fullmatch(text):
        value = float(text)
        if math.isfinite(value):
            return value
        # "1e400" is written as a number but overflows to inf.
        raise InputError(FILE_LOC, f"{text[:40]!r} is not a finite number", row=row, column=column)
    if text.lower() in _NON_FINITE:
        raise InputError(FILE_LOC, f"{text!r} is not a finite number", row=row, column=column)
    if not text:
        raise InputError(FILE_LOC, "empty cell", row=row, column=column)
    raise InputError(FILE_LOC, f"not a number: {text[:40]!r}", row=row, column=column)


def parse_ei_csv(data: bytes, *, max_rows: int, length_mm: float | None = None) -> ParsedCsv:
    """Read an EI-profile CSV file.

    Parameters
    ----------
    data : bytes
        The file as uploaded.
    max_rows : int
        Most data rows accepted (``Settings.max_csv_rows``).
    length_mm : float, optional
        The stated shaft length (mm): when some cells are bad, the rows that were read are also
        checked for meaning (:func:`check_points`) so one answer lists every bad row.

    Returns
    -------
    ParsedCsv
        Points in mm from the tip and N m^2 (and the mass per length in g/in when the file has a
        mass column), not yet checked for physical meaning.

    Raises
    ------
    InputError
        With ``loc=("body", "file")``, the 1-based data row and the column name; an
        :class:`InputErrors` with every bad cell (up to ``MAX_REPORTED_ROWS``) when cells are bad.
    """
    text = _decode(data)
    lines = text.splitlines()
    header_index = next((i for i, line in enumerate(lines) if line.strip()), None)
    if header_index is None:
        raise InputError(FILE_LOC, "the file is empty", row=0)
    separator = _sniff_separator(lines[header_index])
    reader = _checked_rows(csv.reader(io.StringIO("\n".join(lines[header_index:])), delimiter=separator))
    header = [name.strip().lower() for name in next(reader)]
    duplicates = sorted({n for n in header if header.count(n) > 1 and n})
    if duplicates:
        raise InputError(FILE_LOC, f"column {duplicates[0]!r} appears twice in the header",
                         row=0, column=duplicates[0])
    pos_i = _pick_column(header, POSITION_COLUMNS, "position")
    ei_i = _pick_column(header, EI_COLUMNS, "EI")
    mass_i = _pick_column(header, MASS_COLUMNS, "mass per length", optional=True)
    to_mm = POSITION_COLUMNS[header[pos_i]]
    to_nm2 = EI_COLUMNS[header[ei_i]]
    read = [pos_i, ei_i] if mass_i is None else [pos_i, ei_i, mass_i]

    position_mm: list[float] = []
    ei_nm2: list[float] = []
    mass_g_per_in: list[float] = []
    rows: list[int] = []
    bad: list[InputError] = []
    more = 0
    n_rows = 0
    for row, cells in enumerate(reader, start=1):
        if not any(c.strip() for c in cells):
            continue
        n_rows += 1
        if n_rows > max_rows:
            raise InputError(FILE_LOC, f"more than {max_rows} data rows (the limit is max_csv_rows)", row=row)
        errors: list[InputError] = []
        if len(cells) != len(header):
            errors.append(InputError(FILE_LOC, f"{len(cells)} cells, but the header has {len(header)} columns: "
                                               f"expected {len(header)} cells", row=row))
        else:
            values = []
            for i, convert in ((pos_i, to_mm), (ei_i, to_nm2)):
                try:
                    values.append(float(convert(_number(cells[i], separator, row, header[i]))))
                except InputError as err:
                    errors.append(err)
            if mass_i is not None:
                try:
                    values.append(_mass_g_per_in(cells[mass_i], separator, row, header[mass_i]))
                except InputError as err:
                    errors.append(err)
            if not errors:
                position_mm.append(values[0])
                ei_nm2.append(values[1])
                if mass_i is not None:
                    mass_g_per_in.append(values[2])
                rows.append(row)
        # Every bad row at once (up to a cap), so a rack file is fixed in one attempt.
        for err in errors:
            if len(bad) < MAX_REPORTED_ROWS:
                bad.append(err)
            else:
                more += 1
    if bad:
        if rows:
            try:
                check_points(ParsedCsv(position_mm, ei_nm2, rows, header[pos_i], header[ei_i], (), separator),
                             length_mm)
            except InputErrors as meaning:
                bad = sorted(bad + meaning.errors, key=lambda e: (e.row or 0, e.column or ""))
                more += meaning.more + max(0, len(bad) - MAX_REPORTED_ROWS)
                bad = bad[:MAX_REPORTED_ROWS]
        raise InputErrors(bad, more)
    if not rows:
        raise InputError(FILE_LOC, "the file has a header but no data rows", row=1)
    ignored = tuple(n for i, n in enumerate(header) if i not in read)
    return ParsedCsv(position_mm, ei_nm2, rows, header[pos_i], header[ei_i], ignored, separator,
                     None if mass_i is None else mass_g_per_in, None if mass_i is None else header[mass_i])


def _mass_g_per_in(cell: str, separator: str, row: int, column: str) -> float:
    """A mass-per-length cell in g/in; a negative or out-of-range value is the cell's error, with
    the header that would make it plausible."""
    raw = _number(cell, separator, row, column)
    unit = MASS_UNIT_WORDS[column]
    if raw < 0.0:
        raise InputError(FILE_LOC, f"must be >= 0 {unit}, got {raw:g}", row=row, column=column)
    value = float(MASS_COLUMNS[column](raw))
    if value > MAX_MASS_G_PER_IN:
        after = "" if column == "mass_g_per_in" else f" ({value:.4g} g/in after converting {column})"
        # g/mm and kg/m are the same factor (25.4 g/in), so the only other reading is g/in.
        as_g_per_in = column != "mass_g_per_in" and raw <= MAX_MASS_G_PER_IN
        hint = "; looks like g/in: use the `mass_g_per_in` header" if as_g_per_in else ""
        raise InputError(FILE_LOC, f"{raw:g} {unit}{after} is more than {MAX_MASS_G_PER_IN:g} g/in, over ten "
                                   f"times a steel shaft's mass per length{hint}", row=row, column=column)
    return value


def locate_profile_error(parsed: ParsedCsv, err: ProfileError) -> InputError:
    """The CSV location of a physics validation error on ``parsed``'s points.

    A row-specific :class:`ProfileError` (its ``row`` is the 1-based point index) maps to
    the file's data row and column; a shaft-level one (length, mass, too few points)
    keeps its field name as the column.
    """
    row = parsed.rows[err.row - 1] if err.row is not None and 0 < err.row <= len(parsed.rows) else None
    column = parsed.column_for(err.field)
    if err.field in ("mass_position_mm", "mass_per_length_kg_per_m"):
        # The mass table's stations are the points (one per data row): its errors are the file's.
        return InputError(FILE_LOC, f"mass per length: {err.reason}", row=row, column=column)
    # The physics speaks mm and N m^2; say so when the file used other units.
    msg = err.reason if column == err.field else f"{err.reason} (after converting {column} to {err.field})"
    return InputError(FILE_LOC, msg, row=row, column=column)


def unit_hint(looks_like: str | None, column: str) -> str:
    """`` (looks like lbf in^2: use the `ei_lbf_in2` header)`` for a column whose numbers look like
    another unit, else ``""``."""
    if looks_like is None:
        return ""
    quantity = column.split("_", 1)[0]
    return f"; looks like {UNIT_WORDS[looks_like]}: use the `{quantity}_{looks_like}` header"


def check_points(parsed: ParsedCsv, length_mm: float | None) -> None:
    """Refuse a file whose numbers are not a plausible golf-shaft profile, every bad row at once.

    Raises
    ------
    InputErrors
        One error per bad row and column (up to ``MAX_REPORTED_ROWS``, then a count), each with
        the data row, the column as written, the reason and a unit hint where one fits.
    """
    found = implausible_points(parsed.position_mm, parsed.ei_nm2, length_mm=length_mm,
                               position_unit=parsed.position_unit, ei_unit=parsed.ei_unit,
                               cap=MAX_REPORTED_ROWS + 1)
    if not found:
        return
    errors = []
    for item in found[:MAX_REPORTED_ROWS]:
        column = parsed.column_for(item.field)
        msg = item.reason
        if column != item.field:
            msg += f" (after converting {column} to {item.field})"
        errors.append(InputError(FILE_LOC, msg + unit_hint(item.looks_like, column), row=parsed.rows[item.row - 1],
                                 column=column))
    more = 0
    if len(found) > MAX_REPORTED_ROWS:
        more = len(implausible_points(parsed.position_mm, parsed.ei_nm2, length_mm=length_mm,
                                      cap=10**9)) - MAX_REPORTED_ROWS
    raise InputErrors(errors, more)


def check_json_points(position_mm: list[float], ei_nm2: list[float], length_mm: float | None,
                      points_loc: tuple) -> None:
    """:func:`check_points` for points given as JSON: each error at ``(*points_loc, index, field)``."""
    found = implausible_points(position_mm, ei_nm2, length_mm=length_mm, cap=MAX_REPORTED_ROWS + 1)
    if found:
        errors = [InputError((*points_loc, f.row - 1, f.field), f.reason + unit_hint(f.looks_like, f.field))
                  for f in found[:MAX_REPORTED_ROWS]]
        raise InputErrors(errors, max(0, len(found) - MAX_REPORTED_ROWS))


def write_ei_csv(position_mm: list[float], ei_nm2: list[float], mass_g_per_in: list[float] | None = None) -> str:
    """An EI profile as a CSV that :func:`parse_ei_csv` reads back (``position_mm,ei_nm2``), with a
    ``mass_g_per_in`` column when ``mass_g_per_in`` (g/in, one value per point) is given."""
    columns = {"position_mm": position_mm, "ei_nm2": ei_nm2}
    if mass_g_per_in is not None:
        columns["mass_g_per_in"] = mass_g_per_in
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for row in zip(*columns.values(), strict=True):
        writer.writerow([repr(float(v)) for v in row])
    return out.getvalue()
