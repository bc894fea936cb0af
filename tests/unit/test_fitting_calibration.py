"""Frequency-machine calibration (issue 9): recover a known clamp law from noisy readings."""

import numpy as np
import pytest

from app.physics.fitting.calibration import (
    CalibrationError,
    CalibrationReading,
    MachineModel,
    calibrate_machine,
)
from app.physics.fitting.forward import ZonalModel, ZoneSetting
from app.physics.fitting.synthetic import synthetic_library
from app.physics.labtests import zonal_frequencies
from app.physics.profile import profile_from_points

ZONES_MM = (991.0, 787.0, 584.0, 381.0)


def _readings(law, seed=3, n_shafts=5, noise_cpm=1.0):
    rng = np.random.default_rng(seed)
    out = []
    for i, p in enumerate(synthetic_library(n_shafts, seed=11)):
        for z in ZONES_MM:
            f = zonal_frequencies(p, (z,), 0.2, law(z))[0].cpm
            out.append(CalibrationReading(p, z, f + rng.uniform(-noise_cpm, noise_cpm), 200.0, shaft_label=f"s{i}"))
    return out


def test_forward_model_matches_labtests_and_its_gradient_is_exact():
    x = np.arange(0.0, 1143.1, 25.0)
    ei = 25.0 * np.exp(1.4 * x / 1143.0)
    p = profile_from_points(x, ei, length_mm=1143.0, mass_kg=0.065, balance_point_mm=600.0, mapping="linear")
    ref = [z.cpm for z in zonal_frequencies(p, ZONES_MM, 0.2, 3000.0)]
    a, c = p.density_coefficients()
    model = ZonalModel(x / 1e3, a, c, [ZoneSetting(z, 200.0, 3000.0) for z in ZONES_MM])
    cpm, d_ei, d_k = model.evaluate(ei)
    np.testing.assert_allclose(cpm, ref, rtol=1e-6)
    i, h = 20, 1e-3
    up, down = ei.copy(), ei.copy()
    up[i] *= 1 + h
    down[i] *= 1 - h
    fd = (model.evaluate(up)[0] - model.evaluate(down)[0]) / (2 * ei[i] * h)
    np.testing.assert_allclose(d_ei[:, i], fd, rtol=1e-3, atol=1e-9)
    fd_k = (model.evaluate(ei, [3030.0] * 4)[0] - model.evaluate(ei, [2970.0] * 4)[0]) / 60.0
    np.testing.assert_allclose(d_k, fd_k, rtol=2e-3)


def test_constant_clamp_recovered_within_5_percent():
    result = calibrate_machine(_readings(lambda z: 2000.0), "constant")
    k = result.machine.clamp_stiffness_nm_per_rad(600.0)
    assert k == pytest.approx(2000.0, rel=0.05)
    band = result.clamp_stiffness_by_length[0]
    assert band["low_95"] < 2000.0 < band["high_95"]
    assert result.rms_residual_cpm < 1.0


def test_thesis_like_length_dependent_clamp_recovered_and_short_zone_error_cut():
    # A clamp whose stiffness rises linearly with the free length (thesis Fig. 8);
    # a rigid model then reads too stiff mostly on the short zones (Fig. 7).
    def law(z):
        return 1000.0 + 30.0 * (z - 381.0)

    result = calibrate_machine(_readings(law), "length")
    for row in result.clamp_stiffness_by_length:
        assert row["clamp_stiffness_nm_per_rad"] == pytest.approx(law(row["cantilever_mm"]), rel=0.05)
    rigid = {z.cantilever_mm: z for z in result.rigid_zone_errors}
    fitted = {z.cantilever_mm: z for z in result.fitted_zone_errors}
    assert rigid[381.0].mean_error_pct > 10.0
    assert rigid[991.0].mean_abs_error_pct < 1.5
    assert fitted[381.0].mean_abs_error_pct < 0.5
    assert fitted[991.0].mean_abs_error_pct <= rigid[991.0].mean_abs_error_pct + 0.1
    # A single constant spring cannot follow that law: it trades the long zones for the short.
    constant = calibrate_machine(_readings(law), "constant")
    assert constant.rms_residual_cpm > 5 * result.rms_residual_cpm
    d = result.to_dict()
    assert d["machine"]["clamp_model"] == "length" and len(d["readings"]) == 20


def test_diameter_law_needs_diameters_and_recovers_them():
    rng = np.random.default_rng(5)
    readings = []
    for i, p in enumerate(synthetic_library(6, seed=2)):
        diam = 14.0 + i * 0.5
        k = 3000.0 * np.exp(0.3 * (diam - 15.25))
        for z in ZONES_MM:
            f = zonal_frequencies(p, (z,), 0.2, k)[0].cpm + rng.uniform(-1, 1)
            readings.append(CalibrationReading(p, z, f, 200.0, clamp_diameter_mm=diam))
    result = calibrate_machine(readings, "diameter")
    assert result.machine.clamp_stiffness_nm_per_rad(700.0, 15.25) == pytest.approx(3000.0, rel=0.05)
    bare = [CalibrationReading(r.profile, r.cantilever_mm, r.measured_cpm) for r in readings]
    with pytest.raises(CalibrationError) as err:
        calibrate_machine(bare, "diameter")
    assert err.value.field == "clamp_diameter_mm" and err.value.row == 1


def test_bad_input_names_field_and_reading():
    p = synthetic_library(1)[0]
    with pytest.raises(CalibrationError) as err:
        calibrate_machine([CalibrationReading(p, 991.0, 250.0), CalibrationReading(p, 2000.0, 250.0)])
    assert err.value.field == "cantilever_mm" and err.value.row == 2
    with pytest.raises(CalibrationError) as err:
        calibrate_machine([CalibrationReading(p, 991.0, -1.0)])
    assert err.value.field == "measured_cpm"
    with pytest.raises(CalibrationError) as err:
        calibrate_machine([CalibrationReading(p, 991.0, 250.0)] * 3, "length")
    assert err.value.field == "cantilever_mm"
    with pytest.raises(CalibrationError) as err:
        calibrate_machine([CalibrationReading(p, 991.0, 250.0)], "stiff")
    assert err.value.field == "clamp_model"


def test_machine_model_round_trips_and_refuses_unreachable_length():
    m = MachineModel("length", (np.log(1e4), 0.3), 686.0)
    assert MachineModel.from_dict(m.to_dict()) == m
    assert MachineModel("rigid").clamp_stiffness_nm_per_rad(991.0) is None
    with pytest.raises(CalibrationError) as err:
        m.clamp_stiffness_nm_per_rad(300.0)
    assert err.value.field == "cantilever_mm"
    with pytest.raises(CalibrationError):
        MachineModel("constant", ())
