"""EI profile model: Table 3 mapping, linear mapping, mass, validation (issue 2)."""

import math

import numpy as np
import pytest

from app.physics.profile import (
    STANDARD_POSITIONS_MM,
    EIProfile,
    ProfileError,
    ei_from_flex_reading,
    linear_density_coefficients,
    profile_from_points,
)

POS = np.array(STANDARD_POSITIONS_MM)
EI = np.linspace(30.0, 100.0, 18)
LENGTH_MM = 1168.4


def make(mapping="regions", **kw):
    args = dict(length_mm=LENGTH_MM, mass_kg=0.065, mapping=mapping)
    args.update(kw)
    return profile_from_points(POS, EI, **args)


def test_standard_positions_are_table3():
    assert POS.tolist() == [125.0 + 50.0 * k for k in range(18)]


def test_regions_reproduce_table3_bands():
    p = make()
    # Table 3: measurement 1 -> 0-150 mm, measurement k -> the 50 mm band centred on it.
    assert np.allclose(p.region_edges_m() * 1e3, np.arange(150.0, 951.0, 50.0))
    table3 = [(0, 150)] + [(150 + 50 * (k - 2), 200 + 50 * (k - 2)) for k in range(2, 19)]
    for k, (lo, hi) in enumerate(table3):
        inside = np.linspace(lo + 0.1, hi - 0.1, 7) * 1e-3
        assert np.all(p.ei_at(inside) == EI[k]), f"measurement {k + 1} should own {lo}-{hi} mm"
    # The last measurement extends to the butt.
    assert np.all(p.ei_at(np.array([1.0, 1.1, LENGTH_MM * 1e-3])) == EI[-1])


def test_regions_for_irregular_positions_use_midpoints():
    p = profile_from_points([100, 200, 500], [10, 20, 30], length_mm=600, mass_kg=0.05)
    assert np.allclose(p.region_edges_m(), [0.15, 0.35])
    assert p.ei_at(0.0) == 10 and p.ei_at(0.149) == 10 and p.ei_at(0.151) == 20
    assert p.ei_at(0.349) == 20 and p.ei_at(0.351) == 30 and p.ei_at(0.6) == 30


def test_linear_mapping_interpolates_and_holds_ends():
    p = make("linear")
    x_mm = np.array([0.0, 50.0, 125.0, 150.0, 333.0, 975.0, 1100.0])
    expected = np.interp(x_mm, POS, EI)
    assert np.allclose(p.ei_at(x_mm * 1e-3), expected)
    assert p.ei_at(0.0) == EI[0] and p.ei_at(1.1) == EI[-1]
    # Kinks at the measurement points are where the mesh must put nodes.
    assert np.allclose(p.region_edges_m() * 1e3, POS)


def test_uniform_mass_per_length():
    p = make()
    assert np.allclose(p.mass_per_length_at(np.array([0.0, 0.5, 1.1])), 0.065 / 1.1684)


@pytest.mark.parametrize("balance_mm", [LENGTH_MM / 3, 520.0, 584.2, 640.0, 2 * LENGTH_MM / 3])
def test_balance_point_linear_density_reproduces_mass_and_balance(balance_mm):
    p = make(balance_point_mm=balance_mm)
    x = np.linspace(0.0, p.length_m, 20001)
    rho = p.mass_per_length_at(x)
    assert rho.min() >= -1e-12
    mass = np.trapezoid(rho, x)
    moment = np.trapezoid(rho * x, x)
    assert mass == pytest.approx(0.065, rel=1e-8)
    assert moment / mass * 1e3 == pytest.approx(balance_mm, rel=1e-8)


@pytest.mark.parametrize("balance_mm", [LENGTH_MM / 3 - 1, 2 * LENGTH_MM / 3 + 1, 0.0, float("nan")])
def test_unreachable_balance_point_is_rejected(balance_mm):
    with pytest.raises(ProfileError) as e:
        make(balance_point_mm=balance_mm)
    assert e.value.field == "balance_point_mm"
    assert "L/3" in e.value.reason


