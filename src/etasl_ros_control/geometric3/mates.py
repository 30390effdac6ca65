"""CAD-mate constraints (thesis Appendix A, plus the Distance and Angle mates).

Every function takes keyword arguments only, as in the thesis's Lua::

    Concentric(context=ctx, name="peg_axis", K=4, weight=1, priority=2,
               point_a=p_hole, dir_a=z_hole, point_b=p_peg, dir_b=z_peg)

Common arguments: ``context`` (TaskContext), ``name`` (label, optional),
``K`` [1/s] (optional), ``weight`` (default 1), ``priority`` (1 hard, 2
soft; default 2). Optional pass-through arguments, forwarded unchanged to
``ctx.constraint`` for every row the mate adds: ``controller``
(``proportional`` | ``proportional_saturated`` | ``time_optimal``; default
the solver's), ``max_velocity`` and ``max_acceleration`` (caps of the
saturated / time-optimal laws, in the rows' unit per s and per s^2: m/s for
position rows, 1/s for the unitless alignment rows). Any other argument
raises TaskDefinitionError. Geometric arguments: points [m] and unit directions as
Vector expressions, all in one common frame; ``r``, ``distance`` [m];
``angle`` [rad]; ``alignment`` / ``side`` as ALIGNED 0, ANTI_ALIGNED 1,
CLOSEST 2 (CLOSEST is decided once, from the configuration when the
constraint's group is activated, and then held). See ``args.py`` for how
points and directions are checked.

Formulations (``g(u, v)`` = :func:`~.helpers.alignment_error`, the Gibbs
vector (u x v)/(1 + u . v) of the rotation from u to v, zero only at v = u):

* direction alignment (parallel, coincident/concentric axes, normals):
  ``g(s w_a, w_b)``, 3 rows of rank 2, single attractor for the chosen
  sign ``s``, no rank loss at the solution or at 90 degrees;
* "perpendicular" / "in the plane" directions: one dot product, whose
  gradient is largest exactly at the solution;
* positions: projections (rank 2) or signed distances (rank 1), never a
  squared norm; a norm is used only where the target is > 0 (distances,
  radii), away from its undefined gradient at 0;
* angles: ``atan2`` forms, differentiable away from 0 and pi, which are the
  Parallel mates and are rejected here.

Each function returns a :class:`Mate` record with the rows it added.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

from ..exceptions import TaskDefinitionError
from ..expressions import Scalar, Vector, abs_, conditional, cross, dot, norm, normalized, vector
from ..task.context import TaskContext
from .args import ALIGNED, ANTI_ALIGNED, PASS_THROUGH, parse_arguments
from .helpers import _ANTIPODE_EPS, alignment_error, angle_line_line, angle_line_plane, perpendicular_part
from .table import MATES, MateInfo

__all__ = ["Mate", "MIRRORED"] + list(MATES)


@dataclass
class Mate:
    """What a mate function added to the context.

    Attributes:
        function: the mate function's name.
        name: label (the rows are named ``<name>.<part>[i]``).
        dof: DOF removed (from the mate table).
        rows: indices into ``context.rows``.
        latches: the CLOSEST decisions (Scalar parameters, +-1 once the group is active).
    """

    function: str
    name: str
    dof: int
    rows: range
    latches: list[Scalar] = field(default_factory=list)


class _Builder:
    """Adds a mate's constraints with the common arguments; prefixes errors with the function name."""

    def __init__(self, info: MateInfo, a: dict[str, Any]):
        self.info = info
        self.a = a
        self.ctx: TaskContext = a["context"]
        self.latches: list[Scalar] = []

    def add(self, part: str, expr: Any, target: Any = None) -> None:
        a = self.a
        try:
            self.ctx.constraint(name=f"{a['name']}.{part}", expr=expr, target=target, K=a["K"],
                                weight=a["weight"], priority=a["priority"],
                                **{k: a[k] for k in PASS_THROUGH})
        except TaskDefinitionError as e:
            raise TaskDefinitionError(f"{self.info.function}: {e}") from e

    def sign(self, code: int, closest: Scalar) -> Any:
        """+1 (ALIGNED), -1 (ANTI_ALIGNED) or the latched sign of ``closest`` (CLOSEST)."""
        if code == ALIGNED:
            return 1.0
        if code == ANTI_ALIGNED:
            return -1.0
        s = self.ctx.latch(closest, mode="sign")
        self.latches.append(s)
        return s

    def transported_basis(self, w: Vector) -> tuple[Vector, Vector]:
        """Two unit vectors perpendicular to the unit direction ``w`` that turn with it.

        ``w0`` and a perpendicular ``u0`` are latched when the group is
        activated (the choice of ``u0`` there is made once, not per cycle);
        afterwards ``u0`` and ``w0 x u0`` are carried along by the shortest
        rotation from ``w0`` to ``w``: R x = x + c x x + c x (c x x) / (1 + w0 . w),
        c = w0 x w. Smooth everywhere except at w = -w0 (a half turn of the line).
        """
        ctx = self.ctx
        pick = conditional(0.6 - abs_(Scalar(w.sx[0])), Vector([1.0, 0.0, 0.0]), Vector([0.0, 1.0, 0.0]))
        u = normalized(cross(w, pick))
        w0 = vector(*[ctx.latch(Scalar(w.sx[i]), mode="value") for i in range(3)])
        u0 = vector(*[ctx.latch(Scalar(u.sx[i]), mode="value") for i in range(3)])
        v0 = cross(w0, u0)
        c = cross(w0, w)
        k = 1.0 / (1.0 + _ANTIPODE_EPS + dot(w0, w))

        def transport(x: Vector) -> Vector:
            return x + cross(c, x) + cross(c, cross(c, x)) * k
        return transport(u0), transport(v0)

    def align(self, u: Vector, v: Vector, code: int, part: str = "align") -> None:
        """Rows g(s u, v) = 0: v along s u."""
        s = self.sign(code, dot(u, v))
        self.add(part, alignment_error(u * s, v))


