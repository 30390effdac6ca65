"""The goal (assembled) pose of every part, solved from its mates starting at the CAD pose.

A CAD file's poses need not satisfy its own mates (a hand-edited mate file,
an exporter rounding, a part dragged after mating). The task must end where
the *mates* hold, so per moving part, in assembly order, with the parts
placed before it at their goals: Gauss-Newton on all its mate rows with
those parts, from the CAD pose, with minimum-norm steps (the nearest pose
that satisfies the mates, to first order). Outcomes (:class:`Goal`):

* ``cad``: the CAD pose satisfies the mates (moved < 1e-9);
* ``solved``: moved to the nearest mate-satisfying pose; the mates the CAD
  pose violated, and by how much, are in ``violations`` (a warning);
* ``best_fit``: the mates conflict within a tolerance (best fit residual <=
  :data:`MAX_CONFLICT_M` / :data:`MAX_CONFLICT_RAD`: e.g. a hole 1 mm off its
  pin): the least-squares pose, the residual shared by the soft mates;
* otherwise :func:`solve_goals` raises :class:`CadImportError` (the mates
  contradict each other, or the iteration does not converge).
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from ...exceptions import CadImportError
from ...expressions import vector
from ...task.context import TaskContext
from .dof_analysis import _displaced, _pose_expr, apply_mate_call, mate_call, rows_latched_at_zero
from ..model.geometry import mate_error, resolve_mate
from ..model.assembly import Assembly, Mate

__all__ = ["Goal", "solve_goals", "MAX_CONFLICT_M", "MAX_CONFLICT_RAD", "format_goals"]

MAX_CONFLICT_M = 2e-3       #: [m] a best-fit residual up to this is a tolerance conflict (soft mates share it)
MAX_CONFLICT_RAD = 0.02     #: [rad]
SATISFIED = 1e-7            #: [m, rad] a mate within this holds


@dataclasses.dataclass
class Goal:
    """Goal pose of one part.

    Attributes:
        T_asm_goal: the pose [4x4, m] the insertion ends at (assembly frame).
        status: cad, solved or best_fit.
        moved_m, moved_rad: distance of the goal from the CAD pose.
        violations: {mate: (linear [m], angular [rad])} at the CAD pose (only the violated ones).
        residuals: {mate: (linear, angular)} at the goal (best_fit: the shared conflict).
    """

    component: str
    T_asm_goal: np.ndarray
    status: str
    moved_m: float
    moved_rad: float
    violations: dict[str, tuple[float, float]]
    residuals: dict[str, tuple[float, float]]


def _errors(asm: Assembly, mates: list[Mate], poses: dict[str, np.ndarray]) -> dict[str, tuple[float, float]]:
    out = {}
    for m in mates:
        rm = resolve_mate(m)
        ends = []
        for i in (rm.ia, rm.ib):
            e = m.entities[i]
            pc, dc = e.in_component(asm.components[e.component].T_asm_comp)
            T = poses[e.component]
            ends.append((T[:3, :3] @ pc + T[:3, 3], T[:3, :3] @ dc))
        key, k = m.name, 2
        while key in out:                      # mate names may repeat (exporter files)
            key, k = f"{m.name}#{k}", k + 1
        out[key] = mate_error(rm, ends[0][0], ends[0][1], ends[1][0], ends[1][1])
    return out


def _rows(asm: Assembly, mov: str, mates: list[Mate], poses: dict[str, np.ndarray]) -> ca.Function:
    """Function x (6: translation, small rotations) -> (rows, Jacobian) of ``mates`` of part ``mov``."""
    ctx = TaskContext([], name=f"goal_{mov}")
    x = [ctx.feature_variable(f"x{i}") for i in range(6)]
    T0 = asm.components[mov].T_asm_comp
    T_mov = _pose_expr(x, T0)
    for m in mates:
        pts, drs = [], []
        for e in m.entities:
            pc, dc = e.in_component(asm.components[e.component].T_asm_comp)
            if e.component == mov:
                pts.append(T_mov * vector(*pc))
                drs.append(T_mov.rot * vector(*dc))
            else:
                T = poses[e.component]
                pts.append(vector(*(T[:3, :3] @ pc + T[:3, 3])))
                drs.append(vector(*(T[:3, :3] @ dc)))
        apply_mate_call(ctx, mate_call(m), m.name, pts, drs, priority=2)
    xs, vals = rows_latched_at_zero(ctx)
    return ca.Function("f", [xs], [vals, ca.jacobian(vals, xs)])


def solve_goals(asm: Assembly) -> dict[str, Goal]:
    """Goal pose of every moving part (see module doc).

    Raises:
        CadImportError: a part's mates cannot be solved (contradiction, no convergence).
    """
    poses = {c.name: c.T_asm_comp for c in asm.components.values() if c.fixed}
    goals: dict[str, Goal] = {}
    for mov in asm.moving():
        T0 = asm.components[mov].T_asm_comp
        mates = [m for m in asm.mates_of(mov)
                 if all(e.component == mov or e.component in poses for e in m.entities)]
        if not mates:
            poses[mov] = T0
            goals[mov] = Goal(mov, T0, "cad", 0.0, 0.0, {}, {})
            continue
        here = dict(poses, **{mov: T0})
        before = _errors(asm, mates, here)
        fun = _rows(asm, mov, mates, poses)
        x = np.zeros(6)
        for _ in range(50):
            v, J = (np.array(a, dtype=float) for a in fun(x))
            v = v.ravel()
            if not np.all(np.isfinite(v)) or not np.all(np.isfinite(J)):
                raise CadImportError(asm.source, None, f"component '{mov}': its mates cannot be solved from the CAD "
                                                       "pose (non-finite rows)")
            if np.max(np.abs(v), initial=0.0) < 1e-13:
                break
            dx = np.linalg.lstsq(J, -v, rcond=1e-10)[0]
            x += dx
            if np.linalg.norm(dx) < 1e-14:
                break
        if not np.all(np.isfinite(x)):
            raise CadImportError(asm.source, None, f"component '{mov}': the mate solve diverged")
        T = _displaced(T0, x)
        after = _errors(asm, mates, dict(poses, **{mov: T}))
        lin = max((a for a, _ in after.values()), default=0.0)
        ang = max((b for _, b in after.values()), default=0.0)
        moved_m = float(np.linalg.norm(T[:3, 3] - T0[:3, 3]))
        Rrel = T[:3, :3] @ T0[:3, :3].T
        moved_rad = float(np.arccos(np.clip((np.trace(Rrel) - 1) / 2, -1.0, 1.0)))
        viol = {k: e for k, e in before.items() if e[0] > SATISFIED or e[1] > SATISFIED}
        if lin > MAX_CONFLICT_M or ang > MAX_CONFLICT_RAD:
            worst = ", ".join(f"{k} ({a * 1e3:.3g} mm, {b:.3g} rad)" for k, (a, b) in after.items()
                              if a > SATISFIED or b > SATISFIED)
            raise CadImportError(asm.source, None, f"component '{mov}': its mates contradict each other: the best "
                                                   f"fit leaves {worst} (more than {MAX_CONFLICT_M * 1e3:g} mm / "
                                                   f"{MAX_CONFLICT_RAD:g} rad: not a tolerance conflict)")
        if lin > SATISFIED or ang > SATISFIED:
            status = "best_fit"
        elif viol:
            status = "solved"
        else:
            status, T = "cad", T0
        goals[mov] = Goal(mov, T, status, moved_m if status != "cad" else 0.0,
                          moved_rad if status != "cad" else 0.0, viol, after)
        poses[mov] = T
    return goals


def format_goals(goals: dict[str, Goal]) -> list[str]:
    """Warning lines for the goals that are not the CAD pose."""
    out = []
    for g in goals.values():
        if g.status == "cad":
            continue
        v = ", ".join(f"{k} by {a * 1e3:.3g} mm / {b:.3g} rad" for k, (a, b) in g.violations.items())
        if g.status == "solved":
            out.append(f"warning: component '{g.component}': the CAD pose does not satisfy {v}; the goal is the "
                       f"nearest pose that does ({g.moved_m * 1e3:.3g} mm, {g.moved_rad:.3g} rad from the CAD pose)")
        else:
            r = ", ".join(f"{k} {a * 1e3:.3g} mm / {b:.3g} rad" for k, (a, b) in g.residuals.items()
                          if a > SATISFIED or b > SATISFIED)
            out.append(f"warning: component '{g.component}': its mates conflict; the goal is their best fit "
                       f"({g.moved_m * 1e3:.3g} mm, {g.moved_rad:.3g} rad from the CAD pose), leaving {r}"
                       + (f" (CAD pose: {v})" if v else ""))
    return out
