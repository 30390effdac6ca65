"""quadprog, osqp and proxqp through qpsolvers (for comparison; slower per cycle)."""
from __future__ import annotations

import numpy as np
import qpsolvers

from .base import QpBackend

_INF = 1e29


class QpsolversBackend(QpBackend):
    def __init__(self, solver: str, n: int, m: int):
        super().__init__(n, m)
        if solver not in qpsolvers.available_solvers:
            from ...exceptions import EtaslError
            raise EtaslError(f"QP backend '{solver}' is not installed; available: {qpsolvers.available_solvers}")
        self.name = solver

    def solve(self, H, g, A, lb, ub) -> bool:
        n = self.n
        xl = np.where(lb[:n] <= -_INF, -np.inf, lb[:n])
        xu = np.where(ub[:n] >= _INF, np.inf, ub[:n])
        rl, ru = lb[n:], ub[n:]
        keep = (rl > -_INF) | (ru < _INF)      # quadprog has no infinity: drop free rows
        Ak, rlk, ruk = A[keep], rl[keep], ru[keep]
        lo_ok, hi_ok = rlk > -_INF, ruk < _INF
        G = np.vstack([Ak[hi_ok], -Ak[lo_ok]]) if Ak.size else None
        h = np.concatenate([ruk[hi_ok], -rlk[lo_ok]]) if Ak.size else None
        if G is not None and G.shape[0] == 0:
            G = h = None
        kw = {"eps_abs": 1e-9, "eps_rel": 1e-9, "polish": True} if self.name == "osqp" else {}
        try:
            x = qpsolvers.solve_qp(H, g, G, h, lb=xl, ub=xu, solver=self.name, **kw)
        except Exception:
            x = None
        if x is None or not np.all(np.isfinite(x)):
            self.status = -1
            return False
        self.status = 1
        self.x[:] = x
        return True
