"""The host's limit check of a run: ``/joint_states`` samples against the joint limits.

The robot side's own count (``robot_limit_violations``) is the judge; this is the
host's view of the same motion, from the samples the control node published.
Every sample is checked for position and velocity, every pair of consecutive
samples for acceleration; nothing is skipped. The samples are the robot's cycles
(one per datagram or integrator step) stamped with their receipt time, so a pair
spans ``n = max(1, round(dt / period))`` robot cycles: the acceleration is the
velocity change over ``n * period`` (a cycle the host missed makes ``n = 2``;
receipt jitter does not shorten a cycle). With ``period <= 0`` the actual stamp
difference is used.
"""
from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ["count_limit_violations"]

KINDS = ("position", "velocity", "acceleration")
LOG_LEN = 20        # acceleration exceedances kept with their sample pair


def count_limit_violations(t: np.ndarray, q: Optional[np.ndarray], qd: np.ndarray, qmin: np.ndarray,
                           qmax: np.ndarray, vmax: np.ndarray, amax: np.ndarray, tol: float = 0.02,
                           period: float = 0.004, position_tol: float = 1e-6) -> Optional[dict]:
    """Limit exceedances per sample (pair) and joint.

    Args:
        t: sample stamps [s] (N); q: positions [rad] (N x nj) or None (not checked);
        qd: velocities [rad/s] (N x nj).
        qmin, qmax, vmax, amax: limits [rad, rad/s, rad/s^2] (nj).
        tol: relative slack of the velocity and acceleration checks (the samples are
            measurements: velocities rounded on the wire, stamps jitter).
        period: the robot's cycle [s] (see the module docstring).
        position_tol: absolute slack of the position check [rad].

    Returns:
        ``{"total", "by_kind": {position, velocity, acceleration}, "by_joint": [...], "log": [...]}``,
        or None without samples (nothing was measured). ``log``: the first
        :data:`LOG_LEN` acceleration exceedances as ``[t [s], joint, |acc| / limit,
        cycles spanned, stamp difference [ms]]``, to tell a real one from a stamp artefact.
    """
    t = np.asarray(t, dtype=float)
    if len(t) == 0 or qd is None or len(qd) == 0:
        return None
    qd = np.asarray(qd, dtype=float)
    nj = qd.shape[1]
    counts = np.zeros((3, nj), dtype=np.int64)
    log: list = []
    if q is not None and len(q):
        q = np.asarray(q, dtype=float)
        counts[0] = np.count_nonzero((q < qmin - position_tol) | (q > qmax + position_tol), axis=0)
    counts[1] = np.count_nonzero(np.abs(qd) > vmax * (1 + tol), axis=0)
    if len(t) > 1:
        dt = np.diff(t)
        if period > 0:
            dt = np.maximum(np.rint(dt / period), 1.0) * period
        else:
            dt = np.maximum(dt, 1e-9)
        acc = np.diff(qd, axis=0) / dt[:, None]
        over = np.abs(acc) > amax * (1 + tol)
        counts[2] = np.count_nonzero(over, axis=0)
        for i, j in zip(*np.nonzero(over)):
            if len(log) >= LOG_LEN:
                break
            log.append([float(t[i + 1]), int(j), float(abs(acc[i, j]) / amax[j]),
                        int(round(dt[i] / period)) if period > 0 else 1, float((t[i + 1] - t[i]) * 1e3)])
    return {"total": int(counts.sum()), "by_kind": {k: int(counts[i].sum()) for i, k in enumerate(KINDS)},
            "by_joint": [int(x) for x in counts.sum(axis=0)], "log": log}
