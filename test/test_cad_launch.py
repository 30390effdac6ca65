"""The peg bar end to end on the ROS stack: launch/cad_assembly.launch (mate file -> task -> SMACH) in the
simulated cell, free-running (integrator + /use_sim_time), h6 pegs: the scene reports 5 insertions.

The peg bar runs as the rostest test/cad_assembly.test (its check node asserts the 5 insertions; the
sequence also writes its result, with the scene's state, to a file read here); the free-floating
assemblies through roslaunch on their own master port with exit_on_done:=true.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE, free_port

from etasl_ros_control.launching import isolated_ros_env, run_launch, stop_process_group

pytestmark = pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")
REPO = Path(__file__).resolve().parents[1]
CAD = REPO / "config" / "cad"


@pytest.mark.timeout(300)
def test_cad_assembly_rostest_inserts_the_peg_bar(tmp_path):
    """rostest test/cad_assembly.test (as catkin_make run_tests runs it), with free device ports."""
    result = tmp_path / "result.json"
    env = isolated_ros_env(free_port(), str(tmp_path / "ros"))
    env["ROS_TEST_RESULTS_DIR"] = str(tmp_path / "test_results")
    p = subprocess.Popen(["rostest", "etasl_ros_control", "cad_assembly.test", f"gripper_port:={free_port()}",
                          f"netft_port:={free_port(2)}", f"result_file:={result}"], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=280)
    finally:
        stop_process_group(p, 20.0)
    assert p.returncode == 0 and "SUCCESS" in out, out[-3000:]
    assert result.exists(), "the sequence wrote no result"
    res = json.loads(result.read_text())
    assert res["outcome"] == "succeeded", res["reason"]
    pegs = res["scene"]["pegs"]
    assert [pegs[f"peg_{i}"]["passed"] for i in range(1, 6)] == [True] * 5
    assert res["makespan_s"] < 45.0


@pytest.mark.timeout(120)
@pytest.mark.parametrize("name", ["box_corner", "shaft_key_hub", "plate_two_pins"])
def test_cad_assembly_launch_free_scene_passes_the_kinematic_check(tmp_path, name):
    port = free_port()
    result = tmp_path / "result.json"
    run_launch("cad_assembly.launch",
               [f"mates:={CAD / (name + '.mates.yaml')}", f"task_file:={tmp_path / 'task.py'}",
                "exit_on_done:=true", f"result_file:={result}"],
               port, isolated_ros_env(port, str(tmp_path / "ros")), timeout_s=90)
    assert result.exists(), "cad_preview wrote no result"
    res = json.loads(result.read_text())
    assert res["assembly"] == name and res["completed"] and res["ok"], res
    for k, e in res["mates"].items():
        assert e["linear_m"] < 1e-4 and e["angular_rad"] < 1e-3, k


@pytest.mark.timeout(150)
def test_cad_assembly_launch_reads_a_step_assembly_and_draws_its_meshes(tmp_path):
    """hinge.step in the free scene: mates inferred at launch, parts drawn from their STL meshes."""
    port = free_port()
    result = tmp_path / "result.json"
    meshes = tmp_path / "meshes"
    run_launch("cad_assembly.launch",
               [f"mates:={CAD / 'hinge.step'}", f"task_file:={tmp_path / 'task.py'}", f"mesh_dir:={meshes}",
                "exit_on_done:=true", f"result_file:={result}"],
               port, isolated_ros_env(port, str(tmp_path / "ros")), timeout_s=120)
    assert result.exists(), "cad_preview wrote no result"
    res = json.loads(result.read_text())
    assert res["assembly"] == "hinge" and res["completed"] and res["ok"], res
    assert sorted(p.name for p in meshes.glob("*.stl")) == ["hinge_door.stl", "hinge_frame.stl"]


@pytest.mark.timeout(240)
def test_cad_assembly_launch_box_corner_on_ur5e(tmp_path):
    """robot:=ur5e: the generated task in robot mode on the UR5e (integrator); the robot picks the box with
    the Robotiq (simulator + driver) and sets it into the corner; the scene, not the task, judges the mates."""
    port = free_port()
    result = tmp_path / "result.json"
    run_launch("cad_assembly.launch",
               ["robot:=ur5e", f"mates:={CAD / 'box_corner.mates.yaml'}", f"task_file:={tmp_path / 'task.py'}",
                "exit_on_done:=true", f"result_file:={result}", f"gripper_port:={free_port()}"],
               port, isolated_ros_env(port, str(tmp_path / "ros")), timeout_s=220)
    assert result.exists(), "the sequence wrote no result"
    res = json.loads(result.read_text())
    assert res["outcome"] == "succeeded", res["reason"]
    assert res["steps"][0] == "BOX_PICK_APPROACH" and res["steps"][-1] == "BOX_RETRACT"
    scene = res["scene"]
    # the scene's goal: every mate within 1e-3 m / 1e-2 rad of the released pose (cad/runs/robot_scene.py PLACE_TOL);
    # on a quiet VM they came out within 5e-6 m, on a loaded one the grasp offset reached 2e-4 m
    assert scene["events"] == ["attach box", "release box"] and scene["completed"] and scene["ok"], scene


@pytest.mark.timeout(480)
@pytest.mark.parametrize("robot", ["ur5e", "kr6"])
def test_cad_assembly_launch_multi_part_step_on_a_robot(tmp_path, robot):
    """A STEP assembly of four parts (base, two pins, a lid located by them) in robot mode: cad_to_task plans the
    order (base -> pin1 -> pin2 -> lid), the robot picks each part from its start pose with the Robotiq and
    inserts it along the reversed removal direction; the scene judges every mate from the released poses, and
    the bench's judge (cad.runs.sim_launch, the runner of bench/cad_step.py) every part's pose against its CAD pose."""
    from etasl_ros_control.cad.analysis.pipeline import import_assembly
    from etasl_ros_control.cad.runs.sim_launch import run_assembly_sim
    im = import_assembly(str(CAD / "pins_lid.step"))
    r = run_assembly_sim(im, str(CAD / "pins_lid.step"), robot, tmp_path, timeout_s=400)
    res = json.loads((tmp_path / "result.json").read_text())
    assert res["outcome"] == "succeeded", res["reason"]
    picks = [s for s in res["steps"] if s.endswith("_PICK")]
    assert picks == ["PIN1_PICK", "PIN2_PICK", "LID_PICK"], res["steps"]
    scene = res["scene"]
    assert scene["completed"] and scene["ok"], scene
    assert r["success_sim"] is True, r["reason"]
    assert (r["parts_asked"], r["parts_released"], r["parts_placed"]) == (3, 3, 3)


@pytest.mark.timeout(600)
def test_bench_cad_step_sim_judge_fails_a_wrong_goal(tmp_path):
    """bench/cad_step.py on the real path with the camera 2 mm off on the base part: the generated task's goal is
    wrong by that, the task and the sequence complete (they cannot tell), and the bench's judge (the scene's poses
    against the CAD poses) gives success_sim false, every part released and none placed."""
    out = tmp_path / "bench.json"
    p = subprocess.run([sys.executable, str(REPO / "bench" / "cad_step.py"), "--assemblies-only", "--only",
                        "pins_lid", "--robots", "ur5e", "--camera-base-offset", "0.002,0,0", "--out", str(out)],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=560)
    assert p.returncode == 0, p.stdout[-3000:]
    a = json.loads(out.read_text())["assemblies"]["pins_lid"]
    r = a["sim"]["ur5e"]
    assert r["outcome"] == "succeeded", r["reason"]                 # the task believed its goal
    assert a["success_sim"] is False and r["success_sim"] is False
    assert (r["parts_asked"], r["parts_released"], r["parts_placed"]) == (3, 3, 0), r
    for part, e in r["parts"].items():                              # off by the calibration error, not by chance
        assert abs(e["position_error_m"] - 0.002) < 2e-4, (part, e)
    assert "not placed within the task's tolerances" in r["reason"] and "pin1 (" in r["reason"]