def test_linear_density_coefficients_formula():
    a, c = linear_density_coefficients(1.0, 1.0, 0.5)
    assert a == pytest.approx(1.0) and c == pytest.approx(0.0)


@pytest.mark.parametrize(
    "positions, eis, field, row",
    [
        ([100, 200], [10, 20], "position_mm", None),
        ([100, 200, 300], [10, -1, 20], "ei_nm2", 2),
        ([100, 200, 300], [10, 20, 0], "ei_nm2", 3),
        ([100, 200, 300], [float("nan"), 20, 30], "ei_nm2", 1),
        ([100, 200, 300], [10, float("inf"), 30], "ei_nm2", 2),
        ([100, 300, 200], [10, 20, 30], "position_mm", 3),
        ([100, 200, 200], [10, 20, 30], "position_mm", 3),
        ([-1, 200, 300], [10, 20, 30], "position_mm", 1),
        ([100, 200, 1200], [10, 20, 30], "position_mm", 3),
        ([100, float("nan"), 300], [10, 20, 30], "position_mm", 2),
        ([100, 200, 300], [10, 20], "ei_nm2", None),
    ],
)
def test_invalid_points_name_field_row_and_reason(positions, eis, field, row):
    with pytest.raises(ProfileError) as e:
        profile_from_points(positions, eis, length_mm=1000, mass_kg=0.06)
    assert e.value.field == field
    assert e.value.row == row
    assert e.value.reason
    assert field in str(e.value)
    if row is not None:
        assert f"row {row}" in str(e.value)


@pytest.mark.parametrize(
    "kw, field",
    [
        (dict(mass_kg=0.0), "mass_kg"),
        (dict(mass_kg=-0.06), "mass_kg"),
        (dict(length_mm=0.0), "length_mm"),
        (dict(length_mm=float("inf")), "length_mm"),
        (dict(mapping="cubic"), "mapping"),
    ],
)
def test_invalid_scalars(kw, field):
    args = dict(length_mm=LENGTH_MM, mass_kg=0.065)
    args.update(kw)
    with pytest.raises(ProfileError) as e:
        profile_from_points(POS, EI, **args)
    assert e.value.field == field
    assert e.value.row is None


def test_non_numeric_points():
    with pytest.raises(ProfileError) as e:
        profile_from_points(["a", 2, 3], [1, 2, 3], length_mm=10, mass_kg=1)
    assert e.value.field == "position_mm"


def test_profile_arrays_are_read_only_copies():
    src = EI.copy()
    p = profile_from_points(POS, src, length_mm=LENGTH_MM, mass_kg=0.065)
    src[0] = 999
    assert p.ei_nm2[0] == EI[0]
    with pytest.raises(ValueError):
        p.ei_nm2[0] = 1.0


def test_scaled():
    p = make().scaled(1.1)
    assert np.allclose(p.ei_nm2, EI * 1.1)
    with pytest.raises(ProfileError):
        make().scaled(0)


def test_trimmed_shifts_positions_and_keeps_mass_density():
    p = make(balance_point_mm=600.0)
    t = p.trimmed(tip_mm=25.4, butt_mm=50.0)
    assert t.length_mm == pytest.approx(LENGTH_MM - 75.4)
    assert np.allclose(t.position_mm, POS - 25.4)
    # Same material: the density at a material point is unchanged.
    assert np.allclose(t.mass_per_length_at(np.array([0.0, 0.5])), p.mass_per_length_at(np.array([0.0254, 0.5254])))
    x = np.linspace(0.0254, (LENGTH_MM - 50.0) * 1e-3, 20001)
    assert t.mass_kg == pytest.approx(np.trapezoid(p.mass_per_length_at(x), x), rel=1e-8)
    # Cutting 150 mm off the tip drops the first measurement.
    t2 = make().trimmed(tip_mm=150.0)
    assert t2.position_mm[0] == pytest.approx(25.0)
    assert t2.ei_nm2.size == 17
    assert t2.mass_kg == pytest.approx(0.065 * (LENGTH_MM - 150) / LENGTH_MM)


