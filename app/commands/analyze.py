"""``shaftlab analyze PROFILE.csv``: predict the lab tests from an EI profile (issue 2).

PROFILE.csv has the header ``position_mm,ei_nm2`` and one row per measurement, positions
from the tip.  Prints a table, or with ``--json`` exactly one JSON object
(:meth:`app.physics.labtests.LabSuiteResult.to_dict`).  Bad input exits with status 2 and
one line naming the problem, the row (1-based data row; the header is row 0) and column.

The test lengths are the thesis standard fitted to the shaft (issue 13,
:func:`app.physics.lab_standards.fit_standard`): a 37.5 in iron gets the zones that fit its free
length, a buckling span and a static cantilever of its length; the table's first lines (and
``standard`` in the JSON) say which lengths were used and why.
"""

from __future__ import annotations

import argparse
import math
import re

from app.commands._common import fail, print_json
from app.physics.lab_defaults import DEFAULT_TIP_MASS_G

HEADER = ("position_mm", "ei_nm2")

class CsvInputError(ValueError):
    """A problem in the profile CSV at ``row`` (1-based data row, header = 0) and ``column``."""

    def __init__(self, message: str, row: int | None = None, column: str | None = None):
        self.row, self.column, self.message = row, column, message
        where = ", ".join(x for x in (f"row {row}" if row is not None else "", f"column {column}" if column else "") if x)
        super().__init__(f"{where}: {message}" if where else message)


def read_profile_csv(path: str) -> tuple[list[float], list[float], list[int], list[float] | None]:
    """Read an EI-profile CSV with the upload's parser (:func:`app.shafts.csv.parse_ei_csv`: header
    ``position_mm,ei_nm2``, also ``position_in``/``position_m`` and ``ei_lbf_in2``, ``,`` or ``;``,
    and an optional mass-per-length column ``mass_g_per_in``/``mass_g_per_mm``/``mass_kg_per_m``).

    Returns
    -------
    position_mm, ei_nm2 : list of float
    rows : list of int
        The CSV data row of each point (blank lines are skipped but keep their number).
    mass_g_per_in : list of float or None
        The mass per length at each point, g/in; None without a mass column.

    Raises
    ------
    CsvInputError
        Unreadable file, wrong header, a cell that is not a number, a wrong cell count.
    """
    from app.core.errors import InputError
    from app.shafts.csv import parse_ei_csv

    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise CsvInputError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        parsed = parse_ei_csv(data, max_rows=CLI_MAX_ROWS)
    except InputError as exc:
        raise CsvInputError(exc.msg, row=exc.row, column=exc.column) from None
    return parsed.position_mm, parsed.ei_nm2, parsed.rows, parsed.mass_g_per_in


# A file on the fitter's own disk: no upload limit, only a bound against a runaway file.
CLI_MAX_ROWS = 1_000_000


class ProfileArgsError(ValueError):
    """A profile CSV or profile option that cannot be used; ``str(exc)`` is the CLI's one error line."""


_PROFILE_OPTION_OF_FIELD = {"mass_kg": "--mass-g", "length_mm": "--length-in",
                            "balance_point_mm": "--balance-point-in", "mapping": "--mapping"}


