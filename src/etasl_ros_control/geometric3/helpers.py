"""Distance and angle helpers on points, lines and planes (thesis eqs. 4.1-4.9, corrected).

Entities, all in one common frame (e.g. the robot base):

* point ``p`` [m];
* line ``(q, w)``: a point ``q`` on it [m] and a unit direction ``w``;
* plane ``(q, n)``: a point ``q`` on it [m] and a unit normal ``n``.

Distances are in [m], angles in [rad]. Arguments are Vector expressions
(or 3 numbers). No helper switches formula at a threshold or returns a
constant (the originals returned 0 with a zero gradient, or switched at
1e-8). Where the exact quantity is itself discontinuous (the distance
between two infinite lines, a line and a plane, or two planes jumps where
they become parallel) the helper is a Tikhonov-regularised version that is
smooth, equals the exact value at parallel and within a relative 1e-6 of it
for angles above 1e-2 rad (``REG = 1e-10``; the transition is around 1e-5
rad). Mates never use those three: "parallel at distance d" is written as
parallel rows plus a point distance (see ``mates.py``).

Mirrored names (``distance_line_point`` ...) take the arguments in their
own order and pass all of them on (the originals dropped some).
"""
from __future__ import annotations

from typing import Any

from ..expressions import Scalar, Vector, abs_, atan2, cross, dot, norm
from ..expressions.types import as_vector

__all__ = [
    "REG", "perpendicular_part", "distance_point_point", "distance_point_line", "distance_point_plane",
    "signed_distance_point_plane", "distance_line_line", "distance_line_plane", "distance_plane_plane",
    "angle_line_line", "angle_line_plane", "angle_plane_plane", "alignment_error",
    "distance_line_point", "distance_plane_point", "distance_plane_line", "angle_plane_line",
    "signed_distance_plane_point",
]

#: Tikhonov regularisation of the distances between possibly parallel entities
REG = 1e-10
#: keeps the alignment error finite exactly at the opposite direction
_ANTIPODE_EPS = 1e-12


def _v(x: Any) -> Vector:
    return as_vector(x)


def perpendicular_part(v: Any, w: Any) -> Vector:
    """Component of ``v`` perpendicular to the unit direction ``w``: v - w (w . v)."""
    v, w = _v(v), _v(w)
    return v - w * dot(w, v)


def distance_point_point(p: Any, q: Any) -> Scalar:
    """Distance |p - q| [m] (eq. 4.1). Its gradient is undefined where p == q."""
    return norm(_v(p) - _v(q))


def distance_point_line(p: Any, q: Any, w: Any) -> Scalar:
    """Distance [m] of point ``p`` from line ``(q, w)``: |(p - q) - w (w . (p - q))| (eq. 4.2).

    Its gradient is undefined where the point is on the line.
    """
    return norm(perpendicular_part(_v(p) - _v(q), w))


def signed_distance_point_plane(p: Any, q: Any, n: Any) -> Scalar:
    """Signed distance [m] of point ``p`` from plane ``(q, n)``: n . (p - q), > 0 on the normal's side."""
    return dot(_v(n), _v(p) - _v(q))


def distance_point_plane(p: Any, q: Any, n: Any) -> Scalar:
    """Distance [m] of point ``p`` from plane ``(q, n)``: |n . (p - q)| (eq. 4.3)."""
    return abs_(signed_distance_point_plane(p, q, n))


def distance_line_line(qa: Any, wa: Any, qb: Any, wb: Any) -> Scalar:
    """Distance [m] between the infinite lines ``(qa, wa)`` and ``(qb, wb)`` (eq. 4.4 without its switch).

    r = qa - qb is reduced by its regularised least-squares projection on
    span(wa, wb): d = |r - W (W^T W + REG I)^-1 W^T r|, W = [wa wb]. For skew
    lines this is |r . (wa x wb)| / |wa x wb|, for parallel lines the
    point-line distance, and it is smooth in between (no switch).
    """
    qa, wa, qb, wb = _v(qa), _v(wa), _v(qb), _v(wb)
    r = qa - qb
    c = dot(wa, wb)
    u, v = dot(r, wa), dot(r, wb)
    d11 = 1.0 + REG
    det = d11 * d11 - c * c
    alpha = (d11 * u - c * v) / det
    beta = (d11 * v - c * u) / det
    return norm(r - wa * alpha - wb * beta)


