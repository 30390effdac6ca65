"""The mate table: per function its entities, arguments, DOF removed, math, units, alignment.

One Python table used by the mates (argument specs), by
``docs/gen_geometric3_figures.py`` (which writes the table of
``docs/geometric3.md``) and by the tests (which measure the DOF as a
Jacobian rank and compare with this table and with the doc).

DOF: the number of degrees of freedom of a free body carrying entity b
(entity a fixed) that the mate removes, counted from the math of the
documented semantics. Where the thesis (Tables 4.3-4.9) is right it is the
thesis value; the corrections are marked in ``thesis``.
"""
from __future__ import annotations

from dataclasses import dataclass

from .args import ArgSpec

__all__ = ["MateInfo", "MATES", "mate_info"]


@dataclass(frozen=True)
class MateInfo:
    """One row of the mate table.

    Attributes:
        function: the function name (thesis Appendix A, or the new mates).
        entity_a, entity_b: point, line, plane, cylinder or sphere.
        args: geometric arguments (after context, name, K, weight, priority).
        dof: DOF removed under the documented semantics.
        thesis: thesis table and its DOF value ("4.5: 3"), with a correction note.
        math: one line of math (the rows, ``s`` = alignment sign, ``sigma`` = side sign).
        units: units of the rows.
        alignment: what alignment / side do.
    """

    function: str
    entity_a: str
    entity_b: str
    args: tuple
    dof: int
    thesis: str
    math: str
    units: str
    alignment: str


def _p(n: str, h: str, req: bool = True) -> ArgSpec:
    return ArgSpec(n, "point", h, req)


def _d(n: str, h: str) -> ArgSpec:
    return ArgSpec(n, "direction", h)


ALIGN = ArgSpec("alignment", "alignment", "ALIGNED (0), ANTI_ALIGNED (1) or CLOSEST (2) [default CLOSEST]",
                False, 2)
SIDE = ArgSpec("side", "alignment", "ALIGNED (normal side), ANTI_ALIGNED (back side) or CLOSEST [default CLOSEST]",
               False, 2)
R_CYL = ArgSpec("r", "radius", "radius of the cylinder [m], > 0")
R_SPH = ArgSpec("r", "radius", "radius of the sphere [m], > 0")

LINE_A = (_p("point_a", "point on the line [m]"), _d("dir_a", "unit vector along the line"))
LINE_A1 = (_p("point_a", "point on one line [m]"), _d("dir_a", "unit vector along that line"))
LINE_B1 = (_p("point_b", "point on other line [m]"), _d("dir_b", "unit vector along that line"))
PLANE_A = (_p("point_a", "point on the plane [m]"), _d("dir_a", "unit normal vector of plane"))
PLANE_A1 = (_p("point_a", "point on one plane [m]"), _d("dir_a", "unit normal vector of that plane"))
PLANE_B = (_p("point_b", "point on the plane [m]"), _d("dir_b", "unit normal vector of plane"))
PLANE_B1 = (_p("point_b", "point on other plane [m]"), _d("dir_b", "unit normal vector of that plane"))
CYL_B = (_p("point_b", "point on center line [m]"), _d("dir_b", "unit vector along the center line"))


def _opt_points(specs: tuple) -> tuple:
    """Points of orientation-only mates: accepted (as in Appendix A) but not needed."""
    return tuple(ArgSpec(s.name, s.kind, s.help + " [optional, unused]", False) if s.kind == "point" else s
                 for s in specs)