def profile_from_args(args: argparse.Namespace, default_mass_g: float = 65.0):
    """Build the :class:`~app.physics.profile.EIProfile` of ``args.profile`` and the profile options.

    Used by every command that takes a PROFILE.csv (``analyze``, ``swing``): ``--mass-g``,
    ``--length-in``, ``--mapping`` and, where the command offers it, ``--balance-point-in``.
    A file with a mass-per-length column is swung and analysed with that table; without
    ``--mass-g`` (None) its mass is the table's over the length, otherwise the two must agree within
    1 %.  Without a table, ``--mass-g`` None takes ``default_mass_g``.

    Raises
    ------
    ProfileArgsError
        With one line naming the option, or the file's row and column, and the reason.
    """
    from app.physics.profile import ProfileError, profile_from_points, table_mass_kg
    from app.physics.units import g_per_in_to_kg_per_m, g_to_kg, in_to_m

    for option, value in (("--mass-g", args.mass_g), ("--length-in", args.length_in)):
        if value is not None and (not math.isfinite(value) or value <= 0):
            raise ProfileArgsError(f"{option}: must be a finite number > 0, got {value:g}")
    try:
        positions, eis, rows, mass_g_per_in = read_profile_csv(args.profile)
    except CsvInputError as exc:
        raise ProfileArgsError(f"{args.profile}: {exc}") from None
    length_mm = in_to_m(args.length_in) * 1e3
    rho = None if mass_g_per_in is None else [float(g_per_in_to_kg_per_m(v)) for v in mass_g_per_in]
    if args.mass_g is not None:
        mass_kg = g_to_kg(args.mass_g)
    elif rho is not None:
        mass_kg = table_mass_kg(positions, rho, length_mm)
        if not mass_kg > 0:
            raise ProfileArgsError(f"{args.profile}: the mass per length weighs nothing over the shaft")
    else:
        mass_kg = g_to_kg(default_mass_g)
    balance_point_in = getattr(args, "balance_point_in", None)
    try:
        return profile_from_points(
            positions, eis, length_mm=length_mm, mass_kg=mass_kg,
            balance_point_mm=None if balance_point_in is None else in_to_m(balance_point_in) * 1e3,
            mapping=args.mapping, mass_position_mm=None if rho is None else positions, mass_per_length_kg_per_m=rho)
    except ProfileError as exc:
        if exc.field in ("mass_position_mm", "mass_per_length_kg_per_m"):
            where = "" if exc.row is None else f"row {rows[exc.row - 1]}, "
            message = f"{args.profile}: {where}the mass-per-length column: {exc.reason}"
        elif exc.row is not None and exc.field in HEADER:
            message = f"{args.profile}: row {rows[exc.row - 1]}, column {exc.field}: {exc.reason}"
        elif exc.field == "position_mm":
            message = f"{args.profile}: {exc.reason}"
        else:
            message = f"{_PROFILE_OPTION_OF_FIELD.get(exc.field, exc.field)}: {exc.reason}"
        raise ProfileArgsError(message) from None


