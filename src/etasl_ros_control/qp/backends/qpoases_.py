"""qpOASES via CasADi's ``conic`` plugin (the wheel ships it), hot-started by CasADi."""
from __future__ import annotations

import casadi as ca
import numpy as np

from .base import QpBackend

_INF = 1e29


class QpoasesBackend(QpBackend):
    name = "qpoases"

    def __init__(self, n: int, m: int):
        super().__init__(n, m)
        H = ca.Sparsity.dense(n, n)
        A = ca.Sparsity.dense(m, n)
        self._solver = ca.conic("qp", "qpoases", {"h": H, "a": A},
                                {"printLevel": "none", "error_on_fail": False, "nWSR": 300,
                                 "CPUtime": 0.004, "sparse": False})

    def solve(self, H, g, A, lb, ub) -> bool:
        n = self.n
        inf = np.inf
        r = self._solver(h=H, g=g, a=A,
                         lbx=np.where(lb[:n] <= -_INF, -inf, lb[:n]), ubx=np.where(ub[:n] >= _INF, inf, ub[:n]),
                         lba=np.where(lb[n:] <= -_INF, -inf, lb[n:]), uba=np.where(ub[n:] >= _INF, inf, ub[n:]))
        ok = self._solver.stats().get("success", False)
        if not ok:
            self.status = -1
            return False
        self.status = 1
        self.x[:] = np.asarray(r["x"]).ravel()
        return True
