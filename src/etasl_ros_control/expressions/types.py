"""Geometric expression types on CasADi SX graphs (KDL/eTaSL style).

Every value is a symbolic expression of the task's variables (robot joints,
feature variables, time) and inputs; derivatives come from CasADi's AD.

Types and their storage:

- ``Scalar``: 1x1
- ``Vector``: 3x1 (a point or a free vector, [m] or unitless)
- ``Rotation``: 3x3 rotation matrix ``R_a_b`` (columns: b's axes in a)
- ``Frame``: rotation ``R`` and origin ``p`` (``T_a_b`` maps b-coordinates to a)
- ``Twist``: linear velocity ``v`` [m/s] and angular velocity ``w`` [rad/s]
- ``Wrench``: force ``f`` [N] and torque ``t`` [N m]

Python numbers mix freely with Scalars; numpy arrays of shape (3,) with Vectors.
"""
from __future__ import annotations

import numbers
from typing import Any, Union

import casadi as ca
import numpy as np

from ..exceptions import TaskDefinitionError

SX = ca.SX


def _sx(x: Any, shape: tuple[int, int]) -> ca.SX:
    if isinstance(x, ca.SX):
        v = x
    elif isinstance(x, (ca.DM, ca.MX)):
        v = ca.SX(ca.DM(x)) if isinstance(x, ca.DM) else None
        if v is None:
            raise TaskDefinitionError("MX expressions are not supported; use SX")
    else:
        v = ca.SX(ca.DM(np.asarray(x, dtype=float).reshape(shape, order="F")))
    if v.shape != shape:
        if v.numel() == shape[0] * shape[1]:
            v = ca.reshape(v, shape[0], shape[1])
        else:
            raise TaskDefinitionError(f"expected shape {shape}, got {v.shape}")
    return v


class Expr:
    """Base of all expression types; ``flat()`` gives the SX column of all entries."""

    type_name = "Expr"

    def flat(self) -> ca.SX:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{self.type_name}({self.flat()})"

    def __bool__(self) -> bool:
        raise TaskDefinitionError(
            f"a {self.type_name} expression has no truth value; use conditional() instead of if/and/or")


class Scalar(Expr):
    """A scalar expression (1x1 SX)."""

    type_name = "Scalar"

    def __init__(self, sx: Any):
        self.sx = _sx(sx, (1, 1))

    def flat(self) -> ca.SX:
        return self.sx

    # arithmetic -----------------------------------------------------------
    def __add__(self, o: "ScalarLike") -> "Scalar":
        return Scalar(self.sx + as_scalar(o).sx)

    __radd__ = __add__

    def __sub__(self, o: "ScalarLike") -> "Scalar":
        return Scalar(self.sx - as_scalar(o).sx)

    def __rsub__(self, o: "ScalarLike") -> "Scalar":
        return Scalar(as_scalar(o).sx - self.sx)

    def __neg__(self) -> "Scalar":
        return Scalar(-self.sx)

    def __mul__(self, o: Any) -> Any:
        if isinstance(o, (Vector, Twist, Wrench)):
            return o.__mul__(self)
        return Scalar(self.sx * as_scalar(o).sx)

    __rmul__ = __mul__

    def __truediv__(self, o: "ScalarLike") -> "Scalar":
        return Scalar(self.sx / as_scalar(o).sx)

    def __rtruediv__(self, o: "ScalarLike") -> "Scalar":
        return Scalar(as_scalar(o).sx / self.sx)

    def __pow__(self, o: "ScalarLike") -> "Scalar":
        return Scalar(self.sx ** as_scalar(o).sx)


ScalarLike = Union[Scalar, float, int]


def as_scalar(x: Any) -> Scalar:
    """Wrap a number (or Scalar) as a Scalar; raise TaskDefinitionError otherwise."""
    if isinstance(x, Scalar):
        return x
    if isinstance(x, numbers.Real) and not isinstance(x, bool):
        return Scalar(float(x))
    if isinstance(x, ca.SX) and x.shape == (1, 1):
        return Scalar(x)
    raise TaskDefinitionError(f"expected a Scalar or a number, got {type(x).__name__}")


class Vector(Expr):
    """A 3-vector expression (3x1 SX): a point [m] or a direction."""

    type_name = "Vector"

    def __init__(self, sx: Any):
        self.sx = _sx(sx, (3, 1))

    def flat(self) -> ca.SX:
        return self.sx

    def __add__(self, o: "Vector") -> "Vector":
        return Vector(self.sx + as_vector(o).sx)

    __radd__ = __add__

    def __sub__(self, o: "Vector") -> "Vector":
        return Vector(self.sx - as_vector(o).sx)

    def __rsub__(self, o: "Vector") -> "Vector":
        return Vector(as_vector(o).sx - self.sx)

    def __neg__(self) -> "Vector":
        return Vector(-self.sx)

    def __mul__(self, o: ScalarLike) -> "Vector":
        if isinstance(o, Vector):
            raise TaskDefinitionError("Vector * Vector is ambiguous: use dot() or cross()")
        return Vector(self.sx * as_scalar(o).sx)

    __rmul__ = __mul__

    def __truediv__(self, o: ScalarLike) -> "Vector":
        return Vector(self.sx / as_scalar(o).sx)


def as_vector(x: Any) -> Vector:
    """Wrap a Vector or a length-3 sequence as a Vector."""
    if isinstance(x, Vector):
        return x
    if isinstance(x, (list, tuple, np.ndarray)) and np.size(x) == 3:
        return Vector(np.asarray(x, dtype=float))
    raise TaskDefinitionError(f"expected a Vector (3 values), got {type(x).__name__}")