# Physics field names -> the option that set them, for one-line errors.
_OPTION_OF_FIELD = {
    "mass_kg": "--mass-g",
    "length_mm": "--length-in",
    "tip_mass_g": "--tip-mass-g",
    "tip_mass_offset_mm": "--tip-mass-offset-mm",
    "tip_rotary_inertia_kg_m2": "--tip-rotary-inertia-kg-m2",
    "clamp_stiffness_nm_per_rad": "--clamp-stiffness-nm-per-rad",
    "mapping": "--mapping",
    "max_element_mm": "--max-element-mm",
    "clamp_from_butt_mm": "--clamp-from-butt-mm",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze",
        help="predict zonal frequencies, buckling and static kickpoints from an EI profile CSV",
        description="Predict the lab tests (thesis ch. 2) from PROFILE.csv (header position_mm,ei_nm2; "
        "positions from the tip).",
    )
    p.add_argument("profile", metavar="PROFILE.csv", help="EI profile, header position_mm,ei_nm2")
    p.add_argument("--mass-g", type=float, default=None,
                   help="shaft mass in g (default: the file's mass-per-length column over the length, else 65)")
    p.add_argument("--length-in", type=float, default=46.0, help="shaft length in inches (default 46)")
    p.add_argument("--balance-point-in", type=float, default=None,
                   help="shaft balance point from the tip, in (as the upload's balance_point_in; default: the "
                        "profile's own, uniform mass per length)")
    p.add_argument("--units", choices=("imperial", "si"), default="imperial",
                   help="lengths in the table: imperial (in, lbf: a fitter's units, default) or si (mm, N); "
                        "--json is always SI with units in the names")
    p.add_argument("--tip-mass-g", type=float, default=DEFAULT_TIP_MASS_G,
                   help=f"zonal-test tip weight in g (default {DEFAULT_TIP_MASS_G:g})")
    p.add_argument("--tip-mass-offset-mm", type=float, default=0.0, metavar="E",
                   help="the tip weight's centre of mass E mm beyond the shaft tip, along the axis (default 0: "
                        "a point mass at the tip)")
    p.add_argument("--tip-rotary-inertia-kg-m2", type=float, default=0.0, metavar="J",
                   help="the tip weight's rotary inertia about its centre of mass, bending axis, in kg m^2 "
                        "(default 0)")
    p.add_argument(
        "--clamp-stiffness-nm-per-rad",
        type=float,
        default=None,
        metavar="K",
        help="also report zonal frequencies with a pin + rotational-spring clamp of K N m/rad",
    )
    p.add_argument("--mapping", choices=("regions", "linear"), default="regions",
                   help="EI between measurements: Table 3 regions (default) or linear")
    p.add_argument("--max-element-mm", type=float, default=25.0,
                   help="largest finite element in mm (default 25, the thesis mesh)")
    p.add_argument("--fixed-mesh", action="store_true",
                   help="solve on the --max-element-mm mesh only; by default the mesh is refined until a "
                        "2x coarser one agrees within 1e-4 on every figure")
    p.add_argument("--clamp-from-butt-mm", type=float, default=0.0,
                   help="where the frequency machine clamps, from the butt: zones longer than the shaft length "
                        "minus this are dropped or scaled (default 0, the thesis's lengths from the tip)")
    p.add_argument("--zone-rule", choices=("drop", "scale"), default="drop",
                   help="zones longer than the free length: drop them (default) or scale all zones to fit")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(func=run)


# "952.5 mm" inside the physics module's rule text, reworded in inches for --units imperial.
_MM_IN_TEXT = re.compile(r"(\d+(?:\.\d+)?) mm\b")


def _length(mm: float, units: str, digits_in: int = 2, digits_mm: int = 1) -> str:
    """``mm`` in the table's unit system: inches (``--units imperial``) or millimetres."""
    from app.physics.units import MM_PER_IN

    return f"{mm / MM_PER_IN:.{digits_in}f} in" if units == "imperial" else f"{mm:.{digits_mm}f} mm"


def _force(n: float, units: str) -> str:
    from app.physics.units import N_PER_LBF

    return f"{n / N_PER_LBF:.2f} lbf" if units == "imperial" else f"{n:.1f} N"


def _standard_lines(fitted, units: str = "imperial") -> list[str]:
    c = fitted.config
    zones = ", ".join(_length(z, units, 1, 0).split()[0] for z in c.cantilever_mm) + (
        " in" if units == "imperial" else " mm")
    lines = [f"Standard {fitted.standard.name!r} fitted to a {_length(fitted.shaft_length_mm, units)} shaft "
             f"(free length {_length(fitted.free_length_mm, units)}): zones {zones}, "
             f"buckling span {_length(c.buckling_length_mm, units)}, static cantilever {_length(c.static_length_mm, units)}"]
    for a in fitted.adaptations:
        used = "" if a.used_mm is None else f" -> {_length(a.used_mm, units)}:"
        # The rule's text is the physics module's, in mm: the API and the UI word it the same way.
        given = _length(a.standard_mm, units) if units == "imperial" else f"{a.standard_mm:g} mm"
        rule = a.rule if units == "si" else _MM_IN_TEXT.sub(lambda m: _length(float(m[1]), units), a.rule)
        lines.append(f"  {a.quantity} {given}{used} {rule}")
    return lines + [""]


