"""``shaftlab swing`` with golfers (issues 5 and 17)."""

import json
from pathlib import Path

import pytest

from app.cli import main

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "examples" / "sample_profile.csv"
DRIVER_S = ROOT / "examples" / "reference_driver_s.csv"


def run(capsys, *argv):
    code = main(["swing", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_preset_json_has_impact_launch_flight_and_golfer(capsys):
    code, out, err = run(capsys, DRIVER_S, "--golfer", "pga-tour", "--club", "driver", "--json")
    assert code == 0 and err == "" and out.count("\n") == 1
    d = json.loads(out)
    imp = d["impact"]
    assert {"head_speed_mph", "dynamic_loft_deg", "attack_deg", "face_angle_deg", "lead_deflection_mm",
            "toe_down_deflection_mm"} <= set(imp)
    # The reference shaft is the one the preset was fitted on: its delivery is the tour row's.
    assert imp["head_speed_mph"] == pytest.approx(113.0, abs=0.5)
    assert imp["attack_deg"] == pytest.approx(-1.3, abs=0.5)
    assert imp["lead_deflection_mm"] > 0 and imp["toe_down_deflection_mm"] > 0
    assert {"ball_speed_mph", "launch_deg", "spin_rpm"} <= set(d["launch"])
    assert d["flight"]["carry_yd"] > 150.0 and "trajectory" not in d["flight"] and "history" not in d
    g = d["golfer"]
    assert g["name"] == "pga-tour" and g["club"] == "driver" and g["drive"] == d["swing"]
    assert all(abs(v["residual"]) <= v["tolerance"] for v in g["fit"]["quantities"].values())


def test_head_speed_fits_on_the_reference_and_swings_the_given_shaft_unchanged(capsys, tmp_path):
    saved = tmp_path / "g.json"
    code, out, _ = run(capsys, SAMPLE, "--head-speed-mph", 100, "--json", "--save-golfer", saved)
    assert code == 0
    d = json.loads(out)
    fit = d["golfer"]["fit"]
    assert "reference_driver_s.csv" in fit["shaft"]["label"]
    assert fit["quantities"]["head_speed_mph"]["achieved"] == pytest.approx(100.0, abs=0.5)
    # The sample shaft (1.44x the reference's EI) swings with that drive unchanged: its own speed, near 100.
    assert d["impact"]["head_speed_mph"] == pytest.approx(100.0, rel=0.025)
    assert d["golfer"]["delivery_change"]["head_speed_mph"] == pytest.approx(d["impact"]["head_speed_mph"] - 100.0)
    # The saved golfer swings the same shaft to the same numbers without a fit.
    code, out2, _ = run(capsys, SAMPLE, "--golfer", saved, "--json")
    assert code == 0 and json.loads(out2)["impact"] == d["impact"]


def test_fit_delivery_with_own_shaft(capsys, tmp_path):
    delivery = tmp_path / "delivery.json"
    delivery.write_text(json.dumps({"head_speed_mph": 98, "attack_deg": -1.0, "dynamic_loft_deg": 13.5,
                                    "path_deg": 1.0, "face_to_path_deg": 0.5, "tempo_s": 0.3}))
    code, out, err = run(capsys, DRIVER_S, "--fit-delivery", delivery, "--fit-shaft", SAMPLE, "--json")
    assert code == 0, err
    g = json.loads(out)["golfer"]
    assert g["fit"]["shaft"]["label"].endswith("sample_profile.csv")
    for q, v in g["fit"]["quantities"].items():
        assert abs(v["residual"]) <= 0.5, q


def test_text_summary_is_in_fitters_units(capsys):
    code, out, _ = run(capsys, DRIVER_S, "--golfer", "pga-tour")
    assert code == 0 and out.startswith("impact: head 113.0 mph")
    assert " in, toe-down " in out and "carry" in out and "golfer: pga-tour (driver)" in out


def test_history_and_trajectory(capsys):
    code, out, _ = run(capsys, DRIVER_S, "--golfer", "amateur-14hcp", "--json", "--history", "--trajectory")
    d = json.loads(out)
    assert len(d["history"]["t_s"]) > 100 and len(d["flight"]["trajectory"]["t_s"]) > 10


@pytest.mark.parametrize("argv, needle", [
    (["--head-speed-mph", 300], "--head-speed-mph"),
    (["--head-speed-mph", 100, "--mass-g", -1], "--mass-g"),
    (["--head-speed-mph", 100, "--n-modes", 12], "--n-modes"),
    (["--head-speed-mph", 100, "--tempo-s", 5], "--tempo-s"),
    (["--golfer", "nobody"], "--golfer"),
    (["--golfer", "amateur-14hcp", "--club", "7-iron", "--length-in", 40], "--club"),
    ([], "--golfer"),
    (["--golfer", "pga-tour", "--fit-shaft", "x.csv"], "--fit-shaft"),
])
def test_bad_input_is_one_line(capsys, argv, needle):
    code, out, err = run(capsys, SAMPLE, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and needle in err


def test_bad_golfer_file_names_the_field(capsys, tmp_path):
    bad = tmp_path / "bad.json"
    code, out, _ = run(capsys, DRIVER_S, "--golfer", "pga-tour", "--json")
    d = json.loads(out)["golfer"]
    d["drive"]["arm_rate_rad_s"] = 99
    bad.write_text(json.dumps({k: d[k] for k in ("name", "club", "source", "target", "drive", "fit")}))
    code, out, err = run(capsys, DRIVER_S, "--golfer", bad)
    assert code == 2 and "golfer.drive.arm_rate_rad_s" in err


def test_bad_csv_names_row_and_column(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("position_mm,ei_nm2\n125,30\n175,abc\n225,32\n")
    code, out, err = run(capsys, bad, "--golfer", "pga-tour")
    assert code == 2 and "row 2" in err and "ei_nm2" in err


def test_a_saved_golfer_swings_its_own_club_and_refuses_another(capsys, tmp_path):
    """A golfer's drive belongs to the club it was fitted for: without --club the saved 7-iron golfer
    swings the 7-iron; asking it to swing the driver is refused, naming --club."""
    saved = tmp_path / "g7.json"
    iron = ROOT / "examples" / "reference_iron_s.csv"
    code, out, err = run(capsys, iron, "--golfer", "pga-tour", "--club", "7-iron", "--json", "--save-golfer", saved)
    assert code == 0, err
    seven = json.loads(out)
    code, out, err = run(capsys, iron, "--golfer", saved, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["club"] == "7-iron" and d["golfer"]["swung_club"] == "7-iron"
    assert d["impact"] == seven["impact"]
    code, out, err = run(capsys, iron, "--golfer", saved, "--club", "driver", "--length-in", 37, "--json")
    assert code == 2 and out == "" and "error: --club:" in err and "7-iron" in err


def test_units_si_summary(capsys):
    """--units si: speeds in m/s, deflections in mm, distances in m; nothing in mph, in or yd."""
    code, out, err = run(capsys, DRIVER_S, "--golfer", "pga-tour", "--units", "si")
    assert code == 0, err
    assert "m/s" in out and " mm," in out and "carry" in out
    assert "mph" not in out and " in," not in out and " yd" not in out


def test_a_wedge_shaft_swings_with_the_pw_and_says_how_far_to_trust_it(capsys):
    # Every shaft a lab measures counts: the wedge reference swings under the pga-tour pw (session 7),
    # and the pw, outside the impact and flight calibration, comes with its held-out errors.
    code, out, err = run(capsys, ROOT / "examples" / "reference_wedge_s.csv", "--golfer", "pga-tour",
                         "--club", "pw", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    assert d["impact"]["head_speed_mph"] == pytest.approx(83.0, abs=0.5)
    assert d["launch"]["launch_deg"] == pytest.approx(24.2, abs=1.0)
    assert any("outside the impact and flight calibration" in w for w in d["golfer"]["warnings"])
    code, out, err = run(capsys, ROOT / "examples" / "reference_wedge_s.csv", "--head-speed-mph", "78",
                         "--club", "pw", "--json")
    assert code == 0 and json.loads(out)["impact"]["head_speed_mph"] == pytest.approx(78.0, abs=0.5)


def test_the_own_shafts_mass_column_is_its_mass_when_the_candidate_has_another(capsys, tmp_path):
    """--fit-mass-g defaults to OWN.csv's mass column (it took --mass-g, the candidate's, and refused the
    table: 'integrates to 109.8 g ... but its mass is 60.0 g')."""
    lines = SAMPLE.read_text().strip().splitlines()
    own = tmp_path / "own.csv"
    own.write_text("\n".join([lines[0] + ",mass_g_per_in"] + [f"{line},2.0" for line in lines[1:]]) + "\n")
    delivery = tmp_path / "delivery.json"
    delivery.write_text(json.dumps({"head_speed_mph": 98, "attack_deg": -1.0, "dynamic_loft_deg": 13.5}))
    code, out, err = run(capsys, DRIVER_S, "--mass-g", 60, "--fit-delivery", delivery, "--fit-shaft", own, "--json")
    assert code == 0, err
    g = json.loads(out)["golfer"]
    assert g["fit"]["shaft"]["mass_g"] == pytest.approx(2.0 * 45.0, rel=1e-9)  # 2 g/in over the club's 45 in
    assert g["own_shaft"]["mass_per_length_kg_per_m"] is not None
