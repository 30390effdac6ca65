"""QP backends, one per module, all with the same small interface.

``backend.solve(H, g, A, lb, ub) -> bool`` with bounds laid out as daqp does
(first n entries simple bounds on x, then one per row of A; +-1e30 = none);
the solution is in ``backend.x``. ``reset()`` drops the warm start.
"""
from __future__ import annotations

from ...exceptions import EtaslError
from .base import QpBackend

BACKENDS = ("daqp", "quadprog", "osqp", "proxqp", "qpoases")


def make_backend(name: str, n: int, m: int) -> QpBackend:
    """Create backend ``name`` for a QP with n variables and m rows."""
    if name == "daqp":
        from .daqp_ import DaqpBackend
        return DaqpBackend(n, m)
    if name in ("quadprog", "osqp", "proxqp"):
        from .qpsolvers_ import QpsolversBackend
        return QpsolversBackend(name, n, m)
    if name == "qpoases":
        from .qpoases_ import QpoasesBackend
        return QpoasesBackend(n, m)
    raise EtaslError(f"unknown QP backend '{name}'; valid: {', '.join(BACKENDS)}")
