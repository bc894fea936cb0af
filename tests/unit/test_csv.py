"""EI-profile CSV parsing: tolerant of form, strict about meaning (issue 3)."""

from __future__ import annotations

import math

import pytest

from app.core.errors import InputError, InputErrors
from app.physics.profile import STANDARD_POSITIONS_MM, ProfileError
from app.physics.units import MM_PER_IN, NM2_PER_LBF_IN2
from app.shafts.csv import locate_profile_error, parse_ei_csv, write_ei_csv
from app.shafts.service import build_profile

GOOD_EI = [25.0 + 5.0 * i for i in range(18)]


def standard_csv(sep: str = ",", header: str = "position_mm{s}ei_nm2", eol: str = "\n") -> bytes:
    lines = [header.format(s=sep)] + [f"{p:g}{sep}{e:g}" for p, e in zip(STANDARD_POSITIONS_MM, GOOD_EI, strict=True)]
    return (eol.join(lines) + eol).encode()


def parse(data: bytes | str, max_rows: int = 100):
    return parse_ei_csv(data.encode() if isinstance(data, str) else data, max_rows=max_rows)


def error_of(data: bytes | str, max_rows: int = 100) -> InputError:
    with pytest.raises(InputError) as info:
        parse(data, max_rows)
    assert info.value.loc == ("body", "file")
    return info.value


# --- tolerant of form ---------------------------------------------------------------------------


def test_comma_file_reads_positions_and_ei():
    parsed = parse(standard_csv())
    assert parsed.position_mm == list(STANDARD_POSITIONS_MM)
    assert parsed.ei_nm2 == GOOD_EI
    assert parsed.rows == list(range(1, 19))
    assert parsed.separator == ","


def test_semicolon_separator_with_decimal_commas():
    parsed = parse("position_mm;ei_nm2\n125;30,5\n175;31,25\n225;32\n")
    assert parsed.separator == ";"
    assert parsed.ei_nm2 == [30.5, 31.25, 32.0]


def test_bom_crlf_blank_lines_and_header_case():
    data = b"\xef\xbb\xbf" + b"Position_MM , EI_Nm2\r\n\r\n125,30\r\n175,31\r\n\r\n225,32\r\n"
    parsed = parse(data)
    assert parsed.position_mm == [125.0, 175.0, 225.0]
    # Blank lines keep their numbers, so a reported row is the line a person counts.
    assert parsed.rows == [2, 3, 5]


def test_inch_and_lbf_in2_units_are_converted():
    parsed = parse("position_in,ei_lbf_in2\n5,10000\n10,12000\n15,14000\n")
    assert parsed.position_mm == pytest.approx([5 * MM_PER_IN, 10 * MM_PER_IN, 15 * MM_PER_IN])
    assert parsed.ei_nm2 == pytest.approx([10000 * NM2_PER_LBF_IN2, 12000 * NM2_PER_LBF_IN2, 14000 * NM2_PER_LBF_IN2])
    assert parsed.column_for("ei_nm2") == "ei_lbf_in2"
    # 10 000 lbf in^2 is about 28.7 N m^2, a typical tip stiffness.
    assert 28 < parsed.ei_nm2[0] < 29.5


def test_position_in_metres():
    assert parse("position_m,ei_nm2\n0.125,30\n0.175,31\n0.225,32\n").position_mm == pytest.approx([125, 175, 225])


def test_extra_columns_are_ignored_and_reported():
    parsed = parse("load_n,position_mm,deflection_mm,ei_nm2\n50,125,1.2,30\n50,175,1.1,31\n50,225,1.0,32\n")
    assert parsed.ei_nm2 == [30.0, 31.0, 32.0]
    assert parsed.ignored_columns == ("load_n", "deflection_mm")


def test_quoted_cells():
    assert parse('"position_mm","ei_nm2"\n"125","30"\n"175","31"\n"225","32"\n').ei_nm2 == [30.0, 31.0, 32.0]


def test_round_trip_through_writer():
    pos = [125.0, 175.123456789, 225.5]
    ei = [30.1, 31.000000001, 1e-3]
    parsed = parse(write_ei_csv(pos, ei))
    assert parsed.position_mm == pos and parsed.ei_nm2 == ei


# --- strict about syntax: every rejection names the row and the column ---------------------------


@pytest.mark.parametrize("cell", ["NaN", "nan", "inf", "-Infinity", "+inf"])
def test_non_finite_cells_are_rejected(cell):
    err = error_of(f"position_mm,ei_nm2\n125,30\n175,{cell}\n225,32\n")
    assert (err.row, err.column) == (2, "ei_nm2")
    assert "finite" in err.msg


@pytest.mark.parametrize("cell", ["abc", "1_000", "0x10", "12 mm", "1,5"])
def test_non_numeric_cells_are_rejected(cell):
    err = error_of(f'position_mm,ei_nm2\n125,30\n"{cell}",31\n225,32\n')
    assert (err.row, err.column) == (2, "position_mm")
    assert "not a number" in err.msg