def test_trim_errors():
    with pytest.raises(ProfileError):
        make().trimmed(tip_mm=900.0)  # leaves fewer than 3 measurements
    with pytest.raises(ProfileError):
        make().trimmed(tip_mm=600.0, butt_mm=600.0)
    with pytest.raises(ProfileError):
        make().trimmed(tip_mm=-1.0)


def test_flex_reading_formula():
    # physics-notes 1: with a 250 mm span, EI = 3.255e-4 * F / d.
    assert ei_from_flex_reading(0.250, 80.0, 5e-4) == pytest.approx(80.0 * 0.25**3 / (48 * 5e-4))
    assert ei_from_flex_reading(0.250, 1.0, 1.0) == pytest.approx(3.255e-4, rel=1e-3)
    vec = ei_from_flex_reading(0.25, np.array([70.0, 90.0]), np.array([6e-4, 7e-4]))
    assert vec.shape == (2,) and np.allclose(vec, np.array([70.0, 90.0]) * 0.25**3 / (48 * np.array([6e-4, 7e-4])))


@pytest.mark.parametrize("args, field", [((0.25, 80.0, 0.0), "deflection_m"), ((0.0, 80.0, 1e-3), "span_m"),
                                         ((0.25, -1.0, 1e-3), "load_n")])
def test_flex_reading_rejects_non_positive(args, field):
    with pytest.raises(ProfileError) as e:
        ei_from_flex_reading(*args)
    assert e.value.field == field


def test_flex_reading_array_error_names_row():
    with pytest.raises(ProfileError) as e:
        ei_from_flex_reading(0.25, [70.0, 80.0, 90.0], [1e-3, math.nan, 1e-3])
    assert e.value.row == 2


def test_eiprofile_direct_construction_validates():
    with pytest.raises(ProfileError):
        EIProfile(np.array([1.0, 2.0]), np.array([1.0, 2.0]), 10.0, 1.0)


def test_to_dict_is_plain():
    d = make(balance_point_mm=600.0).to_dict()
    assert d["mapping"] == "regions" and d["balance_point_mm"] == 600.0 and len(d["ei_nm2"]) == 18


# --- tabulated mass per length (issue 17: a design saved with its mass profile) -----------------


def _table(length_mm=LENGTH_MM):
    # Heavier toward the butt, with a kink: a designed tube's kind of table (kg/m).
    return np.array([0.0, 300.0, 800.0, length_mm]), np.array([0.045, 0.045, 0.060, 0.070])


def _brute_mass_and_balance(p, x0_mm=0.0, x1_mm=None):
    x1_mm = p.length_mm if x1_mm is None else x1_mm
    x = np.linspace(x0_mm, x1_mm, 400_001) * 1e-3
    rho = p.mass_per_length_at(x)
    m = np.trapezoid(rho, x)
    return m, (np.trapezoid(rho * x, x) / m - x0_mm * 1e-3) * 1e3


def test_mass_table_gives_its_mass_balance_point_and_values():
    pos, rho = _table()
    total = float(np.trapezoid(rho, pos * 1e-3))
    p = make(mapping="linear", mass_kg=total, mass_position_mm=pos, mass_per_length_kg_per_m=rho)
    m, bp = _brute_mass_and_balance(p)
    assert m == pytest.approx(total, rel=1e-9)
    assert p.balance_point_mm == pytest.approx(bp, abs=1e-3)
    assert p.mass_per_length_at(np.array([0.1, 0.55, 1.1])) == pytest.approx([0.045, 0.0525, 0.06 + 0.01 * 300 / 368.4])


