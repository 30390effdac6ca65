"""Joint-limit lower bound of a path (the run report's ``lower_bound_s``).

Per motion segment (start and end joint positions, at rest at both ends) the
minimum time of the slowest joint under a trapezoidal velocity profile with
its velocity and acceleration limits; the path's bound is the sum over its
segments plus the gripper times.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def trapezoid_time(distance: float, vmax: float, amax: float) -> float:
    """Minimum rest-to-rest time [s] over ``distance`` [rad] with limits vmax [rad/s], amax [rad/s^2]."""
    d = abs(float(distance))
    if d == 0.0:
        return 0.0
    if not (vmax > 0 and amax > 0) or not (math.isfinite(vmax) and math.isfinite(amax)):
        return 0.0 if not vmax > 0 or not math.isfinite(vmax) else d / vmax
    if d <= vmax * vmax / amax:          # triangular profile
        return 2.0 * math.sqrt(d / amax)
    return d / vmax + vmax / amax


def segment_lower_bound(q0: Sequence[float], q1: Sequence[float], vmax: Sequence[float],
                        amax: Sequence[float]) -> float:
    """Slowest joint's trapezoidal time [s] from ``q0`` to ``q1`` [rad]."""
    dq = np.asarray(q1, float) - np.asarray(q0, float)
    return max((trapezoid_time(d, v, a) for d, v, a in zip(dq, vmax, amax)), default=0.0)


def path_lower_bound(segments: Sequence[tuple[Sequence[float], Sequence[float]]], vmax: Sequence[float],
                     amax: Sequence[float], gripper_times_s: Sequence[float] = ()) -> float:
    """Sum of :func:`segment_lower_bound` over ``segments`` plus the gripper times [s]."""
    return sum(segment_lower_bound(a, b, vmax, amax) for a, b in segments) + float(sum(gripper_times_s))
