"""EI profile from frequencies (issue 9): recover synthetic tapered shafts from noisy zonal readings."""

import numpy as np
import pytest

from app.physics.fitting.calibration import MachineModel
from app.physics.fitting.inverse import FrequencyReading, InverseError, estimate_profile
from app.physics.fitting.synthetic import synthetic_library
from app.physics.labtests import zonal_frequencies

ZONES_MM = (991.0, 787.0, 584.0, 381.0)
WINDOW_MM = np.arange(300.0, 900.1, 10.0)


def _simulate(profile, rng, machine=None, tip_masses_g=(200.0,)):
    machine = machine or MachineModel("rigid")
    out = []
    for m in tip_masses_g:
        for z in ZONES_MM:
            f = zonal_frequencies(profile, (z,), m / 1e3, machine.clamp_stiffness_nm_per_rad(z))[0].cpm
            out.append(FrequencyReading(z, f + rng.uniform(-1.0, 1.0), m))
    return out


def _rms_pct(result, truth):
    est = np.interp(WINDOW_MM, result.position_mm, result.ei_nm2)
    return 100.0 * np.sqrt(np.mean((est / truth.ei_at(WINDOW_MM / 1e3) - 1.0) ** 2))


def test_twenty_tapered_shafts_recovered_within_10_percent_and_1_cpm():
    rng = np.random.default_rng(1)
    errors, covered = [], []
    for truth in synthetic_library(20, seed=7):
        readings = _simulate(truth, rng)
        r = estimate_profile(readings, length_mm=truth.length_mm, mass_kg=truth.mass_kg,
                             balance_point_mm=truth.balance_point_mm)
        errors.append(_rms_pct(r, truth))
        # The check runs the recovered profile through the independent lab-test model.
        assert r.max_check_error_cpm <= 1.0
        assert r.discrepancy_met
        lo = np.interp(WINDOW_MM, r.position_mm, r.ei_low_95_nm2)
        hi = np.interp(WINDOW_MM, r.position_mm, r.ei_high_95_nm2)
        t = truth.ei_at(WINDOW_MM / 1e3)
        covered.append(np.mean((t >= lo) & (t <= hi)))
    assert max(errors) < 10.0
    # The 95 % band must hold the truth on most of the window, across the family.
    assert np.mean(covered) >= 0.9


def test_calibrated_clamp_is_used_and_ignoring_it_biases_the_profile():
    rng = np.random.default_rng(2)
    truth = synthetic_library(1, seed=3)[0]
    machine = MachineModel("constant", (np.log(2000.0),))
    readings = _simulate(truth, rng, machine)
    with_clamp = estimate_profile(readings, length_mm=truth.length_mm, mass_kg=truth.mass_kg,
                                  balance_point_mm=truth.balance_point_mm, machine=machine)
    rigid = estimate_profile(readings, length_mm=truth.length_mm, mass_kg=truth.mass_kg,
                             balance_point_mm=truth.balance_point_mm)
    assert _rms_pct(with_clamp, truth) < 5.0
    # A rigid model explains a compliant machine's low readings with a softer shaft.
    assert _rms_pct(rigid, truth) > 2 * _rms_pct(with_clamp, truth)
    # The clamp's own calibration uncertainty widens the band, never the other way.
    unsure = estimate_profile(readings, length_mm=truth.length_mm, mass_kg=truth.mass_kg,
                              balance_point_mm=truth.balance_point_mm, machine=machine, clamp_log_k_std=0.2)
    assert np.all(unsure.log_ei_std >= with_clamp.log_ei_std - 1e-12)
    assert np.interp(300.0, unsure.position_mm, unsure.log_ei_std) > 1.2 * np.interp(300.0, with_clamp.position_mm,
                                                                                      with_clamp.log_ei_std)
    assert unsure.to_dict()["clamp_log_k_std"] == [0.2] * 4
    with pytest.raises(InverseError) as err:
        estimate_profile(readings, length_mm=truth.length_mm, mass_kg=truth.mass_kg, machine=machine,
                         clamp_log_k_std=[0.1, 0.1])
    assert err.value.field == "clamp_log_k_std"


def test_band_widens_where_the_data_do_not_reach():
    rng = np.random.default_rng(4)
    truth = synthetic_library(1, seed=5)[0]
    r = estimate_profile(_simulate(truth, rng), length_mm=truth.length_mm, mass_kg=truth.mass_kg,
                         balance_point_mm=truth.balance_point_mm)
    sd_mid = np.interp(600.0, r.position_mm, r.log_ei_std)
    sd_butt = r.log_ei_std[-1]
    assert sd_butt > 3 * sd_mid
    assert not r.observed_mask[-1] and r.observed_mask[0]
    d = r.to_dict()
    assert len(d["readings"]) == 4 and d["profile"]["mapping"] == "linear"
    assert all(np.isfinite(d["ei_high_95_nm2"]))


def test_more_tip_masses_keep_the_fit_consistent():
    rng = np.random.default_rng(6)
    truth = synthetic_library(1, seed=8)[0]
    readings = _simulate(truth, rng, tip_masses_g=(200.0, 300.0))
    r = estimate_profile(readings, length_mm=truth.length_mm, mass_kg=truth.mass_kg,
                         balance_point_mm=truth.balance_point_mm)
    assert len(r.measured_cpm) == 8
    assert r.max_check_error_cpm <= 1.0
    assert _rms_pct(r, truth) < 10.0


def test_bad_input_names_field_and_reading():
    ok = FrequencyReading(991.0, 250.0)
    with pytest.raises(InverseError) as err:
        estimate_profile([ok, FrequencyReading(1200.0, 250.0)], length_mm=1143.0, mass_kg=0.065)
    assert err.value.field == "cantilever_mm" and err.value.row == 2
    with pytest.raises(InverseError) as err:
        estimate_profile([ok], length_mm=1143.0, mass_kg=-1.0)
    assert err.value.field == "mass_kg"
    with pytest.raises(InverseError) as err:
        estimate_profile([], length_mm=1143.0, mass_kg=0.065)
    assert err.value.field == "readings"
    with pytest.raises(InverseError) as err:
        estimate_profile([FrequencyReading(991.0, float("nan"))], length_mm=1143.0, mass_kg=0.065)
    assert err.value.field == "measured_cpm"