def test_mass_table_two_stations_balance_point_formula():
    # A linear ramp r0 -> r1 over L: m = L (r0 + r1) / 2, b = L (r0 + 2 r1) / (3 (r0 + r1)).
    r0, r1 = 0.04, 0.08
    m = LENGTH_MM * 1e-3 * (r0 + r1) / 2
    p = make(mass_kg=m, mass_position_mm=[0.0, LENGTH_MM], mass_per_length_kg_per_m=[r0, r1])
    assert p.balance_point_mm == pytest.approx(LENGTH_MM * (r0 + 2 * r1) / (3 * (r0 + r1)), rel=1e-12)


def test_mass_table_is_scaled_to_the_mass_and_held_beyond_its_stations():
    # The table integrates to 0.05 * 0.2 + 0.055 * 0.7 + 0.06 * 0.2684 = 64.60 g; the shaft is 0.5 % heavier.
    table_kg = 0.05 * 0.2 + 0.055 * 0.7 + 0.06 * (LENGTH_MM * 1e-3 - 0.9)
    p = make(mass_kg=table_kg * 1.005, mass_position_mm=[200.0, 900.0], mass_per_length_kg_per_m=[0.05, 0.06])
    m, _ = _brute_mass_and_balance(p)
    assert m == pytest.approx(table_kg * 1.005, rel=1e-9)
    assert p.mass_per_length_at(0.5) == pytest.approx(1.005 * (0.05 + 0.01 * 3 / 7))
    assert p.mass_per_length_at(0.0) == pytest.approx(p.mass_per_length_at(0.2))
    assert p.mass_per_length_at(LENGTH_MM * 1e-3) == pytest.approx(p.mass_per_length_at(0.9))


@pytest.mark.parametrize("kw, field, row", [
    (dict(mass_position_mm=[0.0, 500.0]), "mass_per_length_kg_per_m", None),
    (dict(mass_position_mm=[0.0, 500.0], mass_per_length_kg_per_m=[0.05]), "mass_per_length_kg_per_m", None),
    (dict(mass_position_mm=[0.0], mass_per_length_kg_per_m=[0.05]), "mass_position_mm", None),
    (dict(mass_position_mm=[0.0, 500.0, 400.0], mass_per_length_kg_per_m=[0.05] * 3), "mass_position_mm", 3),
    (dict(mass_position_mm=[0.0, 2000.0], mass_per_length_kg_per_m=[0.05] * 2), "mass_position_mm", 2),
    (dict(mass_position_mm=[0.0, 500.0], mass_per_length_kg_per_m=[0.05, -0.01]), "mass_per_length_kg_per_m", 2),
    (dict(mass_position_mm=[0.0, 500.0], mass_per_length_kg_per_m=[0.05, math.nan]), "mass_per_length_kg_per_m", 2),
    # 0.08 kg/m over 1.168 m is 93 g, not the shaft's 65 g.
    (dict(mass_position_mm=[0.0, LENGTH_MM], mass_per_length_kg_per_m=[0.08, 0.08]), "mass_per_length_kg_per_m", None),
    (dict(mass_position_mm=[0.0, LENGTH_MM], mass_per_length_kg_per_m=[0.0, 0.0]), "mass_per_length_kg_per_m", None),
])
def test_bad_mass_table_names_field_and_row(kw, field, row):
    with pytest.raises(ProfileError) as err:
        make(**kw)
    assert err.value.field == field
    assert err.value.row == row


def test_balance_point_must_agree_with_the_mass_table():
    uniform = dict(mass_position_mm=[0.0, LENGTH_MM], mass_per_length_kg_per_m=[0.065 / (LENGTH_MM * 1e-3)] * 2)
    assert make(balance_point_mm=LENGTH_MM / 2 + 4.0, **uniform).balance_point_mm == pytest.approx(LENGTH_MM / 2)
    with pytest.raises(ProfileError) as err:
        make(balance_point_mm=LENGTH_MM / 2 + 6.0, **uniform)
    assert err.value.field == "balance_point_mm"


