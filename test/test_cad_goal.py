"""The goal pose from the mates: CAD poses that violate the file's own mates are solved to the nearest
mate-satisfying pose (the task's goal and line-up base, with a warning); a contradiction exits 2."""
from __future__ import annotations

import runpy
import shutil

import numpy as np
import pytest
import yaml

from cad_steps import CAD, copy_shipped
from etasl_ros_control.cad.analysis.dof_analysis import analyse
from etasl_ros_control.cad.analysis.directions import assembly_directions
from etasl_ros_control.cad.model.geometry import check_assembly
from etasl_ros_control.cad.analysis.goal import solve_goals
from etasl_ros_control.cad.readers.mate_readers import read_mates
from etasl_ros_control.cad.runs.sequence import run_offline
from etasl_ros_control.cad.generation.task_generation import generate_task
from etasl_ros_control.exceptions import CadImportError
from etasl_ros_control.limits import JointLimitsArrays
from etasl_ros_control.nodes.cad_to_task import run as cli
from etasl_ros_control.solver import SolverConfig, TaskSolver
from etasl_ros_control.task import TaskContext
from etasl_ros_control.taskfile import load_task_file


def _plate(tmp_path, shift_x: float, hole2_extra: float = 0.0):
    """plate_two_pins with the plate's entities (its holes and face) ``shift_x`` [m] off its pins."""
    doc = yaml.safe_load((CAD / "plate_two_pins.mates.yaml").read_text())
    for m in doc["mates"]:
        for e in m["entities"]:
            if e["component"] == "plate":
                e["point"][0] += shift_x + (hole2_extra if m["name"] == "Concentric2" else 0.0)
    p = tmp_path / "plate_two_pins.mates.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.mark.slow
def test_goal_of_consistent_files_is_the_cad_pose():
    for name in ("pegbar_calc.txt", "box_corner.mates.yaml", "hinge.step", "pegbar.step"):
        asm = read_mates(CAD / name)
        goals = solve_goals(asm)
        assert {g.status for g in goals.values()} == {"cad"}, name
        for n, g in goals.items():
            assert np.allclose(g.T_asm_goal, asm.components[n].T_asm_comp)


def test_cad_pose_off_its_mates_is_solved_to_the_nearest_pose(tmp_path):
    asm = read_mates(_plate(tmp_path, 0.03))
    g = solve_goals(asm)["plate"]
    assert g.status == "solved"
    assert np.allclose(g.T_asm_goal[:3, 3], [0.05, 0.0, 0.0], atol=1e-9)     # 30 mm back onto the pins
    assert np.allclose(g.T_asm_goal[:3, :3], np.eye(3), atol=1e-9)
    assert g.moved_m == pytest.approx(0.03, abs=1e-9) and g.moved_rad < 1e-9
    assert set(g.violations) == {"Concentric1", "Concentric2"}
    assert g.violations["Concentric1"][0] == pytest.approx(0.03)
    assert all(lin < 1e-9 and ang < 1e-9 for lin, ang in g.residuals.values())


def test_cli_warns_and_the_task_assembles_at_the_solved_goal(tmp_path, capsys):
    src = _plate(tmp_path, 0.03)
    task = tmp_path / "task.py"
    assert cli([str(src), "-o", str(task)]) == 0
    err = capsys.readouterr().err
    assert "warning: component 'plate': the CAD pose does not satisfy Concentric1 by 30 mm" in err
    assert "nearest pose that does (30 mm" in err
    parts = runpy.run_path(str(task), init_globals={"mode": "free"})["PARTS"]
    assert np.allclose(parts["plate"]["insert_goal"], [0.05, 0.0, 0.0], atol=1e-9)
    # free-floating run: the plate ends where its mates hold (the old goal, the CAD pose, was 30 mm off)
    asm = read_mates(src)
    ctx = TaskContext([])
    load_task_file(ctx, str(task), mode="free")
    e = np.zeros(0)
    solver = TaskSolver(ctx, JointLimitsArrays([], e, e, e, e), 0.004, SolverConfig(codegen=False))
    W = np.eye(4)
    W[:3, 3] = [0.5, 0.0, 0.1]
    solver.set_input("base_frame", W)
    S = W @ asm.components["plate"].T_asm_comp
    S[:3, 3] += [0.02, -0.03, 0.2]
    solver.set_input("plate_frame", S)
    solver.start(e, 0.0)
    seq = runpy.run_path(str(task), init_globals={"mode": "free"})["SEQUENCE"]
    res = run_offline(solver, seq, ["plate"], step_timeout=20.0)
    assert res.completed, res.failed_step
    poses = dict(res.trajectory[-1][2])
    poses["base"] = W
    for k, (lin, ang) in check_assembly(asm, poses).items():
        assert lin < 1e-4 and ang < 1e-3, (k, lin, ang)


def test_a_tolerance_conflict_is_a_best_fit(tmp_path):
    g = solve_goals(read_mates(_plate(tmp_path, 0.0, hole2_extra=0.001)))["plate"]
    assert g.status == "best_fit"
    assert g.residuals["Concentric1"][0] + g.residuals["Concentric2"][0] == pytest.approx(0.001, abs=1e-6)


def test_contradicting_mates_exit_2_with_the_reason(tmp_path, capsys):
    src = _plate(tmp_path, 0.0, hole2_extra=0.02)           # holes 120 mm apart, pins 100 mm
    out = tmp_path / "task.py"
    with pytest.raises(CadImportError, match="contradict"):
        solve_goals(read_mates(src))
    assert cli([str(src), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "component 'plate': its mates contradict each other" in err and "Concentric2" in err
    assert not out.exists()


@pytest.mark.slow
def test_step_side_value_moves_the_goal(tmp_path):
    """The side file says 3 mm above the bottom where the CAD pose has 5 mm: the goal is 2 mm deeper."""
    step = copy_shipped("pegbar", tmp_path)
    side = tmp_path / "pegbar.step.yaml"
    side.write_text(side.read_text().replace("value: 5                  # tip 5 mm above the hole bottom",
                                             "value: 3"))
    asm = read_mates(step)
    goals = solve_goals(asm)
    assert goals["peg1"].status == "solved" and goals["peg2"].status == "cad"
    assert goals["peg1"].T_asm_goal[2, 3] == pytest.approx(-0.017, abs=1e-9)
    assert goals["peg1"].violations["Distance1"][0] == pytest.approx(0.002)
    text = generate_task(asm, assembly_directions(asm)[0], analyse(asm), [])
    assert "insert_goal=[0.025, 0.0, -0.017]" in text.replace("\n", " ").replace("  ", " ")


def test_analysis_report_still_lists_the_unsatisfied_mates(tmp_path):
    rep = analyse(read_mates(_plate(tmp_path, 0.03)))
    assert sorted(rep.unsatisfied) == ["1:Concentric1", "2:Concentric2"]
    shutil.rmtree(tmp_path, ignore_errors=True)