def _mate(build: Callable[[_Builder, dict[str, Any]], None]) -> Callable[..., Mate]:
    info = MATES[build.__name__]

    def mate(*args: Any, **kwargs: Any) -> Mate:
        a = parse_arguments(info.function, args, kwargs, info.args)
        b = _Builder(info, a)
        start = len(b.ctx.rows)
        build(b, a)
        return Mate(info.function, a["name"], info.dof, range(start, len(b.ctx.rows)), b.latches)

    mate.__name__ = mate.__qualname__ = info.function
    mate.__doc__ = build.__doc__
    mate.info = info  # type: ignore[attr-defined]
    return mate


def _positive(fname: str, a: dict[str, Any], arg: str, instead: str) -> Scalar:
    s, val = a[arg]
    if val is not None and not val > 0:
        raise TaskDefinitionError(f"{fname}: argument '{arg}' [m] must be > 0, got {val} (the gradient of a "
                                  f"distance is undefined at 0); use {instead} for distance 0")
    return s


def _angle(fname: str, a: dict[str, Any], zero_mate: str, limit_mate: str, signed: bool) -> Scalar:
    """The angle argument; constant values must lie in (0, pi), or 0 < |angle| < pi/2 when ``signed``."""
    s, val = a["angle"]
    if val is None:
        return s
    rng = "0 < |angle| < pi/2" if signed else "0 < angle < pi"
    mag = abs(val) if signed else val
    limit = math.pi / 2 if signed else math.pi
    if mag <= 0:
        raise TaskDefinitionError(f"{fname}: argument 'angle' [rad] must satisfy {rng}, got {val} (the angle "
                                  f"row loses its gradient at 0); use {zero_mate} for angle 0")
    if mag >= limit:
        raise TaskDefinitionError(f"{fname}: argument 'angle' [rad] must satisfy {rng}, got {val}; use "
                                  f"{limit_mate} for angle {'+-pi/2' if signed else 'pi'}")
    return s