_T = [
    MateInfo("Coincident_point_point", "point", "point",
             (_p("point_a", "first point [m]"), _p("point_b", "second point [m]")), 3, "4.5: 3",
             "p_a - p_b = 0", "m", "-"),
    MateInfo("Coincident_point_line", "point", "line",
             (_p("point_a", "the point [m]"), _p("point_b", "point on the line [m]"),
              _d("dir_b", "unit vector along the line")), 2, "4.5: 2",
             "u_i . (p_a - p_b) = 0, i = 1, 2 (u_1, u_2 perpendicular to w_b, turning with it)", "m", "-"),
    MateInfo("Coincident_point_plane", "point", "plane",
             (_p("point_a", "the point [m]"),) + PLANE_B, 1, "4.5: 1",
             "n_b . (p_a - p_b) = 0", "m", "-"),
    MateInfo("Coincident_line_line", "line", "line", LINE_A1 + LINE_B1 + (ALIGN,), 4, "4.5: 4",
             "g(s w_a, w_b) = 0; (p_b - p_a) - w_a (w_a . (p_b - p_a)) = 0", "1; m",
             "directions same (ALIGNED) or opposite (ANTI_ALIGNED); CLOSEST: as at activation"),
    MateInfo("Coincident_line_plane", "line", "plane", LINE_A + PLANE_B, 2, "4.5: 2",
             "n_b . (p_a - p_b) = 0; w_a . n_b = 0", "m; 1", "-"),
    MateInfo("Coincident_plane_plane", "plane", "plane", PLANE_A1 + PLANE_B1 + (ALIGN,), 3, "4.5: 3",
             "g(s n_a, n_b) = 0; n_a . (p_b - p_a) = 0", "1; m",
             "normals same way (ALIGNED) or face to face (ANTI_ALIGNED); CLOSEST: as at activation"),
    MateInfo("Concentric", "line", "line", LINE_A1 + LINE_B1 + (ALIGN,), 4, "4.6: 4",
             "g(s w_a, w_b) = 0; (p_b - p_a) - w_a (w_a . (p_b - p_a)) = 0", "1; m",
             "axes same (ALIGNED) or opposite (ANTI_ALIGNED) direction; CLOSEST: as at activation"),
    MateInfo("Perpendicular_line_line", "line", "line", _opt_points(LINE_A1 + LINE_B1), 1, "4.7: 1",
             "w_a . w_b = 0 (angle pi/2)", "1", "-"),
    MateInfo("Perpendicular_line_plane", "line", "plane", _opt_points(LINE_A + PLANE_B) + (ALIGN,), 2, "4.7: 2",
             "g(s w_a, n_b) = 0", "1",
             "line along the normal (ALIGNED) or against it (ANTI_ALIGNED); CLOSEST: as at activation"),
    MateInfo("Perpendicular_plane_plane", "plane", "plane", _opt_points(PLANE_A1 + PLANE_B1), 1, "4.7: 1",
             "n_a . n_b = 0 (angle pi/2)", "1", "-"),
    MateInfo("Parallel_line_line", "line", "line", _opt_points(LINE_A1 + LINE_B1) + (ALIGN,), 2, "4.8: 2",
             "g(s w_a, w_b) = 0", "1", "same (ALIGNED) or opposite (ANTI_ALIGNED); CLOSEST: as at activation"),
    MateInfo("Parallel_line_plane", "line", "plane", _opt_points(LINE_A + PLANE_B), 1, "4.8: 1",
             "w_a . n_b = 0", "1", "-"),
    MateInfo("Parallel_plane_plane", "plane", "plane", _opt_points(PLANE_A1 + PLANE_B1) + (ALIGN,), 2, "4.8: 2",
             "g(s n_a, n_b) = 0", "1",
             "normals same (ALIGNED) or opposite (ANTI_ALIGNED); CLOSEST: as at activation"),
    MateInfo("Tangent_line_cylinder", "line", "cylinder", LINE_A + CYL_B + (R_CYL, ALIGN), 3,
             "4.9: 2, corrected: a line along the face is parallel rows (2) + one distance (1)",
             "g(s w_a, w_b) = 0; |(p_a - p_b) - w_b (w_b . (p_a - p_b))| - r = 0", "1; m",
             "line direction vs axis as for Parallel; reached from inside or outside the cylinder"),
    MateInfo("Tangent_plane_cylinder", "plane", "cylinder", PLANE_A + CYL_B + (R_CYL, SIDE), 2,
             "4.9: 3, corrected (interfaces.md): 2",
             "n_a . w_b = 0; n_a . (p_b - p_a) - sigma r = 0", "1; m",
             "side: axis on the normal's side (ALIGNED), behind (ANTI_ALIGNED), CLOSEST: as at activation"),
    MateInfo("Tangent_line_sphere", "line", "sphere",
             LINE_A + (_p("center", "center point [m]"), R_SPH), 1,
             "4.9: 3, corrected (interfaces.md): 1",
             "|(c - p_a) - w_a (w_a . (c - p_a))| - r = 0", "m",
             "reached from inside (line through the sphere) or outside"),
    MateInfo("Tangent_plane_sphere", "plane", "sphere",
             PLANE_A + (_p("center", "center point [m]"), R_SPH, SIDE), 1,
             "4.9: 3, corrected (interfaces.md): 1",
             "n_a . (c - p_a) - sigma r = 0", "m",
             "side: center on the normal's side (ALIGNED), behind (ANTI_ALIGNED), CLOSEST: as at activation"),
    MateInfo("Distance_point_point", "point", "point",
             (_p("point_a", "first point [m]"), _p("point_b", "second point [m]"),
              ArgSpec("distance", "distance", "distance [m], > 0")), 1,
             "4.3: 3, corrected (interfaces.md): 1", "|p_a - p_b| - d = 0", "m", "-"),
    MateInfo("Distance_point_line", "point", "line",
             (_p("point_a", "the point [m]"), _p("point_b", "point on the line [m]"),
              _d("dir_b", "unit vector along the line"), ArgSpec("distance", "distance", "distance [m], > 0")), 1,
             "4.3: 3, corrected (interfaces.md): 1", "|(p_a - p_b) - w_b (w_b . (p_a - p_b))| - d = 0", "m", "-"),
    MateInfo("Distance_point_plane", "point", "plane",
             (_p("point_a", "the point [m]"),) + PLANE_B
             + (ArgSpec("distance", "offset", "distance [m], >= 0"), SIDE), 1,
             "4.3: 3, corrected (interfaces.md): 1", "n_b . (p_a - p_b) - sigma d = 0", "m",
             "side of the point: normal side (ALIGNED), back (ANTI_ALIGNED), CLOSEST: as at activation"),
    MateInfo("Distance_line_line", "line", "line",
             LINE_A1 + LINE_B1 + (ArgSpec("distance", "distance", "distance [m], > 0"), ALIGN), 3,
             "4.3: 4, corrected: parallel at distance d = parallel (2) + one distance (1)",
             "g(s w_a, w_b) = 0; |(p_b - p_a) - w_a (w_a . (p_b - p_a))| - d = 0", "1; m",
             "directions as for Parallel_line_line"),
    MateInfo("Distance_line_plane", "line", "plane",
             LINE_A + PLANE_B + (ArgSpec("distance", "offset", "distance [m], >= 0"), SIDE), 2, "4.3: 2",
             "w_a . n_b = 0; n_b . (p_a - p_b) - sigma d = 0", "1; m",
             "side of the line: normal side (ALIGNED), back (ANTI_ALIGNED), CLOSEST: as at activation"),
    MateInfo("Distance_plane_plane", "plane", "plane",
             PLANE_A1 + PLANE_B1 + (ArgSpec("distance", "offset", "distance [m], >= 0"), ALIGN, SIDE), 3, "4.3: 3",
             "g(s n_a, n_b) = 0; n_a . (p_b - p_a) - sigma d = 0", "1; m",
             "alignment: normals as for Parallel_plane_plane; side: plane b in front of (ALIGNED) or behind "
             "(ANTI_ALIGNED) plane a; CLOSEST: as at activation"),
    MateInfo("Angle_line_line", "line", "line",
             _opt_points(LINE_A1 + LINE_B1) + (ArgSpec("angle", "angle", "angle [rad], 0 < angle < pi"),), 1,
             "4.4: 1", "atan2(|w_a x w_b|, w_a . w_b) - theta = 0", "rad",
             "angle between the directed lines (theta and pi - theta are mirror images)"),
    MateInfo("Angle_line_plane", "line", "plane",
             _opt_points(LINE_A + PLANE_B) + (ArgSpec("angle", "angle", "angle [rad], 0 < |angle| < pi/2"),), 1,
             "4.4: 1", "atan2(w_a . n_b, |w_a x n_b|) - theta = 0", "rad",
             "signed: > 0 when the line points to the normal's side"),
    MateInfo("Angle_plane_plane", "plane", "plane",
             _opt_points(PLANE_A1 + PLANE_B1) + (ArgSpec("angle", "angle", "angle [rad], 0 < angle < pi"),), 1,
             "4.4: 1", "atan2(|n_a x n_b|, n_a . n_b) - theta = 0", "rad", "angle between the normals"),
]

#: function name -> MateInfo, in thesis order (17) then the new mates (9)
MATES: dict[str, MateInfo] = {m.function: m for m in _T}


def mate_info(function: str) -> MateInfo:
    """The table row of ``function``."""
    return MATES[function]
