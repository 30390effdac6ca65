"""Running a generated task's sequence offline (free-floating check; the SMACH machine: :mod:`.ros_sequence`).

A sequence is a list of ``(group, event, gripper)`` steps (``SEQUENCE`` of a
generated task file): activate ``group`` (deactivating the previous step's
group), wait for ``event`` on the task's monitors, then do ``gripper``
("open", "close" or None).
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from ...exceptions import TaskDefinitionError

__all__ = ["Step", "OfflineResult", "run_offline", "frame_from_flat"]

Step = tuple  # (group, event, gripper)


def frame_from_flat(flat: np.ndarray) -> np.ndarray:
    """4x4 transform from a Frame output (column-major rotation, then origin)."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(flat[:9]).reshape(3, 3, order="F")
    T[:3, 3] = flat[9:12]
    return T


@dataclasses.dataclass
class OfflineResult:
    """Outcome of :func:`run_offline`.

    Attributes:
        completed: every step's event arrived.
        time: task time at the end [s].
        step_times: task time at which each step ended [s].
        failed_step: the step that timed out (None when completed).
        trajectory: per cycle (time [s], current group, {part: 4x4 pose}) samples, every ``sample_every`` cycles.
    """

    completed: bool
    time: float
    step_times: list[float]
    failed_step: str | None
    trajectory: list[tuple[float, str, dict[str, np.ndarray]]]


def run_offline(solver, steps: Sequence[Step], parts: Sequence[str], q: np.ndarray | None = None,
                step_timeout: float = 20.0, sample_every: int = 5) -> OfflineResult:
    """Run the sequence on a started :class:`~etasl_ros_control.solver.TaskSolver` (no robot: q fixed).

    Args:
        solver: started solver of a task in free mode.
        parts: part names whose ``<part>_pose`` outputs are sampled.
        step_timeout: task time allowed per step [s].
    """
    q = np.zeros(solver.nq) if q is None else q
    dt = solver.dt
    t = 0.0
    prev = None
    times: list[float] = []
    traj: list = []
    cycle = 0
    for group, event, _gripper in steps:
        cmd = f"+{group}" + (f" -{prev}" if prev else "")
        ok, err = solver.activate_cmd(cmd)
        if not ok:
            raise TaskDefinitionError(f"SEQUENCE step '{group}': activate_cmd('{cmd}') refused: {err}")
        t_end = t + step_timeout
        done = False
        while t < t_end:
            t += dt
            solver.update(q, t)
            cycle += 1
            if cycle % sample_every == 0:
                traj.append((t, group, {p: frame_from_flat(solver.output(p + "_pose")) for p in parts}))
            if event in solver.events:
                done = True
                break
        traj.append((t, group, {p: frame_from_flat(solver.output(p + "_pose")) for p in parts}))
        if not done:
            return OfflineResult(False, t, times, group, traj)
        times.append(t)
        prev = group
    if prev:
        solver.activate_cmd(f"-{prev}")
    return OfflineResult(True, t, times, None, traj)
