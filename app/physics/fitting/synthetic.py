"""A family of synthetic tapered shafts with known EI profiles, for validation and benches.

Used by the fitting tests (inverse problem, matching) and ``bench/bench_matching.py``;
never by a service path.  Magnitudes follow physics-notes section 1: tip EI 20-40 N m^2,
butt 3-5 times the tip, mass 55-85 g, balance point 51-53 % of the length from the tip
(thesis Table 1).

``log EI(x) = log EI_tip + log(ratio) r(x) + a sin(pi x/L)``: a parallel tip section of
50-150 mm where the ramp ``r`` is 0, a taper ``r = u^p`` (``u`` from 0 at the end of the
parallel tip to 1 at the start of a parallel butt section 80-180 mm long) with ``p`` in
[0.6, 1.8] (low p: stiff early, a high kickpoint; high p: soft tip section), and a
mid-section bump ``a`` in [-0.15, 0.15]; sampled every 25 mm, linear mapping.
"""

from __future__ import annotations

import numpy as np

from app.physics.profile import EIProfile

SYNTHETIC_LENGTH_MM = 1143.0  # 45 in, an uncut driver shaft


def synthetic_log_ei(x_mm, length_mm, ei_tip_nm2, butt_ratio, taper_exponent, bump,
                     parallel_tip_mm=100.0, parallel_butt_mm=120.0):
    """The family's log EI (ln N m^2) at ``x_mm`` from the tip."""
    x = np.asarray(x_mm, dtype=float)
    u = np.clip((x - parallel_tip_mm) / (length_mm - parallel_butt_mm - parallel_tip_mm), 0.0, 1.0)
    s = np.clip(x / length_mm, 0.0, 1.0)
    return np.log(ei_tip_nm2) + np.log(butt_ratio) * u**taper_exponent + bump * np.sin(np.pi * s)


def synthetic_shaft(rng: np.random.Generator, length_mm: float = SYNTHETIC_LENGTH_MM,
                    spacing_mm: float = 25.0) -> EIProfile:
    """One random shaft of the family (linear mapping, linear mass with a balance point)."""
    ei_tip = rng.uniform(20.0, 40.0)
    ratio = rng.uniform(3.0, 5.0)
    p = rng.uniform(0.6, 1.8)
    bump = rng.uniform(-0.15, 0.15)
    tip_mm = rng.uniform(50.0, 150.0)
    butt_mm = rng.uniform(80.0, 180.0)
    x = np.arange(0.0, length_mm + 1e-9, spacing_mm)
    if x[-1] < length_mm:
        x = np.append(x, length_mm)
    ei = np.exp(synthetic_log_ei(x, length_mm, ei_tip, ratio, p, bump, tip_mm, butt_mm))
    mass_kg = rng.uniform(0.055, 0.085)
    balance_mm = rng.uniform(0.51, 0.53) * length_mm
    return EIProfile(x, ei, length_mm, mass_kg, balance_mm, "linear")


def synthetic_library(n: int, seed: int = 0, length_mm: float = SYNTHETIC_LENGTH_MM) -> list[EIProfile]:
    """``n`` shafts of the family from one seed."""
    rng = np.random.default_rng(seed)
    return [synthetic_shaft(rng, length_mm) for _ in range(n)]