def test_empty_cell():
    err = error_of("position_in,ei_lbf_in2\n5,10000\n10,\n15,14000\n")
    assert (err.row, err.column) == (2, "ei_lbf_in2")
    assert "empty" in err.msg


@pytest.mark.parametrize("data", [b"", b"   \n\n", b"\xef\xbb\xbf"])
def test_empty_file(data):
    assert "empty" in error_of(data).msg


def test_header_only():
    err = error_of("position_mm,ei_nm2\n\n")
    assert "no data rows" in err.msg


@pytest.mark.parametrize("header, column", [("position_mm,stiffness", "ei_nm2"), ("pos,ei_nm2", "position_mm"),
                                            ("x;y", "position_mm")])
def test_missing_column(header, column):
    err = error_of(f"{header}\n125,30\n")
    assert (err.row, err.column) == (0, column)
    assert "missing" in err.msg


def test_ambiguous_units_are_rejected():
    err = error_of("position_mm,position_in,ei_nm2\n125,4.92,30\n")
    assert err.row == 0 and "ambiguous" in err.msg


def test_duplicate_header_column():
    err = error_of("position_mm,ei_nm2,ei_nm2\n125,30,30\n")
    assert err.column == "ei_nm2" and "twice" in err.msg


def test_header_without_separator():
    assert error_of("position_mm ei_nm2\n125 30\n").row == 0


def test_wrong_cell_count():
    err = error_of("position_mm,ei_nm2\n125,30\n175,31,99\n")
    assert err.row == 2 and "3 cells" in err.msg


def test_not_utf8():
    err = error_of(b"position_mm,ei_nm2\n125,30\n175,\xff31\n")
    assert err.row == 2 and "UTF-8" in err.msg


def test_row_cap():
    data = "position_mm,ei_nm2\n" + "".join(f"{i + 1},30\n" for i in range(11))
    assert len(parse(data, max_rows=11).rows) == 11
    err = error_of(data, max_rows=10)
    assert err.row == 11 and "more than 10" in err.msg


# --- strict about meaning: the physics validation, located in the file ---------------------------


def physics_error(data: str, length_in: float = 45.0) -> InputError:
    parsed = parse(data)
    with pytest.raises(ProfileError) as info:
        build_profile(length_in, 65.0, None, parsed.position_mm, parsed.ei_nm2)
    return locate_profile_error(parsed, info.value)


@pytest.mark.parametrize("ei, reason", [("-30", "> 0"), ("0", "> 0")])
def test_negative_or_zero_ei_names_file_row_and_column(ei, reason):
    err = physics_error(f"position_in,ei_lbf_in2\n5,10000\n\n10,{ei}\n15,14000\n")
    assert (err.row, err.column) == (3, "ei_lbf_in2")
    assert reason in err.msg


@pytest.mark.parametrize("second", ["100", "125"])
def test_non_monotone_or_duplicate_positions(second):
    err = physics_error(f"position_mm,ei_nm2\n125,30\n{second},31\n225,32\n")
    assert (err.row, err.column) == (2, "position_mm")
    assert "increasing" in err.msg


def test_position_beyond_the_shaft():
    err = physics_error("position_mm,ei_nm2\n125,30\n175,31\n1200,32\n", length_in=45.0)
    assert (err.row, err.column) == (3, "position_mm")


def test_too_few_points():
    err = physics_error("position_mm,ei_nm2\n125,30\n175,31\n")
    assert err.row is None and err.column == "position_mm"


def test_good_file_builds_a_profile():
    parsed = parse(standard_csv(";"))
    profile = build_profile(45.0, 65.0, None, parsed.position_mm, parsed.ei_nm2)
    assert math.isclose(profile.length_mm, 45 * MM_PER_IN)
    assert profile.ei_at(0.0) == GOOD_EI[0]


# --- the optional mass-per-length column (the shaft's mass_profile at the EI rows) -----------------


@pytest.mark.parametrize("header, cells, g_per_in", [
    ("mass_g_per_in", ["2.6", "2.8", "3.0"], [2.6, 2.8, 3.0]),
    ("mass_g_per_mm", ["0.1", "0.11", "0.12"], [0.1 * MM_PER_IN, 0.11 * MM_PER_IN, 0.12 * MM_PER_IN]),
    ("mass_kg_per_m", ["0.1", "0.11", "0.12"], [2.54, 2.794, 3.048]),
    ("Mass_G_Per_In", ["2.6", "2.8", "3.0"], [2.6, 2.8, 3.0]),
])
def test_mass_column_is_read_in_g_per_in_at_the_ei_positions(header, cells, g_per_in):
    rows = "".join(f"{p},{e},{m}\n" for p, e, m in zip((125, 175, 225), (30, 31, 32), cells, strict=True))
    parsed = parse(f"position_mm,ei_nm2,{header}\n" + rows)
    assert parsed.mass_g_per_in == pytest.approx(g_per_in, rel=1e-12)
    assert parsed.mass_column == header.lower() and parsed.ignored_columns == ()
    assert [s["position_in"] for s in parsed.mass_profile] == pytest.approx([125 / MM_PER_IN, 175 / MM_PER_IN,
                                                                             225 / MM_PER_IN])
    assert parsed.column_for("mass_g_per_in") == header.lower()


