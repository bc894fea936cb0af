"""Benchmark of the lab-test suite (issue 2).

Prints, measured side by side in this process:

* the median time of the full lab suite for one shaft (4 zones with a rigid clamp and with
  a spring clamp, buckling, static) with ShaftLab's solver (banded Cholesky + inverse
  iteration) and with a plain dense ``scipy.linalg.eigh`` (all eigenvalues) implementation
  of the same models, and their ratio;
* the time of ``run_lab_suite_batch`` on 1,000 shafts, and its ratio against looping the
  single-shaft call.

Targets (issue 2): single suite median < 5 ms; 1,000 shafts < 3 s.

Run: ``.venv/bin/python bench/bench_labtests.py [--repeats 200] [--batch 1000]``
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np
from scipy.linalg import eigh, solve

from app.physics import beam
from app.physics.labtests import LabSuiteConfig, run_lab_suite, run_lab_suite_batch, run_lab_suite_converged
from app.physics.profile import STANDARD_POSITIONS_MM, profile_from_points

CLAMP_K = 1e4


def sample_profile(scale=1.0, balance_point_mm=None):
    pos = np.array(STANDARD_POSITIONS_MM)
    u = (pos - 125.0) / 850.0
    ei = 29.0 * np.exp(np.log(3.5) * (0.6 * (3 * u**2 - 2 * u**3) + 0.4 * u)) * scale
    return profile_from_points(pos, ei, length_mm=1168.4, mass_kg=0.065, balance_point_mm=balance_point_mm)


def dense_suite(profile, config: LabSuiteConfig):
    """The same models, solved the plain way: dense matrices, all eigenvalues by eigh."""
    h = config.max_element_mm * 1e-3
    out = []
    for clamp in (None, config.clamp_stiffness_nm_per_rad):
        for z in config.cantilever_mm:
            mesh = beam.mesh_for(profile, 0.0, z * 1e-3, h)
            e1, e2, r1, r2 = beam.element_properties(profile, mesh)
            k = beam.assemble(beam.element_stiffness(e1, mesh.le_m, e2))
            m = beam.assemble(beam.element_mass(r1, mesh.le_m, r2))
            m[0, 0] += config.tip_mass_g * 1e-3
            n = mesh.n_dof
            if clamp is None:
                keep = np.arange(n - 2)
            else:
                k[n - 1, n - 1] += clamp
                keep = np.r_[np.arange(n - 2), n - 1]
            lam = eigh(k[np.ix_(keep, keep)], m[np.ix_(keep, keep)], eigvals_only=False)[0][0]
            out.append(math.sqrt(lam) / (2 * math.pi))
    mesh = beam.mesh_for(profile, 0.0, config.buckling_length_mm * 1e-3, h)
    e1, e2, _, _ = beam.element_properties(profile, mesh)
    km = beam.assemble(beam.element_stiffness(e1, mesh.le_m, e2))
    kg = beam.assemble(beam.element_geometric(np.ones(mesh.n_elements), mesh.le_m))
    keep = np.setdiff1d(np.arange(mesh.n_dof), [0, mesh.n_dof - 2])
    lam, z = eigh(km[np.ix_(keep, keep)], kg[np.ix_(keep, keep)])
    out.append(lam[0])
    mesh = beam.mesh_for(profile, 0.0, config.static_length_mm * 1e-3, h)
    e1, e2, _, _ = beam.element_properties(profile, mesh)
    ks = beam.assemble(beam.element_stiffness(e1, mesh.le_m, e2))[:-2, :-2]
    f = np.zeros(ks.shape[0])
    f[0] = config.static_load_n
    out.append(solve(ks, f, assume_a="pos")[0])
    return np.array(out)


def fast_figures(r):
    return np.array([z.frequency_hz for z in r.zonal + r.zonal_spring]
                    + [r.buckling.critical_load_n, r.static.tip_deflection_m])


def median_ms(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--batch", type=int, default=1000)
    args = ap.parse_args()

    print(f"load average before: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} (cores: {os.cpu_count()})")
    config = LabSuiteConfig(clamp_stiffness_nm_per_rad=CLAMP_K)
    profile = sample_profile()
    n_el = beam.mesh_for(profile, 0.0, 0.991, 0.025).n_elements
    print(f"mesh: {n_el} elements / {2 * (n_el + 1)} DOF for the 991 mm zone, 25 mm elements")

    fast = fast_figures(run_lab_suite(profile, config))
    dense = dense_suite(profile, config)
    print(f"agreement fast vs dense eigh: max relative difference {np.max(np.abs(fast / dense - 1)):.1e}")

    # Interleave the two so machine load hits both alike.
    fast_ms, dense_ms, refined_ms = [], [], []
    for _ in range(5):
        fast_ms.append(median_ms(lambda: run_lab_suite(profile, config), args.repeats // 5))
        dense_ms.append(median_ms(lambda: dense_suite(profile, config), args.repeats // 5))
        refined_ms.append(median_ms(lambda: run_lab_suite_converged(profile, config), args.repeats // 5))
    f_ms, d_ms, r_ms = statistics.median(fast_ms), statistics.median(dense_ms), statistics.median(refined_ms)
    _, mesh = run_lab_suite_converged(profile, config)
    print(f"single shaft, full suite (8 zonal + buckling + static), median of {args.repeats}:")
    print(f"  shaftlab (banded Cholesky + inverse iteration): {f_ms:7.3f} ms   target < 5 ms")
    print(f"  plain dense scipy.linalg.eigh (all eigenvalues): {d_ms:7.3f} ms")
    print(f"  ratio dense / shaftlab: {d_ms / f_ms:.1f}x")
    print(f"  with automatic refinement (meshes {mesh.element_mm} mm, change {mesh.rel_change[-1]:.1e}): "
          f"{r_ms:7.3f} ms, {r_ms / f_ms:.2f}x the fixed mesh")

    rng = np.random.default_rng(0)
    profiles = [sample_profile(rng.uniform(0.75, 1.3), rng.uniform(560, 640)) for _ in range(args.batch)]
    t0 = time.perf_counter()
    results = run_lab_suite_batch(profiles, config)
    t_batch = time.perf_counter() - t0
    n_loop = min(100, args.batch)
    t0 = time.perf_counter()
    for p in profiles[:n_loop]:
        run_lab_suite(p, config)
    t_loop = (time.perf_counter() - t0) * args.batch / n_loop
    check = max(float(np.max(np.abs(fast_figures(results[i]) / fast_figures(run_lab_suite(profiles[i], config)) - 1)))
                for i in (0, args.batch // 2, args.batch - 1))
    print(f"batch of {args.batch} shafts, full suite each:")
    print(f"  run_lab_suite_batch: {t_batch:7.3f} s   target < 3 s   ({t_batch / args.batch * 1e3:.3f} ms per shaft)")
    print(f"  looping run_lab_suite (timed on {n_loop}, scaled): {t_loop:7.3f} s")
    print(f"  ratio loop / batch: {t_loop / t_batch:.1f}x; batch vs single max relative difference {check:.1e}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
