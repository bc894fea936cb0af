"""``shaftlab swing`` (issue 5)."""

import json
from pathlib import Path

import pytest

from app.cli import main

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "examples" / "sample_profile.csv"


def run(capsys, *argv):
    code = main(["swing", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_swing_json_has_impact_launch_flight(capsys):
    code, out, err = run(capsys, SAMPLE, "--head-speed-mph", 105, "--json")
    assert code == 0 and err == "" and out.count("\n") == 1
    d = json.loads(out)
    imp = d["impact"]
    assert {"head_speed_mph", "dynamic_loft_deg", "attack_deg", "face_angle_deg", "lead_deflection_mm",
            "toe_down_deflection_mm"} <= set(imp)
    assert imp["head_speed_mph"] == pytest.approx(105.0, abs=0.1)
    assert imp["lead_deflection_mm"] > 0 and imp["toe_down_deflection_mm"] > 0
    assert {"ball_speed_mph", "launch_deg", "spin_rpm"} <= set(d["launch"])
    assert d["flight"]["carry_yd"] > 150.0 and "trajectory" not in d["flight"]
    assert "history" not in d


def test_swing_history_and_text(capsys):
    code, out, _ = run(capsys, SAMPLE, "--head-speed-mph", 100, "--json", "--history", "--trajectory")
    d = json.loads(out)
    assert len(d["history"]["t_s"]) > 100 and len(d["flight"]["trajectory"]["t_s"]) > 10
    code, out, _ = run(capsys, SAMPLE, "--head-speed-mph", 100)
    assert code == 0 and out.startswith("impact: head 100.0 mph")


@pytest.mark.parametrize("argv, needle", [
    (["--head-speed-mph", 300], "--head-speed-mph"),
    (["--head-speed-mph", 100, "--mass-g", -1], "--mass-g"),
    (["--head-speed-mph", 100, "--n-modes", 12], "--n-modes"),
    (["--head-speed-mph", 100, "--tempo-s", 5], "--tempo-s"),
])
def test_swing_bad_input_is_one_line(capsys, argv, needle):
    code, out, err = run(capsys, SAMPLE, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and needle in err


def test_swing_bad_csv_names_row_and_column(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("position_mm,ei_nm2\n125,30\n175,abc\n225,32\n")
    code, out, err = run(capsys, bad, "--head-speed-mph", 100)
    assert code == 2 and "row 2" in err and "ei_nm2" in err
