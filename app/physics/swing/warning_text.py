"""The swing model's warnings as a template with SI values, and their one text renderer.

A warning is a dict ``{"code", "template", "values"}``:

- ``template``: the wording, with ``{name}`` where a figure goes (literal braces doubled, as in
  :meth:`str.format`);
- ``values``: ``{name: {"value": <SI float>, "unit": "m", "quantity": "length" | "deflection"}}``; the
  quantity is the unit toggle's (``frontend/js/units.js``), which formats it in the page's units.

The API carries both: ``warnings`` (each :func:`render` ed in fitters' units, the text the CLI and
API clients read) and ``warning_details`` (the dicts, in the same order), so the page renders the
same wording in its own units (``frontend/js/warnings.js``).  Words that carry a sign ("longer",
"shorter", "higher", "lower") are in the template and the figures are magnitudes.
"""

from __future__ import annotations

import math

from app.physics import units

SYSTEMS = ("imperial", "si")

# Per quantity and system: unit label, factor from the SI value, decimals.  ``length`` and the SI
# columns are units.js's; the text keeps the contact height (``deflection``) in mm in fitters' units
# too, as it was written before it had a template (the page shows it in its impact-height field's
# unit, units.js's ``deflection``).
_FORMATS = {
    "length": {"imperial": ("in", 1.0 / units.M_PER_IN, 2), "si": ("mm", 1e3, 1)},
    "deflection": {"imperial": ("mm", 1e3, 0), "si": ("mm", 1e3, 1)},
}


def literal(text: str) -> str:
    """``text`` as template text that renders to itself (braces doubled)."""
    return text.replace("{", "{{").replace("}", "}}")


def value(si_value: float, quantity: str) -> dict:
    """One figure of a warning: ``si_value`` in metres, shown as ``quantity``."""
    if quantity not in _FORMATS:
        raise ValueError(f"unknown warning quantity {quantity!r}; known: {', '.join(_FORMATS)}")
    if not math.isfinite(si_value):
        raise ValueError(f"a warning's {quantity} is not finite: {si_value!r}")
    return {"value": float(si_value), "unit": "m", "quantity": quantity}


def warning(code: str, template: str, **values: dict) -> dict:
    """A warning dict; ``values`` made with :func:`value`."""
    return {"code": code, "template": template, "values": values}


def format_value(v: dict, system: str = "imperial") -> str:
    """One figure in ``system``'s unit, e.g. ``"1.00 in"`` / ``"25.4 mm"``."""
    label, factor, digits = _FORMATS[v["quantity"]][system]
    return f"{v['value'] * factor:,.{digits}f} {label}"


def render(detail: dict, system: str = "imperial") -> str:
    """The text of a warning in ``system`` (``imperial``: fitters' units, what ``warnings`` holds; ``si``)."""
    if system not in SYSTEMS:
        raise ValueError(f"unknown unit system {system!r}; known: {', '.join(SYSTEMS)}")
    return detail["template"].format_map({k: format_value(v, system) for k, v in detail["values"].items()})


def texts(d: dict, system: str = "imperial") -> list[str]:
    """The warnings of a result (a swing's ``golfer`` entry, a ranking's ``prediction``) in ``system``;
    the stored text where it carries no details (stored before they existed)."""
    text = list(d.get("warnings", []))
    details = d.get("warning_details")
    if not details or len(details) != len(text):
        return text
    return [render(x, system) for x in details]
