"""Common base of the QP backends."""
from __future__ import annotations

import numpy as np


class QpBackend:
    name = "base"

    def __init__(self, n: int, m: int):
        self.n, self.m = n, m
        self.x = np.zeros(n)
        self.status = 0

    def solve(self, H: np.ndarray, g: np.ndarray, A: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the warm start."""
