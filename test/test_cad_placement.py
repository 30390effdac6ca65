"""cad.runs.placement: the judge of a simulated assembly run (ROS-free): the scene's released part poses against the
STEP file's CAD poses, within the generated task's tolerances; it fails a part off its pose, a part never
released and a base the scene does not report, naming the part."""
from __future__ import annotations

import numpy as np
import pytest

from cad_steps import CAD
from etasl_ros_control.cad.analysis.pipeline import import_assembly
from etasl_ros_control.cad.runs.placement import judge_placement, task_tolerances
from etasl_ros_control.cad.runs.preview import start_poses
from etasl_ros_control.cad.runs.robot_scene import RobotScene
from etasl_ros_control.cad.generation.task_generation import generate_task, write_task


@pytest.fixture(scope="module")
def pins_lid(tmp_path_factory):
    im = import_assembly(str(CAD / "pins_lid.step"))
    task = tmp_path_factory.mktemp("task") / "pins_lid.py"
    write_task(str(task), generate_task(im.asm, im.directions, im.report, im.asm.assumptions, goals=im.goals))
    return im, task_tolerances(str(task))


def _run(im, off_m: dict | None = None, skip: tuple = ()):
    """Pick every part at its grasp frame and release it at its CAD pose (plus ``off_m`` [m] per part, world)."""
    asm = im.asm
    W = np.eye(4)
    W[:3, 3] = [0.45, 0.0, 0.05]
    Tb_inv = np.linalg.inv(asm.components[asm.base].T_asm_comp)
    sc = RobotScene(asm, {asm.base: W.copy(), **start_poses(asm, im.directions, W, 1)})
    for p in asm.moving():
        if p in skip:
            continue
        sc.update(sc.grasp_pose(p), True)
        T = W @ Tb_inv @ asm.components[p].T_asm_comp
        T[:3, 3] += (off_m or {}).get(p, 0.0)
        sc.update(T @ asm.components[p].T_comp_grasp, True)
        sc.update(T @ asm.components[p].T_comp_grasp, False)
    return sc.state()


def test_tolerances_come_from_the_generated_tasks_monitors(pins_lid):
    im, tol = pins_lid
    assert sorted(tol) == sorted(im.asm.moving())
    for t_m, t_rad in tol.values():                 # TOL_FINE (pick) + insert_tol; 2 * TOL_FINE / 0.1 m/rad
        assert t_m == pytest.approx(1e-4 + 1e-5) and t_rad == pytest.approx(2e-3)


def test_every_part_at_its_cad_pose_is_placed(pins_lid):
    im, tol = pins_lid
    v = judge_placement(im.asm, _run(im), tol)
    assert v["success"] and v["reason"] is None
    assert (v["parts_asked"], v["parts_released"], v["parts_placed"]) == (3, 3, 3)
    assert max(r["position_error_m"] for r in v["parts"].values()) < 1e-9


def test_a_part_off_its_pose_or_never_released_fails_naming_it(pins_lid):
    im, tol = pins_lid
    v = judge_placement(im.asm, _run(im, off_m={"pin2": np.array([0.0, 3e-4, 0.0])}), tol)
    assert not v["success"] and v["parts_placed"] == 2 and v["parts_released"] == 3
    assert v["parts"]["pin2"]["position_error_m"] == pytest.approx(3e-4, rel=1e-6)
    assert "pin2 (0.3 mm" in v["reason"] and "pin1" not in v["reason"]
    v = judge_placement(im.asm, _run(im, skip=("lid",)), tol)
    assert not v["success"] and v["parts_released"] == 2 and "lid (not released)" in v["reason"]
    st = _run(im)
    del st["parts"][im.asm.base]
    v = judge_placement(im.asm, st, tol)
    assert not v["success"] and "no pose of the base 'base'" in v["reason"]
