"""Tests of the scene simulator's ROS-free plant with synthetic joint and gripper samples."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from etasl_ros_control.devices.scene_plant import ScenePlant, exact_grasp, parse_peg_numbers
from etasl_ros_control.devices.scene_sim import ARM_JOINTS
from etasl_ros_control.exceptions import InputError
from plant_fixtures import kin, layout, q_pick  # noqa: F401  (fixtures)

NAMES = list(ARM_JOINTS)


def plant_of(kin, layout, **kw):
    return ScenePlant(exact_grasp(layout), kin, seed=4, noise=False, **kw)


def closed_gripper(plant, closed):
    plant.on_gripper(gACT=1, gPR=255 if closed else 0, gOBJ=2 if closed else 3, gPO=200 if closed else 0)


def test_waits_for_joints_then_publishes_wrench(kin, layout, q_pick):
    plant = plant_of(kin, layout)
    out = plant.step(0.0)
    assert out.status == "waiting for /joint_states" and out.wrench_ft is None
    assert [n for n, _ in out.T_base_pegs] == [f"peg_{i}" for i in range(1, 6)]
    assert out.finger_position_m is None
    assert plant.on_joints(NAMES, q_pick, 0.0)
    out = plant.step(0.01)
    assert out.status == "ok" and out.wrench_ft.shape == (6,) and np.all(out.wrench_ft == 0.0)


def test_other_publishers_joints_ignored_and_joint_order_free(kin, layout, q_pick):
    plant = plant_of(kin, layout)
    assert not plant.on_joints(["finger_joint", "right_finger_joint"], [0.01, 0.01], 0.0)
    assert plant.bad_total == 0 and plant.q is None
    assert plant.on_joints(list(reversed(NAMES)), list(reversed(q_pick)), 0.0)
    assert np.allclose(plant.q, q_pick)


def test_bad_samples_keep_last_good_then_persistent_fault(kin, layout, q_pick):
    plant = plant_of(kin, layout, max_consecutive_faults=25)
    plant.on_joints(NAMES, q_pick, 0.0)
    for k in range(24):
        assert not plant.on_joints(NAMES, [math.nan] * 6, 0.001 * k)
    assert plant.status() == "ok" and np.allclose(plant.q, q_pick)   # last good kept
    assert not plant.on_joints(NAMES, q_pick[:3], 0.03)                # short: the 25th bad one
    assert plant.status() == "error: 25 consecutive bad /joint_states (NaN or short)"
    assert plant.bad_total == 25
    out = plant.step(0.04)
    assert out.wrench_ft is None and json.loads(out.state_json)["status"].startswith("error: 25")
    # a good sample does not clear the error: restarting is explicit
    plant.on_joints(NAMES, q_pick, 0.05)
    assert plant.status().startswith("error")
    plant.restart()
    assert plant.status() == "waiting for /joint_states"
    plant.on_joints(NAMES, q_pick, 0.06)
    assert plant.step(0.07).status == "ok"


def test_bad_count_resets_on_a_good_sample(kin, layout, q_pick):
    plant = plant_of(kin, layout, max_consecutive_faults=3)
    for _ in range(5):
        plant.on_joints(NAMES, [math.nan] * 6, 0.0)
        plant.on_joints(NAMES, [math.nan] * 6, 0.0)
        plant.on_joints(NAMES, q_pick, 0.0)
    assert plant.status() == "ok" and plant.bad_total == 10


def test_stale_joints_are_an_error(kin, layout, q_pick):
    plant = plant_of(kin, layout, max_input_age_s=0.5)
    plant.on_joints(NAMES, q_pick, 10.0)
    assert plant.step(10.49).status == "ok"
    out = plant.step(10.51)
    assert out.status == "error: /joint_states older than 0.500 s" and out.wrench_ft is None


def test_grasp_at_the_held_pose_and_release(kin, layout, q_pick):
    plant = plant_of(kin, layout)
    plant.on_joints(NAMES, q_pick, 0.0)
    closed_gripper(plant, False)
    plant.step(0.0)
    closed_gripper(plant, True)                 # grasps on the status, before the next step
    assert plant.sim.attached is not None and plant.sim.attached.name == "peg_1"
    out = plant.step(0.02)
    state = json.loads(out.state_json)
    assert state["attached"] == "peg_1" and state["pegs"]["peg_1"]["state"] == "grasped"
    assert out.finger_position_m == pytest.approx(0.0425 * 200 / 255)
    closed_gripper(plant, False)
    out = plant.step(0.04)
    assert json.loads(out.state_json)["attached"] is None
    assert json.loads(out.state_json)["pegs"]["peg_1"]["state"] == "in_rack"


def test_no_grasp_before_joints(kin, layout):
    plant = plant_of(kin, layout)
    closed_gripper(plant, True)
    assert plant.sim.attached is None and plant.closed


def test_state_json_on_change_and_at_least_every_second(kin, layout, q_pick):
    plant = plant_of(kin, layout)
    plant.on_joints(NAMES, q_pick, 0.0)
    assert plant.step(0.0).state_json is not None
    assert plant.step(0.02).state_json is None          # unchanged
    assert plant.step(1.01).state_json is not None      # the 1 s republish
    plant.scan()                                        # "scans" changes the state
    assert json.loads(plant.step(1.02).state_json)["scans"] == 1


def test_scan_faults_and_reset_scene(kin, layout):
    plant = plant_of(kin, layout, missing=[2], camera_fault="nan:peg_1")
    assert plant.missing_pegs == [2]
    scan = plant.scan()
    assert "peg_2" not in scan and set(scan) == {"peg_1", "peg_3", "peg_4", "peg_5", "bar"}
    assert np.isnan(scan["peg_1"]).any() and np.all(np.isfinite(scan["bar"]))
    with pytest.raises(InputError):
        plant.set_camera_faults("explode:peg_1")
    assert [f.spec() for f in plant.camera_faults] == ["nan:peg_1:0"]     # kept on a bad spec
    plant.reset_scene()
    assert [f.spec() for f in plant.camera_faults] == ["nan:peg_1:0"]     # the faults stay
    assert "peg_2" not in plant.scan()                                 # and so do the missing pegs
    plant.set_camera_faults("")
    assert np.all(np.isfinite(plant.scan()["peg_1"]))


def test_fail_keeps_the_first_reason(kin, layout, q_pick):
    plant = plant_of(kin, layout)
    plant.on_joints(NAMES, q_pick, 0.0)
    plant.fail("scene update failed: boom")
    plant.fail("second")
    assert plant.step(0.01).status == "error: scene update failed: boom"


def test_parse_peg_numbers():
    assert parse_peg_numbers("") == [] and parse_peg_numbers(None) == []
    assert parse_peg_numbers(3) == [3]
    assert parse_peg_numbers("[2, 3]") == [2, 3] == parse_peg_numbers("2,3")
    with pytest.raises(InputError, match="missing_pegs"):
        parse_peg_numbers("two")


def test_bad_peg_number_is_an_input_error(kin, layout):
    with pytest.raises(InputError):
        plant_of(kin, layout, missing=[7])
