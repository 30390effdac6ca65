"""A free-floating rigid body made of 6 feature variables (for tests, benchmarks and figures).

Pose ``T_w_body = (R0 * cay(w), p)`` with ``p`` [m] three feature variables
(initial ``p0``) and ``w`` the Cayley parameters of the rotation relative to
the constant ``R0`` (initial 0): cay(w) = I + 2/(1 + |w|^2) (K + K^2),
K = skew(w). The Cayley map is smooth and of full rank everywhere (it covers
every rotation below pi from R0), so a Jacobian rank measured w.r.t. the 6
variables is the rank of the constraint, not an artefact of the
parametrisation (roll-pitch-yaw would lose rank at pitch +-pi/2).
"""
from __future__ import annotations

from typing import Sequence

import casadi as ca
import numpy as np

from ..expressions import Frame, Rotation, Vector
from ..task.context import TaskContext

__all__ = ["free_body", "cayley", "random_rotation"]


def cayley(w: np.ndarray) -> np.ndarray:
    """Rotation matrix of Cayley parameters ``w`` (numpy)."""
    w = np.asarray(w, dtype=float)
    K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + 2.0 / (1.0 + w @ w) * (K + K @ K)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (from a random unit quaternion)."""
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def free_body(ctx: TaskContext, name: str = "body", p0: Sequence[float] = (0.0, 0.0, 0.0),
              R0: np.ndarray | None = None) -> Frame:
    """Create the 6 feature variables ``<name>_x.._z, <name>_w1.._w3`` and return the body's pose.

    Args:
        ctx: the task context.
        name: prefix of the feature variable names.
        p0: initial position [m] in the world frame.
        R0: constant reference orientation (3x3), identity by default.

    Returns:
        ``T_w_body`` as a Frame expression of the 6 feature variables.
    """
    R0 = np.eye(3) if R0 is None else np.asarray(R0, dtype=float)
    p = [ctx.feature_variable(f"{name}_{c}", initial=float(v)).sx for c, v in zip("xyz", p0)]
    w = ca.vertcat(*[ctx.feature_variable(f"{name}_w{i}", initial=0.0).sx for i in (1, 2, 3)])
    K = ca.skew(w)
    C = ca.SX.eye(3) + 2.0 / (1.0 + ca.dot(w, w)) * (K + ca.mtimes(K, K))
    return Frame(Rotation(ca.mtimes(ca.DM(R0), C)), Vector(ca.vertcat(*p)))
