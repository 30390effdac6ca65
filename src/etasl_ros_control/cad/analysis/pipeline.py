"""One import path for every user of a CAD file: read, plan the order, analyse, solve the goals, directions.

``cad_to_task``, the preview and the robot scene all go through :func:`import_assembly`, so the
order, the base part and the directions are the same wherever the file is used.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .dof_analysis import DofReport, analyse
from .assembly_plan import AssemblyPlan, apply_plan, plan_assembly
from .directions import Direction, assembly_directions
from .goal import Goal, solve_goals
from ..readers.mate_readers import read_mates
from ..model.assembly import Assembly

__all__ = ["Imported", "import_assembly"]


@dataclasses.dataclass
class Imported:
    """A CAD file read and planned: the assembly (components in assembly order, the base fixed), its plan,
    DOF report, goal poses, insertion directions and the notes made on the way."""

    asm: Assembly
    plan: AssemblyPlan
    report: DofReport
    goals: dict[str, Goal]
    directions: dict[str, Direction]
    notes: list[str]


def import_assembly(path: str, side: str | None = None, base: str | None = None) -> Imported:
    """Read ``path`` (any mate file or STEP), plan its order (``base``: --base), analyse it.

    Raises:
        CadImportError: a bad file, no assembly order, contradicting mates.
    """
    asm = read_mates(path, side)
    plan = plan_assembly(asm, base)
    apply_plan(asm, plan)
    report = analyse(asm)
    goals = solve_goals(asm)
    planned = {p: (r, plan.why[p]) for p, r in plan.removal.items()}
    dirs, notes = assembly_directions(asm, planned)
    notes += _default_grasps(asm, dirs)
    return Imported(asm, plan, report, goals, dirs, notes)


def _default_grasps(asm: Assembly, dirs: dict[str, Direction]) -> list[str]:
    """A STEP part without a grasp frame (side file) is held at the middle of its end along the removal
    direction, tool z along the insertion direction (into the part): a top-down pick for a part inserted
    downwards, instead of the part origin (which may lie inside the part, tool z anywhere)."""
    notes = []
    for name, d in dirs.items():
        comp = asm.components[name]
        default = f"component '{name}': grasp frame at the part origin (identity)"
        if comp.brep is None or default not in asm.assumptions:
            continue
        from .sweep_directions import _bbox
        lo, hi = (v * 1e-3 for v in _bbox(comp.brep.part.shape))        # part frame [m]
        r_part = comp.T_asm_comp[:3, :3].T @ d.removal
        centre = 0.5 * (lo + hi)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        grasp_point = centre + r_part * (float(np.max(corners @ r_part)) - float(centre @ r_part))
        z = -r_part / np.linalg.norm(r_part)
        x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = grasp_point
        comp.T_comp_grasp = T
        asm.assumptions.remove(default)
        notes.append(f"component '{name}': grasp frame at the middle of its end along the removal direction "
                     f"({[round(float(v), 6) for v in grasp_point]} m in the part frame), tool z along the "
                     "insertion direction (no grasp in a side file)")
    return notes
