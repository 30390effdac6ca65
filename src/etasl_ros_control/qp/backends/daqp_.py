"""daqp through its own warm-started ``daqp.Model`` (no per-cycle conversion)."""
from __future__ import annotations

import daqp
import numpy as np

from .base import QpBackend


class DaqpBackend(QpBackend):
    name = "daqp"

    def __init__(self, n: int, m: int):
        super().__init__(n, m)
        self._model = None

    def _setup(self, H, g, A, lb, ub) -> bool:
        self._model = daqp.Model()
        flag, _ = self._model.setup(H, g, A, ub, lb)
        return flag >= 0

    def solve(self, H, g, A, lb, ub) -> bool:
        if self._model is None:
            if not self._setup(H, g, A, lb, ub):
                self._model = None
                self.status = -100
                return False
        elif self._model.update(H=H, f=g, A=A if self.m else None, bupper=ub, blower=lb) < 0:
            if not self._setup(H, g, A, lb, ub):
                self._model = None
                self.status = -101
                return False
        x, _, flag, _ = self._model.solve()
        self.status = int(flag)
        if flag < 1:
            self._model = None  # a failed workspace is not reused as a warm start
            return False
        self.x[:] = x
        return True

    def reset(self) -> None:
        self._model = None