def _table(result, mesh=None, fitted=None, units: str = "imperial") -> str:
    lines = [] if fitted is None else _standard_lines(fitted, units)
    spring = result.zonal_spring
    head = f"{'zone':>5} {'cantilever':>11} {'rigid clamp':>12}"
    if spring is not None:
        head += f" {'spring clamp':>13}"
    c = result.config
    offset = _length(c.tip_mass_offset_mm, units, 2) if units == "imperial" else f"{c.tip_mass_offset_mm:g} mm"
    lines += [f"Zonal frequencies (tip weight {c.tip_mass_g:g} g, centre of mass {offset} "
              f"beyond the tip, rotary inertia {c.tip_rotary_inertia_kg_m2:g} kg m^2)", head,
              f"{'':>5} {'in' if units == 'imperial' else 'mm':>11} {'cpm':>12}" + (f" {'cpm':>13}" if spring is not None else "")]
    for i, z in enumerate(result.zonal):
        length = _length(z.cantilever_mm, units, 1, 0).split()[0]
        row = f"{i + 1:>5} {length:>11} {z.cpm:>12.1f}"
        if spring is not None:
            row += f" {spring[i].cpm:>13.1f}"
        lines.append(row)
    if spring is not None:
        lines.append(f"  spring clamp: {result.config.clamp_stiffness_nm_per_rad:g} N m/rad")
    b, s = result.buckling, result.static
    lines += [
        "",
        f"Buckling kickpoint ({_length(b.length_m * 1e3, units)} pinned-pinned column)",
        f"  critical load        {_force(b.critical_load_n, units):>12}",
        f"  peak from tip        {_length(b.max_deflection_from_tip_m * 1e3, units):>12}",
        "",
        f"Static kickpoint ({_length(s.length_m * 1e3, units)} cantilever, {_force(s.load_n, units)} at the tip)",
        f"  tip deflection       {_length(s.tip_deflection_m * 1e3, units):>12}",
        f"  furthest from chord  {_length(s.max_deflection_from_tip_m * 1e3, units):>12} from tip, "
        f"offset {_length(s.max_chord_offset_m * 1e3, units, 3, 2)}",
    ]
    if mesh is not None:
        sizes = " -> ".join(f"{h:g}" for h in mesh.element_mm)
        change = f"{mesh.rel_change[-1]:.1e}" if mesh.rel_change else "n/a"
        verdict = "converged" if mesh.converged else f"NOT converged (rtol {mesh.rtol:g})"
        lines += ["", f"Mesh: elements {sizes} mm; last change {change}; {verdict}"]
    else:
        lines += ["", f"Mesh: fixed, elements up to {result.config.max_element_mm:g} mm"]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from app.physics.lab_standards import MachineStandard, fit_standard
    from app.physics.labtests import run_lab_suite, run_lab_suite_converged
    from app.physics.profile import ProfileError

    try:
        profile = profile_from_args(args)
    except ProfileArgsError as exc:
        return fail(str(exc))
    try:
        standard = MachineStandard(tip_mass_g=args.tip_mass_g, tip_mass_offset_mm=args.tip_mass_offset_mm,
                                   tip_rotary_inertia_kg_m2=args.tip_rotary_inertia_kg_m2,
                                   clamp_from_butt_mm=args.clamp_from_butt_mm, zone_rule=args.zone_rule)
        fitted = fit_standard(standard, profile.length_mm)
        config = replace(fitted.config, clamp_stiffness_nm_per_rad=args.clamp_stiffness_nm_per_rad,
                         max_element_mm=args.max_element_mm)
        if args.fixed_mesh:
            result, mesh = run_lab_suite(profile, config), None
        else:
            result, mesh = run_lab_suite_converged(profile, config)
    except ProfileError as exc:
        if exc.field == "position_mm" and exc.row is None:
            return fail(f"{args.profile}: {exc.reason}")
        return fail(f"{_OPTION_OF_FIELD.get(exc.field, exc.field)}: {exc.reason}")
    if args.json:
        out = result.to_dict()
        out["standard"] = fitted.to_dict()
        if mesh is not None:
            out["mesh"] = mesh.to_dict()
        print_json(out)
    else:
        print(_table(result, mesh, fitted, args.units))
    return 0
