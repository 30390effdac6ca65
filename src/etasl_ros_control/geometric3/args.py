"""Argument types and checks of the geometric3 mates (points, directions, values, alignment).

How points are told from directions:

* Both are :class:`~etasl_ros_control.expressions.Vector` expressions (or
  3-sequences of numbers); a plain Vector is accepted for either role.
* :class:`Point` and :class:`Direction` are Vector subclasses that tag a
  value with its role. A tagged value given in the other role (a ``Point``
  as ``dir_a``, a ``Direction`` as ``point_b``) is rejected, naming the
  function and the argument.
* Any other expression type (Scalar, Rotation, Frame, Twist, Wrench) is
  rejected with a hint (``origin(F)`` for a point, ``unit_z(rotation(F))``
  for a direction).
* A *constant* direction (no symbols) of zero length (< 1e-9) is rejected;
  a constant direction that is not of unit length is normalised. A
  direction that depends on variables must be of unit length by
  construction (a column of a rotation, or ``normalized(v)``).

Alignment codes are the SolidWorks API's (interfaces.md): ALIGNED 0,
ANTI_ALIGNED 1, CLOSEST 2.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np

from ..exceptions import TaskDefinitionError
from ..expressions import Expr, Scalar, Vector

__all__ = ["ALIGNED", "ANTI_ALIGNED", "CLOSEST", "ALIGNMENT_NAMES", "Point", "Direction", "ArgSpec",
           "check_vector", "check_value", "check_alignment", "parse_arguments", "PASS_THROUGH"]

ALIGNED = 0
ANTI_ALIGNED = 1
CLOSEST = 2
ALIGNMENT_NAMES = {ALIGNED: "ALIGNED", ANTI_ALIGNED: "ANTI_ALIGNED", CLOSEST: "CLOSEST"}

#: a constant direction shorter than this is "of zero length"
MIN_DIRECTION_NORM = 1e-9


def _to_sx(x: Any) -> ca.SX:
    if isinstance(x, Vector):
        return x.sx
    if isinstance(x, ca.SX):
        return x
    return Vector(np.asarray(x, dtype=float)).sx


class Point(Vector):
    """A Vector tagged as a point [m] (rejected where a direction is required)."""

    type_name = "Vector"
    role = "point"

    def __init__(self, x: Any):
        super().__init__(_to_sx(x))


class Direction(Vector):
    """A Vector tagged as a unit direction (rejected where a point is required)."""

    type_name = "Vector"
    role = "direction"

    def __init__(self, x: Any):
        super().__init__(_to_sx(x))


@dataclass(frozen=True)
class ArgSpec:
    """One geometric argument of a mate.

    Attributes:
        name: keyword (``point_a``, ``dir_b``, ``r``, ``distance``...).
        kind: ``point``, ``direction``, ``radius`` (> 0), ``distance`` (> 0),
            ``offset`` (>= 0), ``angle`` (rad, range checked by the mate), ``alignment``.
        help: what it is (shown in usage messages).
        required: False for options with a default.
        default: default of an option.
    """

    name: str
    kind: str
    help: str
    required: bool = True
    default: Any = None


COMMON_ARGS = (
    ArgSpec("context", "context", "the TaskContext"),
    ArgSpec("name", "name", "label of the constraints [optional]", False, None),
    ArgSpec("K", "K", "feedback gain [1/s] [optional, controller default]", False, None),
    ArgSpec("weight", "weight", "weight of the soft rows [optional, default 1]", False, 1.0),
    ArgSpec("priority", "priority", "1 (hard) or 2 (soft) [default 2]", False, 2),
    ArgSpec("controller", "controller", "control law of every row: proportional | proportional_saturated | "
            "time_optimal [optional, solver default]", False, None),
    ArgSpec("max_velocity", "max_velocity", "speed cap of the saturated/time-optimal law, in the rows' unit "
            "per s [optional, solver default]", False, None),
    ArgSpec("max_acceleration", "max_acceleration", "deceleration of the time-optimal law, in the rows' unit "
            "per s^2 [optional, solver default]", False, None),
)

#: common arguments passed unchanged to ``TaskContext.constraint`` for every row of a mate
PASS_THROUGH = ("controller", "max_velocity", "max_acceleration")


def usage(fname: str, specs: Sequence[ArgSpec]) -> str:
    """The call template of ``fname`` (as in thesis Appendix A)."""
    lines = [f"{fname}("]
    for s in COMMON_ARGS + tuple(specs):
        opt = "" if s.required else " [optional]" if "[optional" not in s.help and "[default" not in s.help else ""
        lines.append(f"    {s.name} = <{s.help}>{opt},")
    lines.append(")")
    return "\n".join(lines)


def check_vector(fname: str, arg: str, x: Any, role: str) -> Vector:
    """A Vector for argument ``arg`` of ``fname`` in ``role`` ('point' or 'direction').

    Raises:
        TaskDefinitionError: wrong type, wrong tagged role, or a constant
            direction of zero length (the message names function and argument).
    """
    other = "direction" if role == "point" else "point"
    tag = getattr(x, "role", None)
    if tag == other:
        raise TaskDefinitionError(
            f"{fname}: argument '{arg}' must be a {role}, got a {tag.capitalize()}"
            + (" (a point is not a direction: give a unit direction vector)" if role == "direction" else ""))
    if isinstance(x, Vector):
        v = x
    elif isinstance(x, Expr):
        hint = "origin(F)" if role == "point" else "unit_x/unit_y/unit_z(rotation(F))"
        raise TaskDefinitionError(
            f"{fname}: argument '{arg}' must be a Vector expression ({role}), got a {x.type_name}; e.g. {hint}")
    elif isinstance(x, (list, tuple, np.ndarray)) and np.size(x) == 3:
        try:
            arr = np.asarray(x, dtype=float).reshape(3)
        except (TypeError, ValueError):
            raise TaskDefinitionError(f"{fname}: argument '{arg}' must be a Vector ({role}) or 3 numbers, "
                                      f"got {x!r}") from None
        if not np.all(np.isfinite(arr)):
            raise TaskDefinitionError(f"{fname}: argument '{arg}' has non-finite values {arr.tolist()}")
        v = Vector(arr)
    else:
        raise TaskDefinitionError(f"{fname}: argument '{arg}' must be a Vector expression ({role}) or 3 numbers, "
                                  f"got {type(x).__name__}")
    if role == "direction" and v.sx.is_constant():
        arr = np.array(ca.DM(v.sx)).reshape(3)
        n = float(np.linalg.norm(arr))
        if not math.isfinite(n) or n < MIN_DIRECTION_NORM:
            raise TaskDefinitionError(f"{fname}: argument '{arg}' is a direction of zero length ({arr.tolist()})")
        if abs(n - 1.0) > 1e-12:
            v = Vector(arr / n)
    return v


def check_value(fname: str, arg: str, x: Any, kind: str) -> tuple[Scalar, float | None]:
    """A Scalar for ``arg`` and its constant value (None if it depends on symbols).

    ``kind``: ``radius`` (> 0), ``distance`` (> 0), ``offset`` (>= 0) or ``angle`` (any, checked by the mate).
    """
    if isinstance(x, bool):
        raise TaskDefinitionError(f"{fname}: argument '{arg}' must be a number or a Scalar, got a bool")
    if isinstance(x, numbers.Real):
        s = Scalar(float(x))
    elif isinstance(x, Scalar):
        s = x
    elif isinstance(x, Expr):
        raise TaskDefinitionError(f"{fname}: argument '{arg}' must be a Scalar, got a {x.type_name}")
    else:
        raise TaskDefinitionError(f"{fname}: argument '{arg}' must be a number or a Scalar, got {type(x).__name__}")
    val = float(ca.DM(s.sx)) if s.sx.is_constant() else None
    if val is not None:
        if not math.isfinite(val):
            raise TaskDefinitionError(f"{fname}: argument '{arg}' must be finite, got {val}")
        if kind == "radius" and not val > 0:
            raise TaskDefinitionError(f"{fname}: argument 'r' (radius [m]) must be > 0, got {val}")
        if kind == "offset" and val < 0:
            raise TaskDefinitionError(f"{fname}: argument '{arg}' [m] must be >= 0, got {val}; "
                                      "use side=ANTI_ALIGNED for the other side of the plane")
    return s, val


def check_alignment(fname: str, arg: str, x: Any) -> int:
    """Alignment code 0/1/2 from a code, a constant or a name ('aligned', 'anti_aligned', 'closest')."""
    if isinstance(x, str):
        key = x.strip().upper().replace("-", "_")
        for code, nm in ALIGNMENT_NAMES.items():
            if key == nm:
                return code
    elif isinstance(x, numbers.Integral) and not isinstance(x, bool) and int(x) in ALIGNMENT_NAMES:
        return int(x)
    raise TaskDefinitionError(f"{fname}: argument '{arg}' must be ALIGNED (0), ANTI_ALIGNED (1) or CLOSEST (2), "
                              f"got {x!r}")


def parse_arguments(fname: str, args: tuple, kwargs: Mapping[str, Any],
                    specs: Sequence[ArgSpec]) -> dict[str, Any]:
    """Check a mate call's keyword arguments against its specs.

    Returns:
        dict of checked values: Vectors for points/directions, (Scalar, const)
        for values, int codes for alignments, plus the common arguments
        (``controller``, ``max_velocity``, ``max_acceleration`` None when not given).

    Raises:
        TaskDefinitionError: positional arguments, a missing or an unknown
            argument, or a bad value; the message names the function, the
            argument and shows the call template.
    """
    from ..task.context import TaskContext
    allspecs = COMMON_ARGS + tuple(specs)
    if args:
        raise TaskDefinitionError(f"{fname}: keyword arguments only (got {len(args)} positional)\n"
                                  + usage(fname, specs))
    valid = [s.name for s in allspecs]
    extra = sorted(k for k in kwargs if k not in valid)
    if extra:
        raise TaskDefinitionError(f"{fname}: unknown argument{'s' if len(extra) > 1 else ''} "
                                  f"{', '.join(repr(e) for e in extra)}; valid: {', '.join(valid)}\n"
                                  + usage(fname, specs))
    missing = [s.name for s in allspecs if s.required and kwargs.get(s.name) is None]
    if missing:
        descr = "; ".join(f"'{m}' ({next(s.help for s in allspecs if s.name == m)})" for m in missing)
        raise TaskDefinitionError(f"{fname}: missing argument{'s' if len(missing) > 1 else ''} {descr}\n"
                                  + usage(fname, specs))
    out: dict[str, Any] = {}
    ctx = kwargs["context"]
    if not isinstance(ctx, TaskContext):
        raise TaskDefinitionError(f"{fname}: argument 'context' must be a TaskContext, got {type(ctx).__name__}")
    out["context"] = ctx
    name = kwargs.get("name")
    if name is not None and not isinstance(name, str):
        raise TaskDefinitionError(f"{fname}: argument 'name' must be a string, got {type(name).__name__}")
    out["name"] = name or fname
    out["K"] = kwargs.get("K")
    out["weight"] = kwargs.get("weight", 1.0) if kwargs.get("weight") is not None else 1.0
    pr = kwargs.get("priority", 2) if kwargs.get("priority") is not None else 2
    if isinstance(pr, bool) or pr not in (0, 1, 2):
        raise TaskDefinitionError(f"{fname}: argument 'priority' must be 1 (hard) or 2 (soft), got {pr!r}")
    out["priority"] = int(pr)
    for k in PASS_THROUGH:
        out[k] = kwargs.get(k)
    if out["controller"] is not None and not isinstance(out["controller"], str):
        raise TaskDefinitionError(f"{fname}: argument 'controller' must be a string, "
                                  f"got {type(out['controller']).__name__}")
    for k in ("max_velocity", "max_acceleration"):
        x = out[k]
        if x is not None and (isinstance(x, bool) or not isinstance(x, numbers.Real) or not math.isfinite(x)
                              or not x > 0):
            raise TaskDefinitionError(f"{fname}: argument '{k}' must be a number > 0, got {x!r}")
    for s in specs:
        x = kwargs.get(s.name)
        if x is None:
            out[s.name] = s.default
            continue
        if s.kind in ("point", "direction"):
            out[s.name] = check_vector(fname, s.name, x, s.kind)
        elif s.kind == "alignment":
            out[s.name] = check_alignment(fname, s.name, x)
        else:
            out[s.name] = check_value(fname, s.name, x, s.kind)
    return out
