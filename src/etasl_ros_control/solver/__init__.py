"""The eTaSL-style solver: one QP per control cycle for joint (and feature) velocities.

``task_solver``: :class:`TaskSolver`, the QP cycle (start with feature initialisation, update per
cycle, the relaxed and braking fallbacks, fault counts); ``task_io``: its inputs and outputs;
``group_switching``: its groups, prepared activate_cmd switches and monitor events; ``activate_cmd``:
the command strings parsed (:func:`parse_activate_cmd`, :class:`GroupSwitch`).
"""
from .activate_cmd import MAX_CMD_LENGTH, MAX_CMD_TOKENS, GroupSwitch, parse_activate_cmd
from .task_solver import SolverConfig, StepStatus, TaskSolver

__all__ = ["GroupSwitch", "MAX_CMD_LENGTH", "MAX_CMD_TOKENS", "StepStatus", "SolverConfig", "TaskSolver",
           "parse_activate_cmd"]
