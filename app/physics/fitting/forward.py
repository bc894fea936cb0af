"""Zonal frequencies with exact gradients, for the fitting tools (thesis 2.2; physics-notes 2).

The lab-test model of :mod:`app.physics.labtests` answers "what does this profile read".
The inverse problems of :mod:`app.physics.fitting` also need "how does the reading move
when EI moves", hundreds of times per fit.  This module solves the same finite-element
problem (Hermite beam elements, eqs. 2.2-6 and 2.2-7, tip point mass, clamp rigid or a
pin plus a rotational spring) for EI given at grid nodes and interpolated linearly between
them, and returns the first-mode frequency with its exact derivative with respect to
every nodal EI and to the clamp stiffness (first-order eigenvalue perturbation:
``d lambda = z^T (dK - lambda dM) z`` for ``z^T M z = 1``; here only K depends on EI).

It is built on the public element functions of :mod:`app.physics.beam`; the tests check
it against :func:`app.physics.labtests.zonal_frequencies` on the same profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import cho_factor, cho_solve, eigh

from app.physics import beam
from app.physics.profile import ProfileError
from app.physics.units import CPM_PER_HZ, g_to_kg, mm_to_m

_MODE_TOL = 1e-11
_MAX_ITER = 300


@dataclass(frozen=True)
class ZoneSetting:
    """One frequency reading's machine setting.

    Attributes
    ----------
    cantilever_mm : float
        Free length from the tip to the clamp (mm).
    tip_mass_g : float
        Point mass at the tip (g): the machine's tip weight, or the club head.
    clamp_stiffness_nm_per_rad : float or None
        None for a rigid clamp; otherwise the clamp is a pin plus this rotational spring
        (N m/rad), the thesis's model of the Fujikura air clamp (2.2.2).
    """

    cantilever_mm: float
    tip_mass_g: float = 200.0
    clamp_stiffness_nm_per_rad: float | None = None

    def __post_init__(self):
        for name in ("cantilever_mm", "tip_mass_g"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0 or (name == "cantilever_mm" and v == 0):
                raise ProfileError(name, f"must be a finite number {'>' if name == 'cantilever_mm' else '>='} 0, got {v!r}")
            object.__setattr__(self, name, v)
        k = self.clamp_stiffness_nm_per_rad
        if k is not None:
            k = float(k)
            if not math.isfinite(k) or k <= 0:
                raise ProfileError("clamp_stiffness_nm_per_rad", f"must be a finite number > 0 or null, got {k!r}")
            object.__setattr__(self, "clamp_stiffness_nm_per_rad", k)


def interpolation_matrix(x_grid_m: np.ndarray, x_eval_m: np.ndarray) -> np.ndarray:
    """Matrix ``P`` with ``f(x_eval) = P @ f(x_grid)`` for piecewise-linear interpolation.

    Values beyond the grid ends are held at the end values (like the profile's
    ``"linear"`` mapping).  Shape ``(len(x_eval), len(x_grid))``.
    """
    xg = np.asarray(x_grid_m, dtype=float)
    xe = np.clip(np.asarray(x_eval_m, dtype=float), xg[0], xg[-1])
    lo = np.clip(np.searchsorted(xg, xe, side="right") - 1, 0, xg.size - 2)
    t = (xe - xg[lo]) / (xg[lo + 1] - xg[lo])
    p = np.zeros((xe.size, xg.size))
    rows = np.arange(xe.size)
    p[rows, lo] = 1.0 - t
    p[rows, lo + 1] += t
    return p


class _ZoneSystem:
    """Pre-assembled pieces of one zonal test for a fixed grid and density."""

    def __init__(self, x_grid_m, rho_a, rho_c, setting: ZoneSetting, max_element_m: float):
        length_m = mm_to_m(setting.cantilever_mm)
        nodes = beam.mesh_nodes(0.0, length_m, x_grid_m, max_element_m)
        mesh = beam.Mesh(nodes)
        le = mesh.le_m
        self.p_nodes = interpolation_matrix(x_grid_m, nodes)
        n_el = mesh.n_elements
        self.k_a = beam.element_stiffness(np.ones(n_el), le, np.zeros(n_el))
        self.k_b = beam.element_stiffness(np.zeros(n_el), le, np.ones(n_el))
        rho = rho_a + rho_c * nodes
        m_full = beam.assemble(beam.element_mass(rho[:-1], le, rho[1:]))
        m_full[0, 0] += g_to_kg(setting.tip_mass_g)
        self.rigid = setting.clamp_stiffness_nm_per_rad is None
        # Clamp node is the last one: drop its w (pin), and its theta too when rigid.
        self.theta_clamp = mesh.n_dof - 1
        dropped = [mesh.n_dof - 2, self.theta_clamp] if self.rigid else [mesh.n_dof - 2]
        self.keep = np.setdiff1d(np.arange(mesh.n_dof), dropped)
        self.m = m_full[np.ix_(self.keep, self.keep)]
        self.n_el = n_el
        self._last = None
        self.element_dofs = 2 * np.arange(n_el)[:, None] + np.arange(4)[None, :]

    def solve(self, ei_grid_nm2: np.ndarray, clamp_nm_per_rad: float | None):
        """Lowest eigenvalue (rad^2/s^2), d lambda / d EI_grid, d lambda / d k."""
        ei_nodes = self.p_nodes @ ei_grid_nm2
        ke = ei_nodes[:-1, None, None] * self.k_a + ei_nodes[1:, None, None] * self.k_b
        k_full = beam.assemble(ke)
        if not self.rigid:
            k_full[self.theta_clamp, self.theta_clamp] += clamp_nm_per_rad
        k = k_full[np.ix_(self.keep, self.keep)]
        lam, vec = self._lowest(k)
        z = np.zeros(2 * (self.n_el + 1))
        z[self.keep] = vec
        ze = z[self.element_dofs]
        qa = np.einsum("ei,eij,ej->e", ze, self.k_a, ze)
        qb = np.einsum("ei,eij,ej->e", ze, self.k_b, ze)
        d_nodes = np.zeros(self.n_el + 1)
        d_nodes[:-1] += qa
        d_nodes[1:] += qb
        d_k = 0.0 if self.rigid else float(z[self.theta_clamp] ** 2)
        return lam, d_nodes @ self.p_nodes, d_k

    def _lowest(self, k: np.ndarray):
        """Lowest eigenpair of ``K z = lambda M z``, ``z^T M z = 1``.

        Inverse iteration from the last solution (a fit moves EI a little between calls,
        so a few steps suffice); the first mode of a cantilever with a tip mass is well
        separated (``lambda_1 / lambda_2`` well under 1/10).  Falls back to a dense
        ``eigh`` if it does not settle.
        """
        factor = cho_factor(k, lower=True, check_finite=False)
        x = self._last
        if x is None:
            x = np.zeros(k.shape[0])
            x[0::2] = 1.0
        x = x / math.sqrt(x @ self.m @ x)
        for _ in range(_MAX_ITER):
            y = cho_solve(factor, self.m @ x, check_finite=False)
            y /= math.sqrt(y @ self.m @ y)
            if y[0] * x[0] < 0:
                y = -y
            done = np.max(np.abs(y - x)) < _MODE_TOL
            x = y
            if done:
                break
        else:
            lam, vec = eigh(k, self.m, driver="gvd", check_finite=False)
            self._last = vec[:, 0]
            return float(lam[0]), vec[:, 0]
        self._last = x
        return float(x @ k @ x), x


class ZonalModel:
    """First-mode zonal frequencies of a shaft whose EI is given at grid nodes.

    Parameters
    ----------
    x_grid_m : array_like
        Grid of EI nodes from the tip (m), strictly increasing; EI is linear between
        nodes and constant beyond the ends.
    rho_a_kg_per_m, rho_c_kg_per_m2 : float
        Mass per length ``rho(x) = a + c x`` (uniform for c = 0, thesis 2.1.3).
    settings : sequence of ZoneSetting
        The readings to model.  A setting's clamp stiffness is used unless a stiffness
        is passed to :meth:`evaluate`.
    max_element_m : float
        Largest element (m); 25 mm like the thesis.
    """

    def __init__(self, x_grid_m, rho_a_kg_per_m: float, rho_c_kg_per_m2: float, settings,
                 max_element_m: float = 0.025):
        self.x_grid_m = np.asarray(x_grid_m, dtype=float)
        if self.x_grid_m.ndim != 1 or self.x_grid_m.size < 2 or np.any(np.diff(self.x_grid_m) <= 0):
            raise ProfileError("x_grid_m", "needs at least 2 strictly increasing positions")
        self.settings = tuple(settings)
        if not self.settings:
            raise ProfileError("settings", "at least one frequency reading is needed")
        self._systems = [_ZoneSystem(self.x_grid_m, rho_a_kg_per_m, rho_c_kg_per_m2, s, max_element_m)
                         for s in self.settings]

    def evaluate(self, ei_grid_nm2, clamp_nm_per_rad=None):
        """Frequencies (cpm) and their gradients.

        Parameters
        ----------
        ei_grid_nm2 : array_like, shape (n_grid,)
            EI at the grid nodes (N m^2), > 0.
        clamp_nm_per_rad : sequence of (float or None), optional
            One clamp stiffness per setting (N m/rad), overriding the settings'.

        Returns
        -------
        cpm : ndarray, shape (n_settings,)
        dcpm_dei : ndarray, shape (n_settings, n_grid)
            d cpm / d EI_grid (cpm per N m^2).
        dcpm_dk : ndarray, shape (n_settings,)
            d cpm / d k (cpm per N m/rad); 0 for rigid clamps.
        """
        ei = np.asarray(ei_grid_nm2, dtype=float)
        n = len(self.settings)
        cpm = np.empty(n)
        d_ei = np.empty((n, ei.size))
        d_k = np.zeros(n)
        for i, (system, setting) in enumerate(zip(self._systems, self.settings, strict=True)):
            k = setting.clamp_stiffness_nm_per_rad if clamp_nm_per_rad is None else clamp_nm_per_rad[i]
            lam, dlam, dlam_k = system.solve(ei, k)
            omega = math.sqrt(lam)
            cpm[i] = CPM_PER_HZ * omega / (2.0 * math.pi)
            # d cpm / d lambda = cpm / (2 lambda).
            scale = cpm[i] / (2.0 * lam)
            d_ei[i] = scale * dlam
            d_k[i] = scale * dlam_k
        return cpm, d_ei, d_k