# Coincident ------------------------------------------------------------------
@_mate
def Coincident_point_point(b: _Builder, a: dict) -> None:
    """Two points coincide (spherical joint): p_a - p_b = 0.

    3 rows [m], rank 3: removes 3 DOF (thesis Table 4.5).
    Args: point_a, point_b (points [m]).
    """
    b.add("point", a["point_a"] - a["point_b"])


@_mate
def Coincident_point_line(b: _Builder, a: dict) -> None:
    """Point a on line b: u_i . (p_a - p_b) = 0, i = 1, 2, with u_1, u_2 perpendicular to w_b.

    2 rows [m] (the components of the offset across the line, not its
    norm, so the gradient is full at the solution): removes 2 DOF
    (Table 4.5). u_1, u_2 turn with the line (``_Builder.transported_basis``)
    so the rows stay 2 even when the line moves: the projection
    (p_a - p_b) - w_b (w_b . (p_a - p_b)) alone is 3 rows of rank 3 away
    from the solution when the line rotates.
    Args: point_a (the point), point_b, dir_b (the line).
    """
    u1, u2 = b.transported_basis(a["dir_b"])
    r = a["point_a"] - a["point_b"]
    b.add("line[0]", dot(u1, r))
    b.add("line[1]", dot(u2, r))


@_mate
def Coincident_point_plane(b: _Builder, a: dict) -> None:
    """Point a on plane b: signed distance n_b . (p_a - p_b) = 0 (not its absolute value).

    1 row [m]: removes 1 DOF (Table 4.5).
    Args: point_a (the point), point_b, dir_b (plane point and unit normal).
    """
    b.add("plane", dot(a["dir_b"], a["point_a"] - a["point_b"]))


@_mate
def Coincident_line_line(b: _Builder, a: dict) -> None:
    """Lines a and b coincide: directions aligned, p_b on line a.

    Rows g(s w_a, w_b) = 0 (3 rows, unitless, rank 2) and the part of
    p_b - p_a perpendicular to w_a = 0 (3 rows [m], rank 2): removes 4 DOF
    (Table 4.5). ``alignment`` (default CLOSEST) chooses s.
    """
    b.align(a["dir_a"], a["dir_b"], a["alignment"])
    b.add("line", perpendicular_part(a["point_b"] - a["point_a"], a["dir_a"]))


@_mate
def Coincident_line_plane(b: _Builder, a: dict) -> None:
    """Line a lies in plane b: n_b . (p_a - p_b) = 0 and w_a . n_b = 0.

    2 rows ([m], unitless): removes 2 DOF (Table 4.5).
    """
    b.add("plane", dot(a["dir_b"], a["point_a"] - a["point_b"]))
    b.add("direction", dot(a["dir_a"], a["dir_b"]))


@_mate
def Coincident_plane_plane(b: _Builder, a: dict) -> None:
    """Planes coincide: g(s n_a, n_b) = 0 and n_a . (p_b - p_a) = 0.

    3 + 1 rows of rank 2 + 1: removes 3 DOF (Table 4.5). ``alignment``:
    ALIGNED = normals the same way, ANTI_ALIGNED = face to face (SolidWorks),
    CLOSEST (default) = as at activation.
    """
    b.align(a["dir_a"], a["dir_b"], a["alignment"])
    b.add("plane", dot(a["dir_a"], a["point_b"] - a["point_a"]))


@_mate
def Concentric(b: _Builder, a: dict) -> None:
    """Center lines coincide (cylindrical joint), as Coincident_line_line.

    Rows g(s w_a, w_b) = 0 (rank 2) and the part of p_b - p_a perpendicular
    to w_a = 0 ([m], rank 2): removes 4 DOF (Table 4.6). ``alignment``
    (default CLOSEST) chooses whether the axes point the same way.
    """
    b.align(a["dir_a"], a["dir_b"], a["alignment"])
    b.add("axis", perpendicular_part(a["point_b"] - a["point_a"], a["dir_a"]))