def test_mass_column_in_inches_with_decimal_commas_keeps_the_stations():
    parsed = parse("position_in;ei_lbf_in2;mass_g_per_in\n5;10000;2,5\n10;12000;2,75\n15;14000;3\n")
    assert parsed.mass_profile == [{"position_in": 5.0, "mass_g_per_in": 2.5},
                                   {"position_in": 10.0, "mass_g_per_in": 2.75},
                                   {"position_in": 15.0, "mass_g_per_in": 3.0}]


def test_without_a_mass_column_there_is_no_table():
    parsed = parse(standard_csv())
    assert parsed.mass_g_per_in is None and parsed.mass_column is None and parsed.mass_profile is None
    # Another mass-like column is not the table (a total mass, a unit we do not read): ignored.
    assert parse("position_mm,ei_nm2,mass_g\n125,30,65\n175,31,65\n225,32,65\n").mass_profile is None


def test_bad_mass_cells_are_every_row_and_the_column_at_once():
    with pytest.raises(InputErrors) as info:
        parse("position_mm,ei_nm2,mass_g_per_in\n125,30,2.6\n175,31,\n225,32,-0.5\n275,33,heavy\n"
              "325,34,NaN\n375,35,60\n425,36,2.9\n")
    found = [(e.row, e.column) for e in info.value.errors]
    assert found == [(2, "mass_g_per_in"), (3, "mass_g_per_in"), (4, "mass_g_per_in"), (5, "mass_g_per_in"),
                     (6, "mass_g_per_in")]
    messages = [e.msg for e in info.value.errors]
    assert "empty" in messages[0]
    assert "must be >= 0 g/in, got -0.5" in messages[1]
    assert "not a number" in messages[2] and "finite" in messages[3]
    assert "more than 50 g/in" in messages[4]


def test_a_mass_in_the_wrong_unit_gets_a_hint():
    err = error_of("position_mm,ei_nm2,mass_kg_per_m\n125,30,2.6\n175,31,2.7\n225,32,2.8\n")
    assert (err.row, err.column) == (1, "mass_kg_per_m")
    assert "66.04 g/in after converting mass_kg_per_m" in err.msg
    assert "use the `mass_g_per_in` header" in err.msg


def test_two_mass_columns_are_ambiguous():
    err = error_of("position_mm,ei_nm2,mass_g_per_in,mass_kg_per_m\n125,30,2.6,0.1\n")
    assert (err.row, err.column) == (0, "mass_kg_per_m")
    assert "ambiguous mass per length" in err.msg and "mass_g_per_in and mass_kg_per_m" in err.msg


def test_mass_table_error_from_the_physics_names_the_mass_column():
    parsed = parse("position_mm,ei_nm2,mass_g_per_in\n125,30,4\n175,31,4\n225,32,4\n")
    with pytest.raises(ProfileError) as info:
        build_profile(45.0, 65.0, None, parsed.position_mm, parsed.ei_nm2, parsed.mass_profile)
    err = locate_profile_error(parsed, info.value)
    assert (err.row, err.column) == (None, "mass_g_per_in")
    assert err.msg.startswith("mass per length: integrates to")


def test_round_trip_through_writer_with_the_mass_column():
    pos, ei, mass = [125.0, 175.5, 225.25], [30.1, 31.0, 32.5], [2.6, 2.7000000000000002, 3.125]
    text = write_ei_csv(pos, ei, mass)
    assert text.splitlines()[0] == "position_mm,ei_nm2,mass_g_per_in"
    parsed = parse(text)
    assert (parsed.position_mm, parsed.ei_nm2, parsed.mass_g_per_in) == (pos, ei, mass)
    assert write_ei_csv(pos, ei).splitlines()[0] == "position_mm,ei_nm2"


@pytest.mark.parametrize("column", ["ei_nm2", "mass_g_per_in"])
def test_a_number_that_overflows_is_not_finite(column):
    """``1e400`` is written as a number but is inf as a float: named as not finite, at its row and column."""
    cells = {"ei_nm2": "1e400", "mass_g_per_in": "2.0"} if column == "ei_nm2" else {"ei_nm2": "30", "mass_g_per_in": "1e400"}
    data = f"position_mm,ei_nm2,mass_g_per_in\n100,30,2.0\n200,{cells['ei_nm2']},{cells['mass_g_per_in']}\n300,40,2.0\n"
    with pytest.raises(InputErrors) as err:
        parse_ei_csv(data.encode(), max_rows=100)
    (e,) = err.value.errors
    assert (e.row, e.column) == (2, column) and "is not a finite number" in e.msg
