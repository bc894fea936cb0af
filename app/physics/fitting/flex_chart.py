"""The documented cpm flex chart (``data/flex_chart.json``) and its convention.

A flex label only means something with the chart's convention: machine, free length,
tip mass and how other lengths are brought to it (physics-notes 3).  The chart is data;
this module reads it and labels frequencies against it.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from app.physics.profile import ProfileError
from app.physics.units import MM_PER_IN

CHART_PATH = Path(__file__).resolve().parent / "data" / "flex_chart.json"


@dataclass(frozen=True)
class FlexChart:
    """Flex bands in cpm with the convention they were drawn for.

    Attributes
    ----------
    name : str
    free_length_mm : float
        Free length (tip to clamp) the bands are drawn for (mm).
    tip_mass_g : float
        Tip mass the bands are drawn for (g).
    clamp_from_butt_mm : float
        Where the machine clamps, measured from the butt (mm).
    length_slope_cpm_per_in : float
        cpm added to a reading per inch its free length exceeds the chart's (the
        correction to the chart's length).
    bands : tuple of (flex, min_cpm or None, max_cpm or None)
        Half-open ``[min, max)``, in increasing cpm.
    document : dict
        The whole JSON (title, convention notes, derivation) for display.
    """

    name: str
    free_length_mm: float
    tip_mass_g: float
    clamp_from_butt_mm: float
    length_slope_cpm_per_in: float
    bands: tuple
    document: dict

    def chart_equivalent_cpm(self, cpm: float, free_length_mm: float) -> float:
        """A reading at ``free_length_mm`` brought to the chart's free length (cpm)."""
        return float(cpm + self.length_slope_cpm_per_in * (free_length_mm - self.free_length_mm) / MM_PER_IN)

    def label(self, chart_cpm: float) -> str:
        """Flex label of a chart-equivalent frequency."""
        if not math.isfinite(chart_cpm):
            raise ProfileError("cpm", f"must be finite, got {chart_cpm!r}")
        for flex, lo, hi in self.bands:
            if (lo is None or chart_cpm >= lo) and (hi is None or chart_cpm < hi):
                return flex
        raise ProfileError("cpm", f"{chart_cpm:g} cpm is outside every band of {self.name}")

    def to_dict(self) -> dict:
        return self.document


@lru_cache(maxsize=4)
def load_chart(path: str | None = None) -> FlexChart:
    """Read a chart file (the project's chart by default)."""
    doc = json.loads(Path(path or CHART_PATH).read_text(encoding="utf-8"))
    conv = doc["convention"]
    bands = tuple((b["flex"], b["min_cpm"], b["max_cpm"]) for b in doc["bands"])
    for (_, _, hi), (_, lo, _) in zip(bands[:-1], bands[1:], strict=True):
        if hi != lo:
            raise ProfileError("bands", f"chart bands must be contiguous ({hi} then {lo})")
    return FlexChart(doc["name"], float(conv["free_length_mm"]), float(conv["tip_mass_g"]),
                     float(conv["clamp_from_butt_mm"]), float(conv["length_slope_cpm_per_in"]), bands, doc)
