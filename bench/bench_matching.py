"""Shaft matching on a 10,000-shaft library: query latency (issue 9).

Builds 10,000 synthetic tapered shafts (app.physics.fitting.synthetic), computes their
zonal frequencies and buckling kickpoints once with the lab-test batch model, samples
ln EI on the common grid, then times queries:

* profile ranking (weighted ln EI distance, top 10 with overlays and zone differences),
* frequency ranking, kickpoint ranking,
* side by side, the same profile distance computed shaft by shaft in a Python loop (on
  a slice of the library, scaled to 10,000), so the ratio holds under machine load.

Run: .venv/bin/python bench/bench_matching.py [--n 10000] [--queries 200]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from app.physics.fitting.matching import build_library, rank_library, zone_weights
from app.physics.fitting.synthetic import synthetic_library
from app.physics.labtests import run_lab_suite_batch


def _loop_distances(profiles, target, grid_mm, weights):
    """Reference: one shaft at a time, the same formula as profile_distances."""
    t_log = np.log(target.ei_at(grid_mm / 1e3))
    out = np.empty(len(profiles))
    for i, p in enumerate(profiles):
        inside = (grid_mm >= p.position_mm[0]) & (grid_mm <= p.position_mm[-1])
        d = np.log(p.ei_at(grid_mm[inside] / 1e3)) - t_log[inside]
        out[i] = np.sqrt(np.sum(weights[inside] * d * d) / np.sum(weights[inside]))
    return out


def _pct(a, q):
    return float(np.percentile(np.asarray(a) * 1e3, q))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--queries", type=int, default=200)
    ap.add_argument("--loop-slice", type=int, default=1000)
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    profiles = synthetic_library(args.n, seed=2026)
    t1 = time.perf_counter()
    suites = run_lab_suite_batch(profiles)
    t2 = time.perf_counter()
    zonal = np.array([[z.cpm for z in s.zonal] for s in suites])
    kick = np.array([s.buckling.max_deflection_from_tip_m * 1e3 for s in suites])
    library = build_library(profiles, ids=list(range(args.n)), zonal_cpm=zonal, kickpoint_mm=kick)
    t3 = time.perf_counter()
    print(f"library: {args.n} shafts; generate {t1 - t0:.2f} s, lab-test features {t2 - t1:.2f} s, "
          f"sample ln EI {t3 - t2:.2f} s; grid {library.grid_mm.size} points; load {os.getloadavg()[0]:.2f}")

    rng = np.random.default_rng(7)
    targets = rng.integers(0, args.n, size=args.queries)
    timings = {"profile": [], "profile_tip3": [], "frequency": [], "kickpoint": []}
    for q in targets:
        target = profiles[q]
        for name, kwargs in (("profile", {}), ("profile_tip3", {"tip_weight": 3.0}),
                             ("frequency", {"by": "frequency", "target_zonal_cpm": zonal[q]}),
                             ("kickpoint", {"by": "kickpoint", "target_kickpoint_mm": kick[q]})):
            s = time.perf_counter()
            matches = rank_library(library, target, top=10, exclude_ids=[int(q)], **kwargs)
            timings[name].append(time.perf_counter() - s)
            assert matches and matches[0].id != int(q)

    # Side by side: vectorised distances vs the per-shaft loop on the same slice.
    grid = library.grid_mm
    w = zone_weights(grid)
    sl = profiles[: args.loop_slice]
    sub = build_library(sl)
    loop_t, vec_t = [], []
    for q in targets[:10]:
        s = time.perf_counter()
        ref = _loop_distances(sl, profiles[q], grid, w)
        loop_t.append(time.perf_counter() - s)
        s = time.perf_counter()
        got = rank_library(sub, profiles[q], top=10)
        vec_t.append(time.perf_counter() - s)
        best = np.argsort(ref)[:10]
        assert [m.id for m in got] == [int(i) for i in best], "vectorised ranking differs from the loop"
    scale = args.n / args.loop_slice
    print(f"queries: {args.queries} per key, top 10 with overlays; load {os.getloadavg()[0]:.2f}")
    for name, t in timings.items():
        print(f"  {name:13s} p50 {_pct(t, 50):7.2f} ms   p95 {_pct(t, 95):7.2f} ms   max {_pct(t, 100):7.2f} ms")
    loop_ms = np.median(loop_t) * 1e3 * scale
    vec_ms = np.median(vec_t) * 1e3 * scale
    print(f"side by side on {args.loop_slice} shafts (scaled to {args.n}): per-shaft loop {loop_ms:.1f} ms, "
          f"vectorised {vec_ms:.1f} ms, ratio {loop_ms / vec_ms:.1f}x")
    p95 = _pct(timings["profile"], 95)
    print(f"target: profile query p95 < 200 ms on {args.n} shafts -> {'met' if p95 < 200 else 'NOT met'} ({p95:.1f} ms)")


if __name__ == "__main__":
    main()
