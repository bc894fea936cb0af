"""``shaftlab analyze`` (issue 2)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.cli import main
from app.commands.analyze import CsvInputError, read_profile_csv

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "examples" / "sample_profile.csv"
SOFT = ROOT / "examples" / "sample_profile_soft.csv"


def run(capsys, *argv):
    code = main(["analyze", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_is_exactly_one_object(capsys):
    code, out, err = run(capsys, SAMPLE, "--json")
    assert code == 0 and err == ""
    d = json.loads(out)  # raises if there is anything but one JSON document
    assert out.count("\n") == 1
    assert [z["cantilever_mm"] for z in d["zonal"]] == [991, 787, 584, 381]
    assert all(z["cpm"] > 0 and z["frequency_hz"] > 0 for z in d["zonal"])
    assert d["buckling"]["critical_load_n"] > 0 and 0 < d["buckling"]["max_deflection_from_tip_m"] < 1.0541
    assert d["static"]["tip_deflection_m"] > 0 and 0 < d["static"]["max_deflection_from_tip_m"] < 1.05
    assert "zonal_spring" not in d


def test_options_reach_the_model(capsys):
    _, out, _ = run(capsys, SAMPLE, "--json")
    base = json.loads(out)
    _, out, _ = run(capsys, SAMPLE, "--json", "--tip-mass-g", "205", "--clamp-stiffness-nm-per-rad", "1e4",
                    "--mapping", "linear", "--mass-g", "70", "--length-in", "45")
    d = json.loads(out)
    assert d["config"]["tip_mass_g"] == 205 and d["config"]["clamp_stiffness_nm_per_rad"] == 1e4
    assert all(s["cpm"] < z["cpm"] for s, z in zip(d["zonal_spring"], d["zonal"], strict=True))
    assert d["zonal"][0]["cpm"] < base["zonal"][0]["cpm"]  # heavier tip and shaft, softer linear mapping


def test_soft_sample_is_softer(capsys):
    _, out, _ = run(capsys, SAMPLE, "--json")
    stiff = json.loads(out)
    _, out, _ = run(capsys, SOFT, "--json")
    soft = json.loads(out)
    assert all(a["cpm"] < b["cpm"] for a, b in zip(soft["zonal"], stiff["zonal"], strict=True))
    assert soft["buckling"]["critical_load_n"] < stiff["buckling"]["critical_load_n"]


def test_table_output(capsys):
    code, out, _ = run(capsys, SAMPLE, "--clamp-stiffness-nm-per-rad", "1e4")
    assert code == 0
    # Issue 13: one unit system at a time, a fitter's by default (the mesh line is the solver's, mm).
    assert "cpm" in out and "39.0" in out and "15.0" in out and "lbf" in out and "spring clamp" in out
    assert " mm" not in out.split("Mesh:")[0], out
    code, out, _ = run(capsys, SAMPLE, "--clamp-stiffness-nm-per-rad", "1e4", "--units", "si")
    assert code == 0
    assert "991" in out and "381" in out and "critical load" in out and " N" in out and "lbf" not in out
    assert " in " not in out.replace("beyond the tip", "").replace("in the", ""), out


def test_balance_point_reaches_the_model_and_is_checked(capsys):
    _, base, _ = run(capsys, SAMPLE, "--json")
    code, moved, _ = run(capsys, SAMPLE, "--json", "--balance-point-in", "24.5")
    assert code == 0
    assert json.loads(moved)["zonal"][0]["cpm"] != json.loads(base)["zonal"][0]["cpm"]
    code, _, err = run(capsys, SAMPLE, "--balance-point-in", "60")
    assert code == 2 and "--balance-point-in" in err, err


def write(tmp_path, text, name="p.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "text, expected",
    [
        ("position_mm,ei_nm2\n125,30\n175,abc\n225,40\n", ["row 2", "column ei_nm2", "abc"]),
        ("position_mm,ei_nm2\n125,30\nxx,35\n225,40\n", ["row 2", "column position_mm"]),
        ("position_mm,ei_nm2\n125,30\n175,35\n225,-4\n", ["row 3", "column ei_nm2", "> 0"]),
        ("position_mm,ei_nm2\n125,30\n175,0\n225,40\n", ["row 2", "column ei_nm2"]),
        ("position_mm,ei_nm2\n125,30\n175,nan\n225,40\n", ["row 2", "column ei_nm2", "finite"]),
        ("position_mm,ei_nm2\n125,30\n\n100,35\n225,40\n", ["row 3", "column position_mm", "increasing"]),
        ("position_mm,ei_nm2\n125,30\n175,35\n2000,40\n", ["row 3", "column position_mm", "outside"]),
        ("position_mm,ei_nm2\n125,30\n175,35\n", ["at least 3"]),
        ("position_mm,ei_nm2\n125,30,1\n175,35\n225,40\n", ["row 1", "2 cells"]),
        ("pos,ei\n125,30\n175,35\n225,40\n", ["row 0", "header"]),
        ("", ["empty"]),
    ],
)
def test_bad_csv_gives_one_line_naming_problem(capsys, tmp_path, text, expected):
    code, out, err = run(capsys, write(tmp_path, text))
    assert code != 0
    assert out == ""
    assert err.count("\n") == 1, err
    for piece in expected:
        assert piece in err, (piece, err)


def test_bad_options(capsys):
    code, _, err = run(capsys, SAMPLE, "--mass-g", "0")
    assert code != 0 and "--mass-g" in err and err.count("\n") == 1
    code, _, err = run(capsys, SAMPLE, "--tip-mass-g", "-1")
    assert code != 0 and "--tip-mass-g" in err
    code, _, err = run(capsys, SAMPLE, "--length-in", "30")  # shorter than the measurements
    assert code != 0 and "row 14" in err and "position_mm" in err
    code, _, err = run(capsys, SAMPLE, "--clamp-stiffness-nm-per-rad", "-5")
    assert code != 0 and "--clamp-stiffness-nm-per-rad" in err


def test_missing_file(capsys, tmp_path):
    code, _, err = run(capsys, tmp_path / "nope.csv")
    assert code != 0 and "cannot read" in err and err.count("\n") == 1


def test_reader_accepts_bom_spaces_and_blank_lines(tmp_path):
    path = tmp_path / "b.csv"
    path.write_bytes("\ufeffposition_mm, ei_nm2\r\n125, 30\r\n\r\n175,35\r\n225,40\r\n".encode())
    pos, ei, rows, _ = read_profile_csv(str(path))
    assert pos == [125, 175, 225] and ei == [30, 35, 40] and rows == [1, 3, 4]
    with pytest.raises(CsvInputError):
        read_profile_csv(str(tmp_path / "missing.csv"))


def test_entry_point_runs_as_a_process():
    proc = subprocess.run([sys.executable, "-m", "app.cli", "analyze", str(SAMPLE), "--json"], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)["zonal"]) == 4


def test_mesh_is_refined_by_default_and_fixed_on_request(capsys):
    _, out, _ = run(capsys, SAMPLE, "--json")
    refined = json.loads(out)
    assert refined["mesh"]["converged"] and refined["mesh"]["element_mm"] == [50.0, 25.0]
    assert refined["mesh"]["rel_change"][0] <= refined["mesh"]["rtol"] == 1e-4
    _, out, _ = run(capsys, SAMPLE, "--json", "--fixed-mesh", "--max-element-mm", "200")
    fixed = json.loads(out)
    assert "mesh" not in fixed and fixed["config"]["max_element_mm"] == 200.0
    _, out, _ = run(capsys, SAMPLE, "--json", "--max-element-mm", "200")
    coarse_start = json.loads(out)
    assert coarse_start["mesh"]["converged"] and coarse_start["config"]["max_element_mm"] < 200.0
    # Refined from a coarse start, the figures land where the default mesh puts them.
    for a, b in zip(coarse_start["zonal"], refined["zonal"], strict=True):
        assert a["frequency_hz"] == pytest.approx(b["frequency_hz"], rel=1e-4)
    code, _, err = run(capsys, SAMPLE, "--max-element-mm", "0")
    assert code != 0 and err.count("\n") == 1 and "--max-element-mm" in err
    _, out, _ = run(capsys, SAMPLE)
    assert "Mesh: elements 50 -> 25 mm" in out and "converged" in out


def test_tip_mass_offset_agrees_with_the_reference_beam_solution(capsys, tmp_path):
    # Issue 17: `shaftlab analyze --tip-mass-offset-mm 15` against the Euler-Bernoulli cantilever with a
    # rigid tip body (app.physics.labtests.tip_body_cantilever_root), on a uniform shaft, every zone.
    import math

    from app.physics.labtests import tip_body_cantilever_root
    from app.physics.profile import STANDARD_POSITIONS_MM

    ei = 50.0
    csv = write(tmp_path, "position_mm,ei_nm2\n" + "".join(f"{x:g},{ei:g}\n" for x in STANDARD_POSITIONS_MM))
    mass_kg, length_m, tip_kg, e_m, j = 0.065, 46 * 0.0254, 0.2, 0.015, 2e-5
    rho = mass_kg / length_m
    code, out, err = run(capsys, csv, "--json", "--tip-mass-offset-mm", "15", "--tip-rotary-inertia-kg-m2", "2e-5")
    assert code == 0, err
    d = json.loads(out)
    assert d["config"]["tip_mass_offset_mm"] == 15.0 and d["config"]["tip_rotary_inertia_kg_m2"] == 2e-5
    _, out, _ = run(capsys, csv, "--json")
    point = json.loads(out)
    for z, z0 in zip(d["zonal"], point["zonal"], strict=True):
        L = z["cantilever_mm"] * 1e-3
        root = tip_body_cantilever_root(tip_kg / (rho * L), e_m / L, j / (rho * L**3))
        omega = root**2 * math.sqrt(ei / (rho * L**4))
        assert 2 * math.pi * z["frequency_hz"] == pytest.approx(omega, rel=1e-6)
        assert z["cpm"] < z0["cpm"]


def test_tip_weight_options_are_printed_and_checked(capsys):
    code, out, _ = run(capsys, SAMPLE, "--tip-mass-offset-mm", "15", "--tip-rotary-inertia-kg-m2", "3e-05",
                       "--units", "si")
    assert code == 0
    assert "tip weight 200 g, centre of mass 15 mm beyond the tip, rotary inertia 3e-05 kg m^2" in out
    _, out, _ = run(capsys, SAMPLE, "--units", "si")
    assert "centre of mass 0 mm beyond the tip, rotary inertia 0 kg m^2" in out
    for option in ("--tip-mass-offset-mm", "--tip-rotary-inertia-kg-m2"):
        code, out, err = run(capsys, SAMPLE, option, "-1")
        assert code != 0 and out == "" and err.count("\n") == 1 and option in err and ">= 0" in err
        code, _, err = run(capsys, SAMPLE, option, "nan")
        assert code != 0 and option in err


def test_a_37_5_in_iron_prints_zones_buckling_and_static_with_the_lengths_used(tmp_path, capsys):
    # Issue 13: the thesis standard fitted to the shaft; the 991 mm zone does not fit 952.5 mm.
    from app.cli import main
    from app.physics.profile import STANDARD_POSITIONS_MM

    length_mm = 37.5 * 25.4
    pos = [p for p in STANDARD_POSITIONS_MM if p < length_mm - 20]
    path = tmp_path / "iron.csv"
    path.write_text("position_mm,ei_nm2\n" + "\n".join(f"{p:g},{35 + 5 * i:g}" for i, p in enumerate(pos)) + "\n")
    assert main(["analyze", str(path), "--length-in", "37.5", "--mass-g", "120", "--units", "si"]) == 0
    out = capsys.readouterr().out
    assert "zones 787, 584, 381 mm, buckling span 952.5 mm, static cantilever 952.5 mm" in out
    assert "cantilever_mm 991 mm dropped: longer than the free length 952.5 mm" in out
    assert "Buckling kickpoint (952.5 mm pinned-pinned column)" in out
    assert "Static kickpoint (952.5 mm cantilever" in out
    assert main(["analyze", str(path), "--length-in", "37.5", "--mass-g", "120"]) == 0
    out = capsys.readouterr().out
    assert "zones 31.0, 23.0, 15.0 in, buckling span 37.50 in, static cantilever 37.50 in" in out
    assert "cantilever_mm 39.02 in dropped: longer than the free length 37.50 in" in out
    assert "Buckling kickpoint (37.50 in pinned-pinned column)" in out
    assert main(["analyze", str(path), "--length-in", "37.5", "--mass-g", "120", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["standard"]["zones_mm"]["used"] == [787.0, 584.0, 381.0]
    assert [z["cantilever_mm"] for z in data["zonal"]] == [787.0, 584.0, 381.0]
    assert data["buckling"]["length_m"] == pytest.approx(0.9525)


def _with_mass_column(tmp_path, rho_g_per_in, name="mass.csv"):
    """The sample profile with a mass_g_per_in column (one value per row)."""
    lines = SAMPLE.read_text().strip().splitlines()
    rows = [f"{line},{rho:g}" for line, rho in zip(lines[1:], rho_g_per_in, strict=True)]
    path = tmp_path / name
    path.write_text("\n".join([lines[0] + ",mass_g_per_in", *rows]) + "\n")
    return path


def test_a_mass_column_is_the_profiles_mass_per_length(capsys, tmp_path):
    """A file whose mass per length falls from butt to tip: analysed with that table, its mass is the
    table's without --mass-g, and its readings differ from the uniform shaft of the same mass; the same
    table through the physics gives the same cpm."""
    from app.physics.labtests import zonal_frequencies
    from app.physics.profile import profile_from_points, table_mass_kg
    from app.physics.units import g_per_in_to_kg_per_m

    positions, eis, *_ = read_profile_csv(str(SAMPLE))
    rho = [round(1.0 + 0.8 * p / positions[-1], 4) for p in positions]  # g/in, heavier toward the butt
    path = _with_mass_column(tmp_path, rho)
    assert read_profile_csv(str(path))[3] == pytest.approx(rho)
    code, out, err = run(capsys, path, "--json", "--length-in", "45")
    assert code == 0, err
    table = json.loads(out)
    kg_per_m = [float(g_per_in_to_kg_per_m(r)) for r in rho]
    mass_kg = table_mass_kg(positions, kg_per_m, 45 * 25.4)
    expected = zonal_frequencies(profile_from_points(positions, eis, length_mm=45 * 25.4, mass_kg=mass_kg,
                                                     mass_position_mm=positions, mass_per_length_kg_per_m=kg_per_m))
    assert [z["cpm"] for z in table["zonal"]] == pytest.approx([z.cpm for z in expected], rel=1e-9)
    _, out, _ = run(capsys, SAMPLE, "--json", "--length-in", "45", "--mass-g", f"{mass_kg * 1e3:.6f}")
    uniform = json.loads(out)
    assert abs(table["zonal"][0]["cpm"] - uniform["zonal"][0]["cpm"]) > 0.5
    # A --mass-g the table does not weigh is refused, naming the column.
    code, _, err = run(capsys, path, "--length-in", "45", "--mass-g", f"{1.2 * mass_kg * 1e3:.1f}")
    assert code != 0 and "mass-per-length column" in err and err.count("\n") == 1