class Rotation(Expr):
    """A rotation matrix expression ``R_a_b`` (3x3 SX)."""

    type_name = "Rotation"

    def __init__(self, sx: Any):
        self.sx = _sx(sx, (3, 3))

    def flat(self) -> ca.SX:
        return ca.vec(self.sx)

    def __mul__(self, o: Any) -> Any:
        if isinstance(o, Rotation):
            return Rotation(ca.mtimes(self.sx, o.sx))
        if isinstance(o, Vector):
            return Vector(ca.mtimes(self.sx, o.sx))
        if isinstance(o, Twist):
            return Twist(self * o.vel, self * o.rot)
        if isinstance(o, Wrench):
            return Wrench(self * o.force, self * o.torque)
        if isinstance(o, (list, tuple, np.ndarray)) and np.size(o) == 3:
            return self * as_vector(o)
        raise TaskDefinitionError(f"Rotation * {type(o).__name__} is not defined")


class Frame(Expr):
    """A homogeneous transform ``T_a_b``: rotation ``R_a_b`` and origin ``p_a_b`` [m]."""

    type_name = "Frame"

    def __init__(self, rot: Rotation, pos: Vector):
        if not isinstance(rot, Rotation) or not isinstance(pos, Vector):
            raise TaskDefinitionError("Frame(rot, pos) needs a Rotation and a Vector")
        self.rot = rot
        self.pos = pos

    def flat(self) -> ca.SX:
        return ca.vertcat(ca.vec(self.rot.sx), self.pos.sx)

    def __mul__(self, o: Any) -> Any:
        if isinstance(o, Frame):
            return Frame(self.rot * o.rot, self.rot * o.pos + self.pos)
        if isinstance(o, Vector):
            return self.rot * o + self.pos
        if isinstance(o, Twist):  # change reference frame and reference point
            w = self.rot * o.rot
            return Twist(self.rot * o.vel + cross(self.pos, w), w)
        if isinstance(o, Wrench):
            f = self.rot * o.force
            return Wrench(f, self.rot * o.torque + cross(self.pos, f))
        if isinstance(o, (list, tuple, np.ndarray)) and np.size(o) == 3:
            return self * as_vector(o)
        raise TaskDefinitionError(f"Frame * {type(o).__name__} is not defined")


class Twist(Expr):
    """A twist: linear velocity ``vel`` [m/s] and angular velocity ``rot`` [rad/s]."""

    type_name = "Twist"

    def __init__(self, vel: Vector, rot: Vector):
        self.vel = as_vector(vel)
        self.rot = as_vector(rot)

    def flat(self) -> ca.SX:
        return ca.vertcat(self.vel.sx, self.rot.sx)

    def __add__(self, o: "Twist") -> "Twist":
        return Twist(self.vel + o.vel, self.rot + o.rot)

    def __sub__(self, o: "Twist") -> "Twist":
        return Twist(self.vel - o.vel, self.rot - o.rot)

    def __neg__(self) -> "Twist":
        return Twist(-self.vel, -self.rot)

    def __mul__(self, s: ScalarLike) -> "Twist":
        return Twist(self.vel * s, self.rot * s)

    __rmul__ = __mul__

    def ref_point(self, v: Vector) -> "Twist":
        """The same twist with its reference point moved by ``v`` [m]."""
        return Twist(self.vel + cross(self.rot, v), self.rot)


class Wrench(Expr):
    """A wrench: ``force`` [N] and ``torque`` [N m]."""

    type_name = "Wrench"

    def __init__(self, force: Vector, torque: Vector):
        self.force = as_vector(force)
        self.torque = as_vector(torque)

    def flat(self) -> ca.SX:
        return ca.vertcat(self.force.sx, self.torque.sx)

    def __add__(self, o: "Wrench") -> "Wrench":
        return Wrench(self.force + o.force, self.torque + o.torque)

    def __sub__(self, o: "Wrench") -> "Wrench":
        return Wrench(self.force - o.force, self.torque - o.torque)

    def __neg__(self) -> "Wrench":
        return Wrench(-self.force, -self.torque)

    def __mul__(self, s: ScalarLike) -> "Wrench":
        return Wrench(self.force * s, self.torque * s)

    __rmul__ = __mul__

    def ref_point(self, v: Vector) -> "Wrench":
        """The same wrench with its reference point moved by ``v`` [m]."""
        return Wrench(self.force, self.torque + cross(self.force, v))


TYPES: dict[str, type] = {t.type_name: t for t in (Scalar, Vector, Rotation, Frame, Twist, Wrench)}
#: number of flat entries of each type
SIZES = {"Scalar": 1, "Vector": 3, "Rotation": 9, "Frame": 12, "Twist": 6, "Wrench": 6}


def from_flat(type_name: str, sx: ca.SX) -> Expr:
    """Build an expression of ``type_name`` from its ``flat()`` layout."""
    if type_name == "Scalar":
        return Scalar(sx[0])
    if type_name == "Vector":
        return Vector(sx[0:3])
    if type_name == "Rotation":
        return Rotation(ca.reshape(sx[0:9], 3, 3))
    if type_name == "Frame":
        return Frame(Rotation(ca.reshape(sx[0:9], 3, 3)), Vector(sx[9:12]))
    if type_name == "Twist":
        return Twist(Vector(sx[0:3]), Vector(sx[3:6]))
    if type_name == "Wrench":
        return Wrench(Vector(sx[0:3]), Vector(sx[3:6]))
    raise TaskDefinitionError(f"unknown expression type '{type_name}'; valid: {', '.join(TYPES)}")


def cross(a: Vector, b: Vector) -> Vector:
    """Cross product a x b."""
    return Vector(ca.cross(as_vector(a).sx, as_vector(b).sx))