def distance_line_plane(ql: Any, w: Any, qp: Any, n: Any) -> Scalar:
    """Distance [m] between line ``(ql, w)`` and plane ``(qp, n)`` (eq. 4.5 without its switch).

    Exactly |n . (ql - qp)| when the line is parallel to the plane and 0 when
    it crosses it; regularised in between: |n . (ql - qp)| REG / (REG + (w . n)^2).
    """
    s = dot(_v(n), _v(ql) - _v(qp))
    wn = dot(_v(w), _v(n))
    return abs_(s) * (REG / (REG + wn * wn))


def distance_plane_plane(qa: Any, na: Any, qb: Any, nb: Any) -> Scalar:
    """Distance [m] between planes ``(qa, na)`` and ``(qb, nb)`` (eq. 4.6 without its switch).

    Exactly |nb . (qa - qb)| for parallel planes and 0 for intersecting ones;
    regularised in between: |nb . (qa - qb)| REG / (REG + |na x nb|^2).
    """
    s = dot(_v(nb), _v(qa) - _v(qb))
    cx = cross(_v(na), _v(nb))
    return abs_(s) * (REG / (REG + dot(cx, cx)))


def angle_line_line(wa: Any, wb: Any) -> Scalar:
    """Angle [rad] in [0, pi] between the directions of two lines: atan2(|wa x wb|, wa . wb) (eq. 4.7).

    Its gradient is undefined at 0 and pi only.
    """
    wa, wb = _v(wa), _v(wb)
    return atan2(norm(cross(wa, wb)), dot(wa, wb))


def angle_line_plane(w: Any, n: Any) -> Scalar:
    """Angle [rad] in [-pi/2, pi/2] between line direction ``w`` and the plane of normal ``n``.

    atan2(w . n, |w x n|) = pi/2 - atan2(|w x n|, w . n) (eq. 4.8, its
    undefined variables fixed): positive when ``w`` points to the normal's
    side, 0 when the line is parallel to the plane; gradient undefined at +-pi/2 only.
    """
    w, n = _v(w), _v(n)
    return atan2(dot(w, n), norm(cross(w, n)))


def angle_plane_plane(na: Any, nb: Any) -> Scalar:
    """Angle [rad] in [0, pi] between the normals of two planes: atan2(|na x nb|, na . nb) (eq. 4.9)."""
    return angle_line_line(na, nb)


def alignment_error(u: Any, v: Any) -> Vector:
    """Gibbs vector of the shortest rotation taking unit ``u`` onto unit ``v``: (u x v) / (1 + u . v).

    Its norm is tan(theta/2) (theta = angle between u and v), so it is zero
    only at v == u: one attractor, Jacobian of rank 2 everywhere except at
    v == -u (where a 1e-12 keeps it finite), and the proportional law on it
    turns v at K sin(theta) [rad/s] without slowing down at 90 degrees.
    """
    u, v = _v(u), _v(v)
    return cross(u, v) / (1.0 + _ANTIPODE_EPS + dot(u, v))


# mirrored argument orders (all arguments passed on) ---------------------------
def distance_line_point(q: Any, w: Any, p: Any) -> Scalar:
    """:func:`distance_point_line` with the line first."""
    return distance_point_line(p, q, w)


def distance_plane_point(q: Any, n: Any, p: Any) -> Scalar:
    """:func:`distance_point_plane` with the plane first."""
    return distance_point_plane(p, q, n)


def signed_distance_plane_point(q: Any, n: Any, p: Any) -> Scalar:
    """:func:`signed_distance_point_plane` with the plane first."""
    return signed_distance_point_plane(p, q, n)


def distance_plane_line(qp: Any, n: Any, ql: Any, w: Any) -> Scalar:
    """:func:`distance_line_plane` with the plane first."""
    return distance_line_plane(ql, w, qp, n)


def angle_plane_line(n: Any, w: Any) -> Scalar:
    """:func:`angle_line_plane` with the plane first."""
    return angle_line_plane(w, n)
