"""The report of ``cad_to_task --report-json``: what a program reads, and the same as printed lines.

Keys (issue 25): ``parts`` (every part, assembly order), ``base``, ``pairs`` [{a, b, mates,
dof_removed, dof_left, free}], ``removal_directions`` {part: [[x, y, z], ...]} (unit, assembly
frame, the used one first), ``blocked_by`` {part: [...]} (the parts blocking its removal direction
in the complete assembly), ``sequence`` (every part, the base first), ``precedence`` [[before,
after], ...], ``goals`` {part: {dof: value}} (the DOFs the mates leave free, with the value the
task drives them to: [m] for a translation, [rad] for a rotation, base frame).
"""
from __future__ import annotations

from typing import Any

from ..analysis.free_dofs import free_dofs
from ...jsonfile import write_json

__all__ = ["plan_report", "format_plan", "write_json"]   # write_json: the CAD flow's one JSON writer


def _r(x: float) -> float:
    return round(float(x), 9) + 0.0


def plan_report(im) -> dict[str, Any]:
    """The report dict of an :class:`~..analysis.pipeline.Imported` assembly."""
    plan = im.plan
    free = free_dofs(im.asm, im.goals)
    return {
        "parts": list(im.asm.components),
        "base": plan.base,
        "pairs": [{"a": p.reference, "b": p.moving, "mates": [m.name for m in p.mates], "dof_removed": p.removed,
                   "dof_left": p.left, "free": list(p.free_motions) if p.left else []} for p in im.report.pairs],
        "removal_directions": {p: [[_r(v) for v in r] for r in rs] for p, rs in plan.free.items()},
        "blocked_by": {p: list(b) for p, b in plan.blocked_by.items()},
        "sequence": list(plan.sequence),
        "precedence": [[a, b] for a, b in plan.precedence],
        "goals": {p: {d.name: _r(d.value) for d in ds} for p, ds in free.items()},
    }


def format_plan(rep: dict[str, Any], plan) -> list[str]:
    """The plan part of the printed report (the JSON's content, with why the base and the order were chosen)."""
    out = [f"Assembly plan: base '{rep['base']}' ({plan.base_reason})",
           f"  sequence: {' -> '.join(rep['sequence'])} ({plan.reorientations} re-orientation(s), "
           f"{plan.grasp_changes} grasp change(s))",
           f"  precedence: {', '.join(f'{a} before {b}' for a, b in rep['precedence']) or '(none)'}"]
    for p in rep["sequence"][1:]:
        dirs = "; ".join(str(d) for d in rep["removal_directions"].get(p, []))
        blk = rep["blocked_by"].get(p) or []
        out.append(f"  {p}: removal directions {dirs}" + (f"; blocked by {', '.join(blk)} in the complete assembly"
                                                          if blk else ""))
    out.append("Free DOFs driven to their CAD values (goals, base frame, m / rad):")
    for p, g in rep["goals"].items():
        out.append(f"  {p}: " + (", ".join(f"{k} = {v:.6g}" for k, v in g.items()) or "(none: the mates fix it)"))
    return out