# Perpendicular -----------------------------------------------------------------
@_mate
def Perpendicular_line_line(b: _Builder, a: dict) -> None:
    """Lines perpendicular: w_a . w_b = 0, i.e. angle pi/2 (the originals used pi/2 as "pi").

    1 row (unitless; d/dtheta = -1 at the solution): removes 1 DOF (Table 4.7).
    Points are accepted but not needed.
    """
    b.add("perpendicular", dot(a["dir_a"], a["dir_b"]))


@_mate
def Perpendicular_line_plane(b: _Builder, a: dict) -> None:
    """Line perpendicular to the plane: the line direction along the normal, g(s w_a, n_b) = 0.

    3 rows of rank 2: removes 2 DOF (Table 4.7). ``alignment`` (default
    CLOSEST): line direction along (ALIGNED) or against (ANTI_ALIGNED) the normal.
    """
    b.align(a["dir_a"], a["dir_b"], a["alignment"], "perpendicular")


@_mate
def Perpendicular_plane_plane(b: _Builder, a: dict) -> None:
    """Planes perpendicular: n_a . n_b = 0 (angle pi/2). 1 row: removes 1 DOF (Table 4.7)."""
    b.add("perpendicular", dot(a["dir_a"], a["dir_b"]))


# Parallel ----------------------------------------------------------------------
@_mate
def Parallel_line_line(b: _Builder, a: dict) -> None:
    """Lines parallel: g(s w_a, w_b) = 0. 3 rows of rank 2: removes 2 DOF (Table 4.8).

    ``alignment`` (default CLOSEST): same (ALIGNED) or opposite (ANTI_ALIGNED) direction.
    """
    b.align(a["dir_a"], a["dir_b"], a["alignment"], "parallel")


@_mate
def Parallel_line_plane(b: _Builder, a: dict) -> None:
    """Line parallel to the plane: w_a . n_b = 0. 1 row: removes 1 DOF (Table 4.8)."""
    b.add("parallel", dot(a["dir_a"], a["dir_b"]))


@_mate
def Parallel_plane_plane(b: _Builder, a: dict) -> None:
    """Planes parallel: g(s n_a, n_b) = 0. 3 rows of rank 2: removes 2 DOF (Table 4.8).

    ``alignment`` (default CLOSEST): normals the same way or opposite.
    """
    b.align(a["dir_a"], a["dir_b"], a["alignment"], "parallel")


# Tangent -------------------------------------------------------------------------
@_mate
def Tangent_line_cylinder(b: _Builder, a: dict) -> None:
    """Line a lies on the face of cylinder b (along a generator).

    Rows g(s w_a, w_b) = 0 (rank 2) and |part of p_a - p_b perpendicular to
    w_b| - r = 0 ([m]; the norm is differentiable there since r > 0):
    removes 3 DOF (the thesis's 2 in Table 4.9 matches neither reading: a
    line along the face removes 3, a skew line touching it 1). Reached from
    inside or outside the cylinder. ``alignment`` as for Parallel_line_line.
    """
    r, _ = a["r"]
    b.align(a["dir_a"], a["dir_b"], a["alignment"])
    b.add("radius", norm(perpendicular_part(a["point_a"] - a["point_b"], a["dir_b"])) - r)


@_mate
def Tangent_plane_cylinder(b: _Builder, a: dict) -> None:
    """Plane a touches cylinder b along a line: n_a . w_b = 0 and n_a . (p_b - p_a) = sigma r.

    2 rows (unitless, [m]): removes 2 DOF (Table 4.9 says 3; interfaces.md).
    ``side``: axis on the normal's side (ALIGNED, sigma = +1), behind
    (ANTI_ALIGNED) or where it is at activation (CLOSEST, default).
    """
    r, _ = a["r"]
    n = a["dir_a"]
    dist = dot(n, a["point_b"] - a["point_a"])
    b.add("parallel", dot(n, a["dir_b"]))
    b.add("radius", dist - b.sign(a["side"], dist) * r)


