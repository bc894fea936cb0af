"""EI profile from frequencies: a regularised inverse of the zonal test (thesis 2.2).

What the data can determine
---------------------------
A zonal reading at cantilever length ``L`` depends on EI only over the free length
``0 <= x <= L``.  With the tip mass dominating, ``omega^2 ~ 1 / (M_eff * C(L))`` where the
tip compliance ``C(L) = int_0^L (L - x)^2 / EI(x) dx`` weights the stiffness most near
the clamp.  So each reading is one weighted average of ``1/EI`` over ``[0, L]``, and
readings at ``N`` lengths give ``N`` such averages: four zones are four numbers.  A second
tip mass at the same length adds almost nothing about EI (it changes ``M_eff``, not the
weights); it separates the shaft's own mass from its stiffness, which is known here.
Nothing beyond the longest cantilever is seen at all; there the profile is the prior's
extrapolation and its band says so.  Detail finer than the spacing of the lengths is
prior too.

Method
------
Unknowns: ``c = log EI`` at control points every ``spacing_mm`` from the tip to the butt;
EI is linear between them (``"linear"`` mapping).  Minimise

``sum ((f_model - f_measured) / sigma)^2 + alpha ||D2 c||^2 + eps ||c - c_0||^2``

with ``D2`` the second difference (a smoothness prior whose null space is a log-linear
taper, i.e. an exponential EI), by Gauss-Newton / trust region with the exact Jacobian of
:mod:`app.physics.fitting.forward`.  ``eps`` (1e-6) only keeps the problem regular when a
single length is given.  ``alpha`` by the discrepancy principle: the largest ``alpha``
(most regular profile, from 1e6 down in half-decades) with ``chi^2 <= n`` readings, the
expected misfit of pure noise, and, since the +-1 cpm reading error is bounded, every
reading reproduced within that bound.

Uncertainty: the Gauss-Newton posterior covariance ``C = (J^T J + alpha D2^T D2 + eps I)^-1``
of ``c`` (Gaussian noise ``sigma``, the smoothness prior with the chosen ``alpha``), and the
resolution ``diag(C J^T J)``: near 1 where the data fix ``log EI``, near 0 where the prior
does.  The check: the recovered profile run through the independent lab-test model
(:func:`app.physics.labtests.zonal_frequencies`) must reproduce the readings.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from app.physics.fitting.calibration import MachineModel
from app.physics.fitting.forward import ZonalModel, ZoneSetting
from app.physics.labtests import zonal_frequencies
from app.physics.profile import EIProfile, ProfileError, linear_density_coefficients
from app.physics.units import g_to_kg, mm_to_m

# +-1 cpm reading resolution taken as uniform noise: sigma = 1 / sqrt(3) cpm.
DEFAULT_SIGMA_CPM = 1.0 / math.sqrt(3.0)
_EPS_RIDGE = 1e-6
# Prior spread of d^2 ln EI / dx^2 (1/m^2) used for the band: 8 /m^2 is 0.02 per
# (50 mm)^2, the size of the bends of the taper families in physics-notes 1.
DEFAULT_CURVATURE_PRIOR_SD_PER_M2 = 8.0
_ALPHAS = 10.0 ** np.arange(6.0, -4.5, -0.5)
# Shortest free length a machine clamps (mm); shorter would leave the model a stub.
MIN_CANTILEVER_MM = 50.0
# Bounds on ln EI (N m^2): 0.01 to 1e5, far outside any shaft, so only nonsense data reach them.
_LOG_EI_BOUNDS = (math.log(1e-2), math.log(1e5))


class InverseError(ProfileError):
    """Input to the EI-from-frequencies fit that cannot be used."""


@dataclass(frozen=True)
class FrequencyReading:
    """One reading: free length (mm), tip mass (g) and the measured frequency (cpm)."""

    cantilever_mm: float
    measured_cpm: float
    tip_mass_g: float = 200.0


@dataclass(frozen=True, eq=False)
class InverseResult:
    """Recovered EI profile with its band and the reproduction check.

    Attributes
    ----------
    position_mm : ndarray
        Control points from the tip (mm).
    ei_nm2, ei_low_95_nm2, ei_high_95_nm2 : ndarray
        Estimate and pointwise 95 % band ``exp(c +- 1.96 sd)`` (N m^2).
    log_ei_std : ndarray
        Posterior standard deviation of ln EI (about the relative uncertainty).
    resolution : ndarray
        ``diag(C J^T J)`` in [0, 1]: the share of each point's estimate set by the data.
    observed_mask : ndarray of bool
        Points inside the longest free length (the data see them at all).
    alpha : float
        Regularisation weight chosen by the discrepancy principle.
    chi2 : float
        ``sum(((f_fit - f_measured) / sigma)^2)`` at the solution.
    fitted_cpm, check_cpm, measured_cpm : ndarray
        The fit's own model, the independent lab-test model on the recovered profile,
        and the readings (cpm).
    profile : EIProfile
        The recovered profile (linear mapping), usable by every other model.
    clamp_log_k_std : ndarray or None
        sd of ln k per reading carried into the band (None: the clamp taken as exact).
    """

    position_mm: np.ndarray
    ei_nm2: np.ndarray
    ei_low_95_nm2: np.ndarray
    ei_high_95_nm2: np.ndarray
    log_ei_std: np.ndarray
    resolution: np.ndarray
    observed_mask: np.ndarray
    alpha: float
    chi2: float
    sigma_cpm: float
    readings: tuple
    fitted_cpm: np.ndarray
    check_cpm: np.ndarray
    measured_cpm: np.ndarray
    discrepancy_met: bool
    profile: EIProfile
    clamp_log_k_std: np.ndarray | None = None

    @property
    def max_check_error_cpm(self) -> float:
        """Largest ``|check - measured|`` (cpm): how well the profile reproduces the readings."""
        return float(np.max(np.abs(self.check_cpm - self.measured_cpm)))

    def to_dict(self) -> dict:
        def fl(a):
            return [float(v) for v in a]

        return {
            "position_mm": fl(self.position_mm),
            "ei_nm2": fl(self.ei_nm2),
            "ei_low_95_nm2": fl(self.ei_low_95_nm2),
            "ei_high_95_nm2": fl(self.ei_high_95_nm2),
            "log_ei_std": fl(self.log_ei_std),
            "resolution": fl(self.resolution),
            "observed": [bool(v) for v in self.observed_mask],
            "alpha": float(self.alpha),
            "chi2": float(self.chi2),
            "sigma_cpm": float(self.sigma_cpm),
            "discrepancy_met": bool(self.discrepancy_met),
            "clamp_log_k_std": None if self.clamp_log_k_std is None else fl(self.clamp_log_k_std),
            "max_check_error_cpm": self.max_check_error_cpm,
            "readings": [
                {"cantilever_mm": float(r.cantilever_mm), "tip_mass_g": float(r.tip_mass_g),
                 "measured_cpm": float(m), "fitted_cpm": float(f), "check_cpm": float(c)}
                for r, m, f, c in zip(self.readings, self.measured_cpm, self.fitted_cpm, self.check_cpm, strict=True)
            ],
            "profile": self.profile.to_dict(),
        }


def _check_inputs(readings, length_mm, mass_kg, balance_point_mm, sigma_cpm, spacing_mm):
    readings = tuple(readings)
    if not readings:
        raise InverseError("readings", "at least one frequency reading is needed")
    for name, v in (("length_mm", length_mm), ("mass_kg", mass_kg), ("sigma_cpm", sigma_cpm),
                    ("spacing_mm", spacing_mm)):
        if not (isinstance(v, numbers.Real) and math.isfinite(v) and v > 0):
            raise InverseError(name, f"must be a finite number > 0, got {v!r}")
    if balance_point_mm is not None and not (length_mm / 3 <= balance_point_mm <= 2 * length_mm / 3):
        raise InverseError("balance_point_mm", f"must lie within [{length_mm / 3:.1f}, {2 * length_mm / 3:.1f}] mm")
    for i, r in enumerate(readings, start=1):
        for name in ("cantilever_mm", "measured_cpm", "tip_mass_g"):
            v = getattr(r, name)
            allow_zero = name == "tip_mass_g"
            if not (isinstance(v, numbers.Real) and math.isfinite(v)) or v < 0 or (v == 0 and not allow_zero):
                raise InverseError(name, f"must be a finite number {'>=' if allow_zero else '>'} 0, got {v!r}", i)
        if r.cantilever_mm > length_mm:
            raise InverseError("cantilever_mm", f"{r.cantilever_mm:g} mm is longer than the shaft ({length_mm:g} mm)", i)
        if r.cantilever_mm < MIN_CANTILEVER_MM:
            raise InverseError("cantilever_mm", f"must be at least {MIN_CANTILEVER_MM:g} mm, got {r.cantilever_mm:g}", i)
    return readings


def _second_difference(n: int) -> np.ndarray:
    d = np.zeros((max(n - 2, 0), n))
    for i in range(n - 2):
        d[i, i: i + 3] = (1.0, -2.0, 1.0)
    return d


def estimate_profile(readings, *, length_mm: float, mass_kg: float, balance_point_mm: float | None = None,
                     machine: MachineModel | None = None, clamp_diameter_mm: float | None = None,
                     sigma_cpm: float = DEFAULT_SIGMA_CPM, spacing_mm: float = 50.0,
                     alpha: float | None = None,
                     curvature_prior_sd_per_m2: float = DEFAULT_CURVATURE_PRIOR_SD_PER_M2,
                     noise_bound_cpm: float | None = 1.0, clamp_log_k_std=None) -> InverseResult:
    """Estimate a smooth EI profile from zonal frequencies, mass and length.

    Parameters
    ----------
    readings : sequence of FrequencyReading
        Measured frequencies (cpm) at free lengths (mm) with tip masses (g).
    length_mm, mass_kg : float
        Shaft length (mm) and mass (kg).
    balance_point_mm : float, optional
        Balance point from the tip (mm); None assumes uniform mass (thesis 2.1.3).
    machine : MachineModel, optional
        The lab's calibrated machine (clamp law); rigid if None.
    clamp_diameter_mm : float, optional
        Shaft diameter at the clamp (mm), for a diameter clamp law.
    sigma_cpm : float
        Reading noise, one standard deviation (cpm); +-1 cpm uniform by default.
    spacing_mm : float
        Control-point spacing (mm).
    alpha : float, optional
        Fixed regularisation weight; None chooses it by the discrepancy principle.
    curvature_prior_sd_per_m2 : float
        Prior spread of ``d^2 ln EI / dx^2`` (1/m^2) for the uncertainty band.
    noise_bound_cpm : float or None
        Known bound of the reading error (cpm), +-1 cpm by default; the chosen profile
        must reproduce every reading within it.  None: chi^2 only.
    clamp_log_k_std : float or sequence of float, optional
        Standard deviation of ln k of the machine's clamp (from its calibration), one
        value or one per reading.  The band then also carries the clamp's uncertainty:
        ``k_i = k_hat_i exp(s_i delta)`` with ``delta ~ N(0, 1)`` shared by all readings
        (one calibration), marginalised in the linearised posterior.

    Returns
    -------
    InverseResult

    Raises
    ------
    InverseError
        Naming the field (and 1-based reading) on bad input.
    """
    readings = _check_inputs(readings, length_mm, mass_kg, balance_point_mm, sigma_cpm, spacing_mm)
    machine = machine or MachineModel("rigid")
    x_mm = np.arange(0.0, length_mm + 1e-9, spacing_mm)
    if length_mm - x_mm[-1] > 1e-6:
        x_mm = np.append(x_mm, length_mm)
    if balance_point_mm is None:
        rho_a, rho_c = mass_kg / mm_to_m(length_mm), 0.0
    else:
        rho_a, rho_c = linear_density_coefficients(mm_to_m(length_mm), mass_kg, mm_to_m(balance_point_mm))
    settings = [
        ZoneSetting(r.cantilever_mm, r.tip_mass_g, machine.clamp_stiffness_nm_per_rad(r.cantilever_mm, clamp_diameter_mm))
        for r in readings
    ]
    model = ZonalModel(mm_to_m(x_mm), rho_a, rho_c, settings)
    meas = np.array([r.measured_cpm for r in readings])
    n, m = meas.size, x_mm.size
    d2 = _second_difference(m)
    c_ref = np.full(m, math.log(50.0))
    cache: dict = {}

    def forward(c):
        key = c.tobytes()
        if key not in cache:
            cache.clear()
            ei = np.exp(c)
            cpm, d_ei, _ = model.evaluate(ei)
            cache[key] = (cpm, d_ei * ei[None, :])
        return cache[key]

    def solve(a, c0):
        sa, se = math.sqrt(a), math.sqrt(_EPS_RIDGE)

        def fun(c):
            cpm, _ = forward(c)
            return np.concatenate([(cpm - meas) / sigma_cpm, sa * (d2 @ c), se * (c - c_ref)])

        def jac(c):
            _, j = forward(c)
            return np.vstack([j / sigma_cpm, sa * d2, se * np.eye(m)])

        c0 = np.clip(c0, _LOG_EI_BOUNDS[0] + 1e-9, _LOG_EI_BOUNDS[1] - 1e-9)
        fit = least_squares(fun, c0, jac=jac, bounds=_LOG_EI_BOUNDS, method="trf", x_scale=1.0, xtol=1e-10,
                            ftol=1e-10, max_nfev=100)
        chi2 = float(np.sum(fit.fun[:n] ** 2))
        return fit.x, chi2

    def max_resid(c):
        return float(np.max(np.abs(forward(c)[0] - meas)))

    # A flat profile scaled to the longest reading is a start inside the basin.
    c = _start(model, meas, m)
    if alpha is not None:
        if not (math.isfinite(alpha) and alpha > 0):
            raise InverseError("alpha", f"must be a finite number > 0, got {alpha!r}")
        c, chi2 = solve(alpha, c)
        chosen, met = float(alpha), _consistent(chi2, max_resid(c), n, noise_bound_cpm)
    else:
        chosen, met, chi2 = None, False, math.inf
        for a in _ALPHAS:
            c_try, chi2_try = solve(a, c)
            c = c_try
            if _consistent(chi2_try, max_resid(c_try), n, noise_bound_cpm):
                chosen, chi2, met = float(a), chi2_try, True
                break
            chosen, chi2 = float(a), chi2_try
    c_best = c
    if not np.isfinite(chi2):
        raise InverseError("readings", "no EI profile reproduces these readings")
    cpm_fit, j = forward(c_best)
    jw = j / sigma_cpm
    jtj = jw.T @ jw
    # The band's prior is the stated physical one unless the fit's own is looser: a
    # discrepancy-chosen alpha can be huge (the data are met by a plain taper), which
    # says nothing about how curved a real shaft may be.
    alpha_band = min(chosen, 1.0 / (curvature_prior_sd_per_m2 * (spacing_mm / 1e3) ** 2) ** 2)
    h = jtj + alpha_band * d2.T @ d2 + _EPS_RIDGE * np.eye(m)
    log_k_sd = _clamp_spread(clamp_log_k_std, settings)
    if np.any(log_k_sd > 0):
        _, _, dcpm_dk = model.evaluate(np.exp(c_best))
        ks = np.array([0.0 if st.clamp_stiffness_nm_per_rad is None else st.clamp_stiffness_nm_per_rad for st in settings])
        j_delta = dcpm_dk * ks * log_k_sd / sigma_cpm
        full = np.zeros((m + 1, m + 1))
        full[:m, :m] = h
        full[:m, m] = full[m, :m] = jw.T @ j_delta
        full[m, m] = j_delta @ j_delta + 1.0
        cov = np.linalg.inv(full)[:m, :m]
    else:
        cov = np.linalg.inv(h)
    # Capped at 10 (a factor e^20 band), which only unmeasured ends of nonsense data reach.
    sd = np.minimum(np.sqrt(np.clip(np.diag(cov), 0.0, None)), 10.0)
    resolution = np.clip(np.diag(cov @ jtj), 0.0, 1.0)
    ei = np.exp(c_best)
    profile = EIProfile(x_mm, ei, length_mm, mass_kg, balance_point_mm, "linear")
    check = np.array([
        zonal_frequencies(profile, (r.cantilever_mm,), g_to_kg(r.tip_mass_g), s.clamp_stiffness_nm_per_rad)[0].cpm
        for r, s in zip(readings, settings, strict=True)
    ])
    longest = max(r.cantilever_mm for r in readings)
    return InverseResult(
        position_mm=x_mm, ei_nm2=ei, ei_low_95_nm2=np.exp(c_best - 1.96 * sd), ei_high_95_nm2=np.exp(c_best + 1.96 * sd),
        log_ei_std=sd, resolution=resolution, observed_mask=x_mm <= longest + 1e-9, alpha=chosen, chi2=chi2,
        sigma_cpm=float(sigma_cpm), readings=readings, fitted_cpm=cpm_fit, check_cpm=check, measured_cpm=meas,
        discrepancy_met=bool(met), profile=profile,
        clamp_log_k_std=None if clamp_log_k_std is None else log_k_sd,
    )


def _clamp_spread(clamp_log_k_std, settings) -> np.ndarray:
    """Per-reading sd of ln k (0 for rigid clamps), checked."""
    n = len(settings)
    if clamp_log_k_std is None:
        return np.zeros(n)
    sd = np.asarray(clamp_log_k_std, dtype=float)
    if sd.ndim == 0:
        sd = np.full(n, float(sd))
    if sd.shape != (n,) or not np.all(np.isfinite(sd)) or np.any(sd < 0):
        raise InverseError("clamp_log_k_std", f"needs one finite value >= 0, or {n} (one per reading)")
    rigid = np.array([st.clamp_stiffness_nm_per_rad is None for st in settings])
    sd[rigid] = 0.0
    return sd


def _consistent(chi2: float, max_residual_cpm: float, n: int, noise_bound_cpm: float | None) -> bool:
    """Discrepancy rule: misfit no larger than noise (chi^2 <= n) and, for bounded noise,
    every reading reproduced within the bound (a profile outside it cannot be the truth)."""
    return chi2 <= n and (noise_bound_cpm is None or max_residual_cpm <= noise_bound_cpm)


def _start(model: ZonalModel, meas: np.ndarray, m: int) -> np.ndarray:
    """ln EI of the uniform profile that best matches the readings in the mean.

    For uniform EI every frequency scales with sqrt(EI), so one evaluation fixes the level.
    """
    cpm, _, _ = model.evaluate(np.full(m, 50.0))
    ratio = float(np.mean(meas / cpm))
    log_ei = math.log(50.0) + 2.0 * math.log(max(ratio, 1e-12))
    return np.full(m, min(max(log_ei, _LOG_EI_BOUNDS[0]), _LOG_EI_BOUNDS[1]))