def test_a_table_of_the_linear_density_is_the_linear_profile():
    lin = make(balance_point_mm=620.0)
    x = np.array([0.0, LENGTH_MM])
    tab = make(mass_position_mm=x, mass_per_length_kg_per_m=lin.mass_per_length_at(x * 1e-3))
    assert tab.balance_point_mm == pytest.approx(620.0, abs=1e-9)
    probe = np.linspace(0.0, LENGTH_MM * 1e-3, 50)
    assert tab.mass_per_length_at(probe) == pytest.approx(lin.mass_per_length_at(probe), rel=1e-12)
    with pytest.raises(ValueError):
        tab.density_coefficients()


def test_trimmed_and_scaled_keep_the_mass_table():
    pos, rho = _table()
    p = make(mass_kg=float(np.trapezoid(rho, pos * 1e-3)), mass_position_mm=pos, mass_per_length_kg_per_m=rho)
    t = p.trimmed(tip_mm=100.0, butt_mm=150.0)
    m, bp = _brute_mass_and_balance(p, 100.0, LENGTH_MM - 150.0)
    assert t.mass_kg == pytest.approx(m, rel=1e-9)
    assert t.balance_point_mm == pytest.approx(bp, abs=1e-3)
    probe = np.linspace(0.0, t.length_m, 30)
    assert t.mass_per_length_at(probe) == pytest.approx(p.mass_per_length_at(probe + 0.1), rel=1e-12)
    s = p.scaled(1.2)
    assert s.mass_per_length_kg_per_m is not None
    assert s.mass_per_length_at(probe) == pytest.approx(p.mass_per_length_at(probe), rel=1e-12)
    d = p.to_dict()
    assert d["mass_position_mm"] == pos.tolist()
    assert d["mass_per_length_kg_per_m"] == pytest.approx(rho.tolist())


@pytest.mark.parametrize("kind", ["uniform", "linear", "table"])
def test_extended_continues_the_butt_and_trims_back(kind):
    """A butt extension of 76.2 mm (3 in): EI and mass per length of the butt end continue, the mass grows
    by rho(L) d, and cutting it off again gives the shaft back."""
    if kind == "table":
        pos, rho = _table()
        p = make(mass_kg=float(np.trapezoid(rho, pos * 1e-3)), mass_position_mm=pos, mass_per_length_kg_per_m=rho)
    else:
        p = make(mass_kg=0.065, balance_point_mm=None if kind == "uniform" else 620.0)
    d = 76.2
    e = p.extended(d)
    rho_butt = float(p.mass_per_length_at(np.array([p.length_m]))[0])
    assert e.length_mm == pytest.approx(p.length_mm + d)
    assert e.mass_kg == pytest.approx(p.mass_kg + rho_butt * d * 1e-3, rel=1e-12)
    beyond = np.linspace(p.length_m, e.length_m, 5)
    assert e.mass_per_length_at(beyond) == pytest.approx(rho_butt, rel=1e-12)
    assert e.ei_at(beyond) == pytest.approx(p.ei_at(np.array([p.length_m]))[0], rel=1e-12)
    probe = np.linspace(0.0, p.length_m, 40)
    assert e.ei_at(probe) == pytest.approx(p.ei_at(probe), rel=1e-12)
    back = e.trimmed(butt_mm=d)
    assert back.mass_kg == pytest.approx(p.mass_kg, rel=1e-12)
    assert back.balance_point_mm == pytest.approx(p.balance_point_mm or p.length_mm / 2, abs=1e-6)
    assert back.mass_per_length_at(probe) == pytest.approx(p.mass_per_length_at(probe), rel=1e-9)
    assert p.built_to_length(p.length_mm) is p
    assert p.built_to_length(p.length_mm + d).length_mm == pytest.approx(e.length_mm)
    assert p.built_to_length(p.length_mm - d).length_mm == pytest.approx(p.length_mm - d)
    with pytest.raises(ProfileError):
        p.extended(-1.0)