@_mate
def Tangent_line_sphere(b: _Builder, a: dict) -> None:
    """Line a touches sphere (center, r): |part of c - p_a perpendicular to w_a| - r = 0.

    1 row [m]: removes 1 DOF (Table 4.9 says 3; interfaces.md). Reached from
    inside (line through the sphere) or outside; the gradient is undefined
    only when the line passes exactly through the center.
    """
    r, _ = a["r"]
    b.add("radius", norm(perpendicular_part(a["center"] - a["point_a"], a["dir_a"])) - r)


@_mate
def Tangent_plane_sphere(b: _Builder, a: dict) -> None:
    """Plane a touches sphere (center, r): n_a . (c - p_a) = sigma r.

    1 row [m]: removes 1 DOF (Table 4.9 says 3; interfaces.md). ``side``:
    center on the normal's side (ALIGNED), behind (ANTI_ALIGNED) or as at
    activation (CLOSEST, default).
    """
    r, _ = a["r"]
    dist = dot(a["dir_a"], a["center"] - a["point_a"])
    b.add("radius", dist - b.sign(a["side"], dist) * r)


# Distance --------------------------------------------------------------------------
@_mate
def Distance_point_point(b: _Builder, a: dict) -> None:
    """|p_a - p_b| = d, d > 0 [m] (d = 0 is Coincident_point_point). 1 row: removes 1 DOF."""
    d = _positive(b.info.function, a, "distance", "Coincident_point_point")
    b.add("distance", norm(a["point_a"] - a["point_b"]) - d)


@_mate
def Distance_point_line(b: _Builder, a: dict) -> None:
    """Distance of point a from line b = d > 0 [m] (d = 0 is Coincident_point_line). 1 row: removes 1 DOF."""
    d = _positive(b.info.function, a, "distance", "Coincident_point_line")
    b.add("distance", norm(perpendicular_part(a["point_a"] - a["point_b"], a["dir_b"])) - d)


@_mate
def Distance_point_plane(b: _Builder, a: dict) -> None:
    """Signed distance n_b . (p_a - p_b) = sigma d, d >= 0 [m]. 1 row: removes 1 DOF.

    ``side``: point on the normal's side (ALIGNED), behind (ANTI_ALIGNED) or
    as at activation (CLOSEST, default).
    """
    d, _ = a["distance"]
    dist = dot(a["dir_b"], a["point_a"] - a["point_b"])
    b.add("distance", dist - b.sign(a["side"], dist) * d)


@_mate
def Distance_line_line(b: _Builder, a: dict) -> None:
    """Lines parallel at distance d > 0 [m] (SolidWorks): g(s w_a, w_b) = 0 and |p_b from line a| = d.

    Rows of rank 2 + 1: removes 3 DOF (no switch at parallel; the thesis's
    skew-line distance is discontinuous there). d = 0 is Coincident_line_line.
    """
    d = _positive(b.info.function, a, "distance", "Coincident_line_line (or Concentric)")
    b.align(a["dir_a"], a["dir_b"], a["alignment"])
    b.add("distance", norm(perpendicular_part(a["point_b"] - a["point_a"], a["dir_a"])) - d)


@_mate
def Distance_line_plane(b: _Builder, a: dict) -> None:
    """Line parallel to the plane at distance d >= 0 [m]: w_a . n_b = 0, n_b . (p_a - p_b) = sigma d.

    2 rows: removes 2 DOF (Table 4.3). ``side`` as for Distance_point_plane.
    """
    d, _ = a["distance"]
    dist = dot(a["dir_b"], a["point_a"] - a["point_b"])
    b.add("parallel", dot(a["dir_a"], a["dir_b"]))
    b.add("distance", dist - b.sign(a["side"], dist) * d)


