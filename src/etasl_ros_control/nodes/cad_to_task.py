"""``cad_to_task``: a mate file in, an editable eTaSL task file out.

Usage::

    rosrun etasl_ros_control cad_to_task <mates file> -o <task file> [--format py|lua] [--side <side.yaml>]
        [--base NAME] [--neutral <out.yaml>] [--report-json <out.json>]

The task file's language follows the ``-o`` suffix (``.lua``: eTaSL Lua, else Python);
``--format`` overrides it.

Reads ``<asm>.mates.yaml``/``.json`` (neutral), the thesis exporter's
``<asm>_calc.txt`` / ``<asm>_read.txt`` (with ``<asm>_side.yaml`` next to it
when present) or a STEP assembly ``<asm>.step``/``.stp`` (mates inferred from
the geometry, ``<asm>.step.yaml`` as its side file), prints the DOF report
("DOF removed", "DOF left" per component pair) and every assumption made,
warns (stderr) where the CAD poses violate the mates (the goal is then solved
from them, :mod:`..cad.analysis.goal`), and writes the task file (overwriting it).
``--neutral`` also writes the assembly in the neutral format (the converter);
``--report-json`` the report as JSON (:mod:`..cad.generation.plan_report`: parts, base, pairs,
removal directions, blocked_by, sequence, precedence, goals of the free DOFs).
The assembly order and the base part come from :mod:`..cad.analysis.assembly_plan`.
Exit code 0 on success, 2 on a bad file (``file:line: reason``, nothing
written); a closed stdout is not an error.

``rosrun etasl_ros_control cad_to_task sequence _task_file:=<task file>`` runs
the task's SMACH sequence as a ROS node instead (:mod:`..cad.runs.ros_sequence`);
``cad_to_task preview _mates:=<file>`` a free-floating run with the parts drawn
in rviz and the kinematic check (:mod:`..cad.runs.preview`); ``cad_to_task robot_scene
_mates:=<file>`` the parts in front of a robot, moved by its gripper and judged by
the mates (:mod:`..cad.runs.robot_scene`, ``cad_assembly.launch scene:=robot``).
"""
from __future__ import annotations

import argparse
import sys
from typing import Sequence

from ..exceptions import CadImportError, EtaslError
from ..launching import strip_ros_args

__all__ = ["main", "run"]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="cad_to_task", description="CAD mates -> eTaSL task file")
    ap.add_argument("mates", help="<asm>.mates.yaml|.json, <asm>_calc.txt, <asm>_read.txt or <asm>.step|.stp")
    ap.add_argument("-o", "--output", help="task file to write (overwritten)")
    ap.add_argument("--side", help="side file: exporter files <asm>_side.yaml, STEP <asm>.step.yaml (the defaults)")
    ap.add_argument("--base", help="the fixed (base) part (default: the file's, else the part with the most "
                                   "contacts, then the largest volume)")
    ap.add_argument("--neutral", help="also write the assembly in the neutral format to this file")
    ap.add_argument("--report-json", help="also write the report (parts, base, pairs, removal directions, "
                                          "sequence, precedence, goals) as JSON to this file")
    ap.add_argument("--format", choices=("py", "lua"), help="task file language (default: from the -o suffix)")
    ap.add_argument("--urdf", help="STEP only: also write a URDF of the assembly at its goal poses, the parts' "
                                   "STL meshes (in <urdf>_meshes/) as visual and collision geometry")
    return ap


def _print_report(im, report: dict, directions_text: list[str], assumptions: list[str]) -> None:
    from ..cad.analysis.dof_analysis import format_report
    from ..cad.generation.plan_report import format_plan
    print(format_report(im.report))
    print("Insertion directions (assembly frame):")
    for line in directions_text:
        print(line)
    for line in format_plan(report, im.plan):
        print(line)
    print("Assumptions:")
    for x in assumptions or ["(none)"]:
        print(f"  - {x}")


