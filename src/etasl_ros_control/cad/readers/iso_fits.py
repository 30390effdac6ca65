"""ISO 286 fit names of a hole and a shaft from their modelled diameters.

A STEP model carries one size per cylinder, not a tolerance zone, so the
fit is named by containment: the ISO 286-2 preferred hole-basis fits
(ISO 286-1 tables through :mod:`pressfit`) whose hole zone holds the
hole's diameter and whose shaft zone holds the shaft's, at the nominal
size the hole was drawn at (hole basis: an H hole is never below
nominal, so the nominal is the hole's diameter rounded down to 1, 0.5 or
0.1 mm, the first that names a fit). One pair of sizes can lie in more
than one zone (20.000 / 19.990 mm is both H7/g6 and H7/h6); every match
is reported, loosest first. Sizes over 500 mm or pairs in no preferred
zone get no name, and the caller says so.

Units: mm.
"""
from __future__ import annotations

import dataclasses
import math

__all__ = ["PREFERRED_FITS", "IsoFit", "iso_fits", "iso_fit_text"]

# ISO 286-2 preferred hole-basis fits, loosest first (running -> force fits).
PREFERRED_FITS = ("H11/c11", "H9/d9", "H8/f7", "H7/g6", "H7/h6", "H7/k6", "H7/n6", "H7/p6", "H7/s6", "H7/u6")
MAX_NOMINAL_MM = 500.0          # pressfit's (and this table's) range: sizes over 0 up to 500 mm
_NOMINAL_STEPS_MM = (1.0, 0.5, 0.1)
_EPS_MM = 1e-6                  # a size on a zone limit is inside (the CAD writes them exactly)


@dataclasses.dataclass(frozen=True)
class IsoFit:
    """One ISO 286 fit that holds a hole/shaft pair.

    Attributes:
        designation: e.g. ``H7/g6``.
        nominal_mm: nominal size [mm].
        kind: ``clearance``, ``transition`` or ``interference`` (of the zones, not of the pair).
        hole_limits_mm, shaft_limits_mm: (min, max) size of each zone [mm].
    """

    designation: str
    nominal_mm: float
    kind: str
    hole_limits_mm: tuple[float, float]
    shaft_limits_mm: tuple[float, float]


def _inside(d: float, limits: tuple[float, float]) -> bool:
    return limits[0] - _EPS_MM <= d <= limits[1] + _EPS_MM


def iso_fits(d_hole_mm: float, d_shaft_mm: float) -> list[IsoFit]:
    """The preferred ISO 286 fits whose zones hold ``d_hole_mm`` and ``d_shaft_mm``, loosest first.

    Returns an empty list for non-finite or non-positive sizes, sizes over 500 mm, or a
    pair in no preferred zone.
    """
    from pressfit import fit

    if not (math.isfinite(d_hole_mm) and math.isfinite(d_shaft_mm)) or min(d_hole_mm, d_shaft_mm) <= 0:
        return []
    tried = set()
    for step in _NOMINAL_STEPS_MM:
        nominal = round(math.floor((d_hole_mm + _EPS_MM) / step) * step, 6)
        if nominal in tried or not 0 < nominal <= MAX_NOMINAL_MM:
            continue
        tried.add(nominal)
        found = []
        for designation in PREFERRED_FITS:
            f = fit(designation, nominal)
            if _inside(d_hole_mm, f.hole_limits_mm) and _inside(d_shaft_mm, f.shaft_limits_mm):
                found.append(IsoFit(designation, nominal, f.kind, f.hole_limits_mm, f.shaft_limits_mm))
        if found:
            return found
    return []


def iso_fit_text(d_hole_mm: float, d_shaft_mm: float) -> str:
    """``ISO 286 H7/g6 or H7/h6 at 20 mm`` or ``no ISO 286 preferred fit``."""
    fits = iso_fits(d_hole_mm, d_shaft_mm)
    if not fits:
        return "no ISO 286 preferred fit"
    return f"ISO 286 {' or '.join(f.designation for f in fits)} at {fits[0].nominal_mm:g} mm"
