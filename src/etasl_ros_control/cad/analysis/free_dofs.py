"""The DOFs a part's mates leave free, and their goal values from the CAD pose (so the task drives every DOF).

Per moving part, in assembly order, with the parts before it at their goals: the Jacobian of all its
mate rows (6 columns: translation x, y, z [m] and small rotations about x, y, z [rad] at the part
origin, assembly axes); its null space is what the mates leave free. The basis is taken along the
assembly axes where the null space holds one (a pin: translation x, rotation x), else the remaining
null vectors. The value of each is read from the goal pose (:mod:`.goal`: the CAD pose projected
onto the mates' solution), in the base part's frame: a translation's coordinate [m] along its axis,
a rotation's twist angle [rad] about its axis. The generated task drives each such DOF to that value
while the mates insert the part, so it ends where the CAD assembly has it.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation as SciRot

from .goal import Goal, _rows
from ..model.assembly import Assembly

__all__ = ["FreeDof", "free_dofs"]

_NAMES = ("translation x", "translation y", "translation z", "rotation x", "rotation y", "rotation z")


@dataclasses.dataclass
class FreeDof:
    """One free DOF of a part: ``twist`` (t [m], w [rad]: 6 numbers, assembly frame), its name and goal value.

    value: along t [m] for a translation, the twist angle about w [rad] for a rotation (base frame)."""

    name: str
    twist: np.ndarray
    value: float


def _null_basis(J: np.ndarray) -> list[tuple[str, np.ndarray]]:
    if J.size == 0:
        return [(n, np.eye(6)[i]) for i, n in enumerate(_NAMES)]
    _, s, vt = np.linalg.svd(J)
    rank = int(np.sum(s > 1e-8 * max(1.0, s[0]))) if s.size else 0
    N = vt[rank:].T                       # 6 x k, orthonormal null space
    out: list[tuple[str, np.ndarray]] = []
    for i, n in enumerate(_NAMES):        # axis motions that lie in the null space
        e = np.eye(6)[i]
        if np.linalg.norm(N.T @ e) > 1 - 1e-9:
            out.append((n, e))
    rest = N - sum(np.outer(v, v) @ N for _, v in out) if out else N
    u, s2, _ = np.linalg.svd(rest) if rest.size else (None, np.zeros(0), None)
    for j in range(N.shape[1] - len(out)):
        v = u[:, j]
        v = v / v[np.argmax(np.abs(v))]
        name = " + ".join(f"{v[i]:.3g} {_NAMES[i]}" if abs(v[i] - 1) > 1e-9 else _NAMES[i]
                          for i in range(6) if abs(v[i]) > 1e-9)
        out.append((name, v / np.linalg.norm(v)))
    return out


def _value(twist: np.ndarray, T_base_goal: np.ndarray, R_base_asm: np.ndarray) -> float:
    t, w = R_base_asm @ twist[:3], R_base_asm @ twist[3:]
    if np.linalg.norm(w) < 1e-12:
        return float(np.dot(t, T_base_goal[:3, 3]) / np.dot(t, t))
    q = SciRot.from_matrix(T_base_goal[:3, :3]).as_quat()       # x, y, z, w
    axis = w / np.linalg.norm(w)
    return float(2.0 * np.arctan2(np.dot(q[:3], axis), q[3]))


def free_dofs(asm: Assembly, goals: dict[str, Goal]) -> dict[str, list[FreeDof]]:
    """{moving part: its free DOFs with their goal values} (parts whose mates fix them have an empty list)."""
    poses = {c.name: c.T_asm_comp for c in asm.components.values() if c.fixed}
    T_asm_base = asm.components[asm.base].T_asm_comp
    R_base_asm = T_asm_base[:3, :3].T
    out: dict[str, list[FreeDof]] = {}
    for mov in asm.moving():
        mates = [m for m in asm.mates_of(mov) if all(e.component == mov or e.component in poses for e in m.entities)]
        if mates:
            _, J = (np.array(a, dtype=float) for a in _rows(asm, mov, mates, poses)(np.zeros(6)))
        else:
            J = np.zeros((0, 6))
        T_base_goal = np.linalg.inv(T_asm_base) @ goals[mov].T_asm_goal
        out[mov] = [FreeDof(n, v, _value(v, T_base_goal, R_base_asm)) for n, v in _null_basis(J)]
        poses[mov] = goals[mov].T_asm_goal
    return out