@_mate
def Distance_plane_plane(b: _Builder, a: dict) -> None:
    """Planes parallel at distance d >= 0 [m]: g(s n_a, n_b) = 0, n_a . (p_b - p_a) = sigma d.

    Rows of rank 2 + 1: removes 3 DOF (Table 4.3). ``alignment``: normals;
    ``side``: plane b in front of (ALIGNED) or behind (ANTI_ALIGNED) plane a.
    """
    d, _ = a["distance"]
    dist = dot(a["dir_a"], a["point_b"] - a["point_a"])
    b.align(a["dir_a"], a["dir_b"], a["alignment"])
    b.add("distance", dist - b.sign(a["side"], dist) * d)


# Angle -----------------------------------------------------------------------------
@_mate
def Angle_line_line(b: _Builder, a: dict) -> None:
    """Angle between the line directions = theta, 0 < theta < pi [rad]: atan2(|w_a x w_b|, w_a . w_b) - theta.

    1 row [rad]: removes 1 DOF (Table 4.4). 0 and pi are Parallel_line_line.
    """
    th = _angle(b.info.function, a, "Parallel_line_line (alignment=ALIGNED)",
                "Parallel_line_line (alignment=ANTI_ALIGNED)", signed=False)
    b.add("angle", angle_line_line(a["dir_a"], a["dir_b"]) - th)


@_mate
def Angle_line_plane(b: _Builder, a: dict) -> None:
    """Angle between line and plane = theta, 0 < |theta| < pi/2 [rad]: atan2(w_a . n_b, |w_a x n_b|) - theta.

    Signed (> 0: the line points to the normal's side); the thesis's
    eq. 4.8 with its undefined variables fixed. 1 row [rad]: removes 1 DOF.
    0 is Parallel_line_plane, +-pi/2 Perpendicular_line_plane.
    """
    th = _angle(b.info.function, a, "Parallel_line_plane", "Perpendicular_line_plane", signed=True)
    b.add("angle", angle_line_plane(a["dir_a"], a["dir_b"]) - th)


@_mate
def Angle_plane_plane(b: _Builder, a: dict) -> None:
    """Angle between the normals = theta, 0 < theta < pi [rad]. 1 row [rad]: removes 1 DOF (Table 4.4).

    0 and pi are Parallel_plane_plane.
    """
    th = _angle(b.info.function, a, "Parallel_plane_plane (alignment=ALIGNED)",
                "Parallel_plane_plane (alignment=ANTI_ALIGNED)", signed=False)
    b.add("angle", angle_line_line(a["dir_a"], a["dir_b"]) - th)



# mirrored names (thesis 5.2: ``Coincident_line_point{}`` prints the usage) ---------------------
def _mirrored(wrong: str, right: str) -> Callable[..., Mate]:
    def mate(*args: Any, **kwargs: Any) -> Mate:
        from .args import usage
        raise TaskDefinitionError(f"{wrong} does not exist: use {right} (entity order as in its name)\n"
                                  + usage(right, MATES[right].args))
    mate.__name__ = mate.__qualname__ = wrong
    mate.__doc__ = f"Raises TaskDefinitionError pointing to :func:`{right}`."
    return mate


#: mirrored name -> the function to use
MIRRORED: dict[str, str] = {}
for _fn, _info in MATES.items():
    _kind, _, _rest = _fn.partition("_")
    if _rest and _info.entity_a != _info.entity_b and _rest.count("_") == 1:
        _x, _y = _rest.split("_")
        MIRRORED[f"{_kind}_{_y}_{_x}"] = _fn
for _wrong, _right in MIRRORED.items():
    globals()[_wrong] = _mirrored(_wrong, _right)
__all__ += list(MIRRORED)
