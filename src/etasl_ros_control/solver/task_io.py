"""The inputs and outputs of a :class:`~.task_solver.TaskSolver`: typed, range-checked task inputs written
into the cycle's parameter vector, outputs and the last cycle's QP read back.

A mixin of ``TaskSolver``: it works on the solver's evaluator ``ev`` and ``layout``. Units as the task
declares them (Frame origin [m], Twist [m/s, rad/s], Wrench [N, N m]).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import InputError
from ..qp.problem import Layout
from ..task.context import TaskContext
from ..task.values import default_range, write_value

__all__ = ["TaskIO"]


class TaskIO:
    """Task inputs (set, ranged, read back), outputs, row values and the last cycle's QP data."""

    def _setup_inputs(self, ctx: TaskContext, layout: Layout) -> None:
        """Input/output types, the input views into the parameter vector (set to their defaults), ranges."""
        self.input_types = {name: spec.type for name, spec in ctx.inputs.items()}
        self.output_types = {name: type_name for name, (type_name, _) in layout.output_slices.items()}
        self._input_views = {n: self.ev.p[sl] for n, sl in layout.input_slices.items()}
        #: plausible range per input (task/values.py); set_input rejects values outside it
        self.input_ranges = {name: default_range(type_name) for name, type_name in self.input_types.items()}
        for name, spec in ctx.inputs.items():
            self._input_views[name][:] = spec.default


    def set_input(self, name: str, value: Any) -> None:
        """Set a task input; raises InputError (the previous value is kept): unknown name, wrong
        shape, NaN/inf, not a rotation, outside the input's plausible range."""
        type_name = self.input_types.get(name)
        if type_name is None:
            raise InputError(f"unknown input '{name}'; inputs: {', '.join(self.input_types) or '(none)'}")
        write_value(type_name, value, name, self._input_views[name], self.input_ranges[name])

    def set_input_range(self, name: str, linear: float, angular: float | None = None) -> None:
        """Plausible range of input ``name``: max |translational component| (Scalar: |value|; Vector;
        Frame origin [m]; Twist linear [m/s]; Wrench force [N]) and, for Twist/Wrench, max |rotational
        component| [rad/s, N m] (default: the type's). Raises InputError for an unknown input or a bad range."""
        type_name = self.input_types.get(name)
        if type_name is None:
            raise InputError(f"unknown input '{name}'; inputs: {', '.join(self.input_types) or '(none)'}")
        if type_name == "Rotation":
            raise InputError(f"input '{name}': a Rotation has no range (it must be orthonormal)")
        vals = [linear] + ([angular] if angular is not None else [])
        if any(isinstance(x, bool) or not isinstance(x, (int, float)) or not x > 0 for x in vals):
            raise InputError(f"input '{name}': a range must be positive numbers, got {vals!r}")
        if type_name in ("Twist", "Wrench"):
            self.input_ranges[name] = (float(linear), float(angular if angular is not None
                                                             else default_range(type_name)[1]))
        else:
            self.input_ranges[name] = (float(linear),)

    def get_input(self, name: str) -> np.ndarray:
        return self.ev.p[self.layout.input_slices[name]].copy()

    def output(self, name: str) -> np.ndarray:
        """Flat value of output ``name`` from the last evaluation (a copy)."""
        _, sl = self.layout.output_slices[name]
        return self.ev.out[sl].copy()

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        return {n: self.ev.out[sl].copy() for n, (_, sl) in self.layout.output_slices.items()}

    @property
    def row_values(self) -> np.ndarray:
        """Constraint row values (expr - target for equalities) in ``ctx.rows`` order."""
        out = np.empty(len(self._row_order))
        out[self._row_order] = self.ev.rows
        return out

    @property
    def singularity_damping(self) -> float:
        """The singularity-robust regularisation of the last evaluation (0 away from singularities)."""
        return float(self.ev.damping[0])

    def qp_data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Copies of the last evaluated cycle QP: H, g, A, lb, ub (conventions of qp/backends/base.py)."""
        ev = self.ev
        return ev.H.copy(), ev.g.copy(), ev.A.copy(), ev.lb.copy(), ev.ub.copy()