def _write_outputs(a, im, assumptions: list[str]) -> int:
    from ..cad.readers.neutral import save_neutral
    from ..cad.generation.task_generation import generate_lua_task, generate_task, task_format, write_task
    if a.neutral:
        save_neutral(im.asm, a.neutral)
        print(f"wrote {a.neutral}")
    if a.urdf:
        from pathlib import Path

        from ..cad.generation.meshing import assembly_urdf, write_part_meshes
        if not any(c.brep is not None for c in im.asm.components.values()):
            print(f"cad_to_task: {a.mates}: --urdf needs a STEP assembly (a mate file has no part shapes)",
                  file=sys.stderr)
            return 2
        files = write_part_meshes(im.asm, Path(a.urdf).with_name(Path(a.urdf).stem + "_meshes"))
        Path(a.urdf).write_text(assembly_urdf(im.asm, files, {n: g.T_asm_goal for n, g in im.goals.items()}))
        print(f"wrote {a.urdf} (meshes in {Path(a.urdf).stem}_meshes/)")
    if a.output:
        gen = generate_lua_task if task_format(a.output, a.format) == "lua" else generate_task
        write_task(a.output, gen(im.asm, im.directions, im.report, assumptions, source=a.mates, goals=im.goals))
        print(f"wrote {a.output}")
    return 0


def run(argv: Sequence[str]) -> int:
    from ..cad.analysis.goal import format_goals
    from ..cad.analysis.pipeline import import_assembly
    from ..cad.generation.plan_report import plan_report, write_json
    ap = _parser()
    a = ap.parse_args(strip_ros_args(argv))
    if not a.output and not a.neutral and not a.urdf and not a.report_json:
        ap.error("give -o <task file> and/or --neutral <file> / --urdf <file> / --report-json <file>")
    try:
        im = import_assembly(a.mates, a.side, a.base)
        report = plan_report(im)
    except CadImportError as e:
        print(f"cad_to_task: {e}", file=sys.stderr)
        return 2
    except EtaslError as e:
        print(f"cad_to_task: {a.mates}: {e}", file=sys.stderr)
        return 2
    assumptions = list(im.asm.assumptions) + [x for x in im.notes if x not in im.asm.assumptions]
    warnings = format_goals(im.goals)
    for w in warnings:
        print(f"cad_to_task: {a.mates}: {w}", file=sys.stderr)
    assumptions += [w[len("warning: "):] for w in warnings]
    dirs = [f"  {n}: {[round(float(v), 6) + 0.0 for v in d.insertion]}, standoff {d.standoff:.3f} m ({d.source}"
            f"{', path checked against the geometry' if d.checked else ''})" for n, d in im.directions.items()]
    _print_report(im, report, dirs, assumptions)
    if a.report_json:
        write_json(a.report_json, report)
        print(f"wrote {a.report_json}")
    return _write_outputs(a, im, assumptions)


class _PipeTolerantStdout:
    """stdout that takes a closed pipe (``cad_to_task ... | head``) as "nobody reads any more", not as an error."""

    def __init__(self, stream):
        self._s = stream
        self._closed = False

    def _gone(self) -> None:
        import os
        self._closed = True
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, self._s.fileno())     # nothing left to flush at exit either
        os.close(devnull)

    def write(self, text: str) -> int:
        if not self._closed:
            try:
                return self._s.write(text)
            except BrokenPipeError:
                self._gone()
        return len(text)

    def flush(self) -> None:
        if not self._closed:
            try:
                self._s.flush()
            except BrokenPipeError:
                self._gone()

    def __getattr__(self, name):
        return getattr(self._s, name)


def main() -> None:
    sys.stdout = _PipeTolerantStdout(sys.stdout)
    argv = strip_ros_args(sys.argv[1:])
    if argv[:1] == ["sequence"]:
        # the generated task's SMACH sequence as a ROS node (see nodes.cad_sequence, cad.runs.ros_sequence; launch/cad_assembly.launch)
        from .cad_sequence import main as sequence_main
        sequence_main()
        return
    if argv[:1] == ["robot_scene"]:
        # the parts in front of any robot, moved by its gripper (see nodes.cad_robot_scene, cad.runs.robot_scene; launch/cad_assembly.launch)
        from .cad_robot_scene import main as robot_scene_main
        robot_scene_main()
        return
    if argv[:1] == ["preview"]:
        # free-floating run with the parts drawn in rviz (see nodes.cad_preview, cad.runs.preview; launch/cad_assembly.launch)
        from .cad_preview import main as preview_main
        preview_main()
        return
    sys.exit(run(sys.argv[1:]))
