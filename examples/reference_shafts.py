"""Write the reference shafts of ``examples/`` (one per club family) and their manifest.

Each shaft is the shape of ``sample_profile.csv`` (positions stretched to the shaft's length),
its EI scaled so that it reads 255 cpm, the middle of the S band of the project's flex chart
(``app/physics/fitting/data/flex_chart.json``: 200 g tip mass, 991 mm free length, clamp 127 mm
from the butt, 9.5 cpm per inch of free length).  A shaft shorter than 991 mm + 127 mm is read at
its length minus 127 mm and brought to the chart's length with the chart's slope.  The frequency
of a clamped beam scales as the square root of its EI, so one scale hits the target exactly.

Run ``.venv/bin/python examples/reference_shafts.py`` to rewrite them; the golfer presets
(``app/physics/data/golfers.json``) are fitted on these shafts, so refit the presets after
changing one (``app.physics.swing.golfer.refit_presets``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TARGET_CHART_CPM = 255.0
SAMPLE_LENGTH_MM = 45.0 * 25.4

# family: (file, clubs, shaft length in, mass g, what it stands for)
FAMILIES = {
    "driver": ("reference_driver_s.csv", ["driver"], 45.0, 65.0, "graphite driver shaft, S"),
    "fairway": ("reference_fairway_s.csv", ["3-wood", "5-wood"], 43.0, 72.0, "graphite fairway-wood shaft, S"),
    "hybrid": ("reference_hybrid_s.csv", ["hybrid"], 40.5, 85.0, "graphite hybrid shaft, S"),
    "iron": ("reference_iron_s.csv", ["3-iron", "4-iron", "5-iron", "6-iron", "7-iron", "8-iron", "9-iron"],
             39.0, 120.0, "steel iron shaft, S, butt-trimmed to each iron's length"),
    "wedge": ("reference_wedge_s.csv", ["pw"], 36.0, 125.0, "steel wedge shaft, S"),
}


def chart_reading(profile) -> tuple[float, float, float]:
    """(free length mm, raw cpm, chart-equivalent cpm) of a shaft on the project's flex chart."""
    from app.physics.fitting.flex_chart import load_chart
    from app.physics.labtests import zonal_frequencies

    chart = load_chart()
    free_mm = min(chart.free_length_mm, profile.length_mm - chart.clamp_from_butt_mm)
    (z,) = zonal_frequencies(profile, [free_mm], tip_mass_kg=chart.tip_mass_g * 1e-3)
    cpm = z.frequency_hz * 60.0
    return free_mm, cpm, chart.chart_equivalent_cpm(cpm, free_mm)


def main() -> None:
    import csv

    from app.commands.analyze import read_profile_csv
    from app.physics.fitting.flex_chart import load_chart
    from app.physics.profile import EIProfile

    pos, ei, *_ = read_profile_csv(str(HERE / "sample_profile.csv"))
    pos, ei = np.asarray(pos), np.asarray(ei)
    chart = load_chart()
    manifest = {"about": __doc__.strip().splitlines()[0],
                "flex_chart": chart.name, "target_chart_cpm": TARGET_CHART_CPM, "shafts": {}}
    for family, (name, clubs, length_in, mass_g, what) in FAMILIES.items():
        length_mm = length_in * 25.4
        x = np.round(pos * length_mm / SAMPLE_LENGTH_MM, 1)
        shape = EIProfile(x, ei, length_mm, mass_g * 1e-3)
        free_mm, _, chart_cpm = chart_reading(shape)
        raw_target = TARGET_CHART_CPM - (chart_cpm - chart_reading(shape)[1])
        scale = (raw_target / chart_reading(shape)[1]) ** 2
        ei_s = np.round(ei * scale, 2)
        prof = EIProfile(x, ei_s, length_mm, mass_g * 1e-3)
        free_mm, cpm, chart_cpm = chart_reading(prof)
        with open(HERE / name, "w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["position_mm", "ei_nm2"])
            w.writerows([[f"{a:g}", f"{b:g}"] for a, b in zip(x, ei_s, strict=True)])
        manifest["shafts"][family] = {
            "file": name, "clubs": clubs, "length_in": length_in, "mass_g": mass_g, "flex": chart.label(chart_cpm),
            "what": what, "ei_scale_of_sample": round(float(scale), 4), "free_length_mm": free_mm,
            "reading_cpm": round(cpm, 1), "chart_equivalent_cpm": round(chart_cpm, 1)}
        print(f"{family:8s} {name:26s} {length_in:5.1f} in {mass_g:5.0f} g  scale {scale:.3f}  "
              f"{cpm:6.1f} cpm at {free_mm:.0f} mm -> chart {chart_cpm:6.1f} ({chart.label(chart_cpm)})")
    (HERE / "reference_shafts.json").write_text(json.dumps(manifest, indent=2) + "\n")


if __name__ == "__main__":
    main()
