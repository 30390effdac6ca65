"""Numeric mate geometry (numpy): resolved mate semantics, measured values, kinematic check.

This is the *independent* check of an assembly: given the world poses of the
components it says how far each mate is from being satisfied, as a linear
error [m] and an angular error [rad], straight from the geometry (not from
the constraint rows the task uses).

Semantics (docs/cad_import.md, "Mate semantics"): entity a is the reference,
``s`` the alignment sign (aligned +1, anti-aligned -1, closest: the sign of
``d_a . d_b`` in the assembled state), ``sigma`` the side of signed offsets
(-1 when flipped).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .assembly import Assembly, Mate, kind_in_mate

__all__ = ["ResolvedMate", "resolve_mate", "mate_error", "check_assembly", "measure_value", "point_line_distance"]


@dataclasses.dataclass
class ResolvedMate:
    """A mate with its entity order canonical and its signs fixed.

    Attributes:
        mate: the original mate.
        ia, ib: indices of the entities in canonical order (kind order point < line < plane,
            so e.g. a point-plane mate has the point first); for tangent the radius entity second.
        kind_a, kind_b: point, line, plane (tangent: cylinder/sphere for ib).
        s: alignment sign between the directions (+1/-1).
        sigma: offset side (+1, or -1 when flipped).
        value: distance [m] / angle [rad] (0 for mates without a value).
        radius: tangent radius [m].
    """

    mate: Mate
    ia: int
    ib: int
    kind_a: str
    kind_b: str
    s: float
    sigma: float
    value: float
    radius: float = 0.0


_ORDER = {"point": 0, "line": 1, "plane": 2}


def resolve_mate(mate: Mate) -> ResolvedMate:
    """Canonical order and signs of ``mate`` (closest alignment resolved from the assembled geometry)."""
    ka, kb = kind_in_mate(mate, 0), kind_in_mate(mate, 1)
    ia, ib = 0, 1
    radius = 0.0
    if mate.type == "tangent":
        # the curved entity (cylinder / sphere) goes second
        if mate.entities[0].ref_type in ("cylinder", "sphere"):
            ia, ib = 1, 0
        eb = mate.entities[ib]
        radius = eb.radius1
        ka = kind_in_mate(mate, ia)
        kb = eb.ref_type
    elif _ORDER[kb] < _ORDER[ka]:
        ia, ib = 1, 0
        ka, kb = kb, ka
    da, db = mate.entities[ia].direction, mate.entities[ib].direction
    if mate.alignment == "aligned":
        s = 1.0
    elif mate.alignment == "anti_aligned":
        s = -1.0
    else:
        s = 1.0 if float(np.dot(da, db)) >= 0 else -1.0
    sigma = -1.0 if mate.flipped else 1.0
    return ResolvedMate(mate, ia, ib, ka, kb, s, sigma, float(mate.value or 0.0), radius)


def point_line_distance(p: np.ndarray, q: np.ndarray, d: np.ndarray) -> float:
    """Distance [m] of point p from the line through q along unit d."""
    v = p - q
    return float(np.linalg.norm(v - d * np.dot(d, v)))


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(u, v))), float(np.dot(u, v)))


def _tilt(d: np.ndarray, n: np.ndarray) -> float:
    """Angle [rad] between a line along d and a plane with normal n (0 = parallel)."""
    return abs(math.asin(max(-1.0, min(1.0, float(np.dot(d, n))))))


def _signed_tilt(d: np.ndarray, n: np.ndarray) -> float:
    """Signed angle [rad] between a line along d and a plane with normal n (> 0 towards n)."""
    return math.asin(max(-1.0, min(1.0, float(np.dot(d, n)))))


def mate_error(rm: ResolvedMate, pa: np.ndarray, da: np.ndarray, pb: np.ndarray, db: np.ndarray
               ) -> tuple[float, float]:
    """(linear error [m], angular error [rad]) of a resolved mate for entities in one frame.

    ``pa, da`` belong to entity ``rm.ia``, ``pb, db`` to ``rm.ib``.
    """
    t, ka, kb, s, sg, v = rm.mate.type, rm.kind_a, rm.kind_b, rm.s, rm.sigma, rm.value
    lin = ang = 0.0
    if t in ("coincident", "concentric"):
        if (ka, kb) == ("point", "point"):
            lin = float(np.linalg.norm(pb - pa))
        elif (ka, kb) == ("point", "line"):
            lin = point_line_distance(pa, pb, db)
        elif (ka, kb) == ("point", "plane"):
            lin = abs(float(np.dot(db, pa - pb)))
        elif (ka, kb) == ("line", "line"):
            ang = _angle(db, s * da)
            lin = point_line_distance(pb, pa, da)
        elif (ka, kb) == ("line", "plane"):
            ang = _tilt(da, db)
            lin = abs(float(np.dot(db, pa - pb)))
        else:  # plane-plane
            ang = _angle(db, s * da)
            lin = abs(float(np.dot(da, pb - pa)))
    elif t == "parallel":
        ang = _tilt(da, db) if (ka, kb) == ("line", "plane") else _angle(db, s * da)
    elif t == "perpendicular":
        if (ka, kb) == ("line", "plane"):
            ang = _angle(da, s * db)
        else:
            ang = _tilt(da, db)
    elif t == "distance":
        if (ka, kb) == ("point", "point"):
            lin = abs(float(np.linalg.norm(pb - pa)) - v)
        elif (ka, kb) == ("point", "line"):
            lin = abs(point_line_distance(pa, pb, db) - v)
        elif (ka, kb) == ("point", "plane"):
            lin = abs(sg * float(np.dot(db, pa - pb)) - v)
        elif (ka, kb) == ("line", "line"):
            ang = _angle(db, s * da)
            lin = abs(point_line_distance(pb, pa, da) - v)
        elif (ka, kb) == ("line", "plane"):
            ang = _tilt(da, db)
            lin = abs(sg * float(np.dot(db, pa - pb)) - v)
        else:
            ang = _angle(db, s * da)
            lin = abs(sg * float(np.dot(da, pb - pa)) - v)
    elif t == "angle":
        if (ka, kb) == ("line", "plane"):
            ang = abs(_signed_tilt(da, db) - v)
        else:
            ang = abs(_angle(da, s * db) - v)
    elif t == "tangent":
        r = rm.radius
        if (ka, kb) == ("plane", "cylinder"):
            ang = _tilt(db, da)
            lin = abs(sg * float(np.dot(da, pb - pa)) - r)
        elif (ka, kb) == ("plane", "sphere"):
            lin = abs(sg * float(np.dot(da, pb - pa)) - r)
        elif (ka, kb) == ("line", "sphere"):
            lin = abs(point_line_distance(pb, pa, da) - r)
        else:  # line-cylinder: the line lies on the cylinder surface
            ang = _angle(db, s * da)
            lin = abs(point_line_distance(pa, pb, db) - r)
    return lin, ang


def _entity_world(asm: Assembly, mate: Mate, i: int, poses: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    e = mate.entities[i]
    p_c, d_c = e.in_component(asm.components[e.component].T_asm_comp)
    T = poses[e.component]
    return T[:3, :3] @ p_c + T[:3, 3], T[:3, :3] @ d_c


def check_assembly(asm: Assembly, poses: dict[str, np.ndarray]) -> dict[str, tuple[float, float]]:
    """Kinematic check: per mate (by index and name) its (linear [m], angular [rad]) error.

    Args:
        poses: world pose (4x4) of every component that has mates.

    Returns:
        ``{"<index>:<name>": (lin, ang)}`` in mate order.
    """
    out = {}
    for k, m in enumerate(asm.mates):
        rm = resolve_mate(m)
        pa, da = _entity_world(asm, m, rm.ia, poses)
        pb, db = _entity_world(asm, m, rm.ib, poses)
        out[f"{k}:{m.name}"] = mate_error(rm, pa, da, pb, db)
    return out


def measure_value(mate: Mate) -> tuple[float, bool]:
    """(value, flipped) of a distance/angle/tangent mate as it stands in the assembled state.

    The value is the distance [m] or angle [rad] between the entities; flipped
    is True when the signed offset is negative along entity a's direction.
    """
    tmp = dataclasses.replace(mate, flipped=False, value=0.0)
    rm = resolve_mate(tmp)
    ea, eb = mate.entities[rm.ia], mate.entities[rm.ib]
    pa, da, pb, db = ea.point, ea.direction, eb.point, eb.direction
    ka, kb = rm.kind_a, rm.kind_b
    if mate.type == "angle":
        if (ka, kb) == ("line", "plane"):
            return _signed_tilt(da, db), False
        return _angle(da, rm.s * db), False
    signed = None
    if (ka, kb) == ("point", "point"):
        return float(np.linalg.norm(pb - pa)), False
    if (ka, kb) == ("point", "line"):
        return point_line_distance(pa, pb, db), False
    if (ka, kb) == ("line", "line"):
        return point_line_distance(pb, pa, da), False
    if (ka, kb) in (("point", "plane"), ("line", "plane")):
        signed = float(np.dot(db, pa - pb))
    elif kb in ("cylinder", "sphere") and ka == "line":
        return point_line_distance(pb, pa, da), False
    else:
        signed = float(np.dot(da, pb - pa))
    return abs(signed), signed < 0
