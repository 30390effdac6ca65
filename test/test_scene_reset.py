"""The scene's reset between runs of one stack (``/scene_simulator/reset_scene``, bench/soak.py):
the plant ROS-free, the node on a real roscore, and the soak's sample fit and JSON shape."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from etasl_ros_control.devices.scene_plant import ScenePlant, exact_grasp
from etasl_ros_control.devices.scene_sim import ARM_JOINTS
from etasl_ros_control.exceptions import InputError
from etasl_ros_control.launching import stop_process_group
from plant_fixtures import kin, layout, q_pick  # noqa: F401  (fixtures)

REPO = Path(__file__).resolve().parents[1]
NAMES = list(ARM_JOINTS)


def grip(plant, closed):
    plant.on_gripper(gACT=1, gPR=255 if closed else 0, gOBJ=2 if closed else 3, gPO=200 if closed else 0)


def test_reset_takes_the_peg_out_of_the_gripper_and_draws_from_the_next_seed(kin, layout, q_pick):
    plant = ScenePlant(exact_grasp(layout), kin, seed=4, noise=True)
    first_scan = plant.scan()
    plant.on_joints(NAMES, q_pick, 0.0)
    plant.step(0.0)
    grip(plant, True)
    assert plant.sim.state()["attached"] == "peg_1"
    done = plant.reset_scene()
    assert done["resets"] == 1 and done["seed"] == 5 and done["dropped"] == "peg_1"
    assert set(done["states"]) == {f"peg_{i}" for i in range(1, 6)}
    plant.step(0.01)                       # the fingers are still closed there: they hold nothing now
    st = plant.sim.state()
    assert st["attached"] is None and all(p["state"] == "in_rack" for p in st["pegs"].values())
    grip(plant, False)
    grip(plant, True)                      # only a new closing grasps
    assert plant.sim.state()["attached"] == "peg_1"
    grip(plant, False)
    # the draws after reset 1 are those of a fresh scene seeded 5, not the first run's again
    after = plant.scan()
    fresh5 = ScenePlant(exact_grasp(layout), kin, seed=5, noise=True).scan()
    assert all(np.allclose(after[n], fresh5[n]) for n in after)
    assert not np.allclose(after["bar"], first_scan["bar"])
    assert plant.reset_scene()["seed"] == 6


def test_reset_is_refused_while_the_scene_is_in_error_and_nothing_changes(kin, layout, q_pick):
    plant = ScenePlant(exact_grasp(layout), kin, seed=4, noise=False)
    plant.on_joints(NAMES, q_pick, 0.0)
    plant.step(0.0)
    grip(plant, True)
    plant.fail("fault injected")
    with pytest.raises(InputError, match="~restart"):
        plant.reset_scene()
    assert plant.resets == 0 and plant.sim.state()["attached"] == "peg_1"      # kept as it was
    plant.restart()
    assert plant.reset_scene()["resets"] == 1


NODE_PROBE = r'''
import json, sys, time
import rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger
from etasl_ros_control.msg import Robotiq2FGripper_robot_input

q = json.loads(sys.argv[1])
sys.path.insert(0, sys.argv[2])
from probe_wait import wait_until
rospy.init_node("probe", disable_signals=True)
got = {"state": None, "status": None}
rospy.Subscriber("/scene_simulator/state", String, lambda m: got.__setitem__("state", json.loads(m.data)))
rospy.Subscriber("/scene_simulator/status", String, lambda m: got.__setitem__("status", m.data))
pj = rospy.Publisher("/joint_states", JointState, queue_size=10)
pg = rospy.Publisher("/Robotiq2FGripperRobotInput", Robotiq2FGripper_robot_input, queue_size=10)
stall = rospy.Publisher("/scene_simulator/stall", Bool, queue_size=1)
fail = rospy.Publisher("/scene_simulator/fail", String, queue_size=1)

def publish_q():
    m = JointState(); m.header.stamp = rospy.Time.now(); m.name = ["joint_a%d" % i for i in range(1, 7)]
    m.position = q; pj.publish(m)

def wait(cond, what, timeout=20.0):
    wait_until(cond, what, timeout, tick=publish_q, detail=lambda: got)

def call(name):
    rospy.wait_for_service(name, 10)
    r = rospy.ServiceProxy(name, Trigger)()
    return {"success": r.success, "message": r.message}

out = {}
wait(lambda: got["status"] == "ok", "ok")
pg.publish(Robotiq2FGripper_robot_input(gACT=1, gGTO=1, gSTA=3, gOBJ=2, gPR=255, gPO=200))
wait(lambda: got["state"]["attached"] == "peg_1", "attach")
out["reset"] = call("/scene_simulator/reset_scene")
wait(lambda: got["state"]["attached"] is None, "the reset scene")
out["after"] = {n: p["state"] for n, p in got["state"]["pegs"].items()}
stall.publish(Bool(True)); time.sleep(0.5)
out["stalled"] = call("/scene_simulator/reset_scene")
stall.publish(Bool(False))
fail.publish(String("fault injected")); wait(lambda: got["status"].startswith("error"), "error")
out["in_error"] = call("/scene_simulator/reset_scene")
out["restart"] = call("/scene_simulator/restart")
wait(lambda: got["status"] == "ok", "ok after restart")
out["reset2"] = call("/scene_simulator/reset_scene")
out["scan"] = call("/scene_simulator/scan")
print("RESULT " + json.dumps(out))
'''


def test_reset_service_on_a_real_master(roscore, q_pick):
    node = subprocess.Popen([sys.executable, str(REPO / "scripts" / "scene_simulator"), "__name:=scene_simulator",
                             "_seed:=4", "_rate_hz:=50", "_max_input_age:=2.0"],
                            env=roscore.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        res = subprocess.run([sys.executable, "-c", NODE_PROBE, json.dumps(q_pick), str(Path(__file__).parent)], env=roscore.env,
                             capture_output=True, text=True, timeout=90)
        line = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT ")]
        assert line, res.stdout + res.stderr
        out = json.loads(line[0][7:])
    finally:
        stop_process_group(node, 10.0)
    assert out["reset"]["success"]
    done = json.loads(out["reset"]["message"])
    assert done["resets"] == 1 and done["seed"] == 5 and done["dropped"] == "peg_1"
    assert set(out["after"].values()) == {"in_rack"}
    # refused with the fix named; the node keeps serving and a later reset works
    assert not out["stalled"]["success"] and "~stall" in out["stalled"]["message"]
    assert not out["in_error"]["success"] and "~restart" in out["in_error"]["message"]
    assert out["restart"]["success"] and out["reset2"]["success"] and out["scan"]["success"]
    assert json.loads(out["reset2"]["message"])["resets"] == 2


# --------------------------------------------------------------------------- the soak's figures (no stack)
def _soak():
    sys.path.insert(0, str(REPO / "bench"))
    import soak
    return soak


def test_rss_fit_is_mb_per_hour_and_null_without_enough_samples():
    soak = _soak()
    assert soak.fit_mb_per_h([[0, 50.0], [1800, 55.0], [3600, 60.0]]) == pytest.approx(10.0)
    assert soak.fit_mb_per_h([[0, 50.0], [10, 50.0]]) is None           # 2 samples: no fit, never 0
    assert soak.fit_mb_per_h([[5, 1.0], [5, 2.0], [5, 3.0]]) is None     # no time spread


def test_process_sample_and_sampler_shape():
    soak = _soak()
    rss, fds, threads = soak.proc_sample(os.getpid())
    assert rss > 1.0 and fds >= 3 and threads >= 1
    assert soak.proc_sample(2 ** 22 + 12345) is None                   # no such process
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        s = soak.Sampler(t0=0.0)
        for _ in range(3):
            s.sample({"me": os.getpid()})
        assert "me" in s.samples and len(s.samples["me"]) == 3
        assert any(name.startswith("me/") for name in s.samples)          # the child process is sampled too
        start_end = s.start_end(2, 0.0)
        assert set(start_end) == set(s.samples) and all(len(v) == 2 for v in start_end.values())
    finally:
        child.kill()
        child.wait()


def test_run_figures_are_differences_between_run_ends_and_null_when_unmeasured():
    soak = _soak()
    prev = ({"hw_counters": {"late_commands": 1, "braking_replies": 3, "error_state_replies": 0}},
            {"cycles": 10000, "host_missed": 0, "limit_violations": 0})
    now = ({"hw_counters": {"late_commands": 2, "braking_replies": 5, "error_state_replies": 1},
            "compute_p99_ms": 0.3, "latency_p99_ms": 0.5, "missed_cycles": 0},
           {"cycles": 30000, "host_missed": 1, "limit_violations": 0})
    row = soak.run_figures(2, None, prev, now, [(1.0, 2), (1.5, 4), (9.0, 8)], (0.0, 5.0))
    assert row["succeeded"] is False and row["why_failed"] == "no report (timed out)"   # never judged: failed
    assert row["robot_cycles"] == 20000 and row["late_commands"] == 1 and row["braking_replies"] == 3
    assert row["late_commands_per_10k"] == pytest.approx(0.5) and row["robot_late_replies"] == 1
    assert row["rosout"] == {"total": 2, "debug": 0, "info": 1, "warn": 1, "error": 0, "fatal": 0}
    unmeasured = soak.run_figures(3, None, now, ({}, None), [], (5.0, 6.0))
    assert unmeasured["late_commands"] is None and unmeasured["robot_cycles"] is None
    assert unmeasured["late_commands_per_10k"] is None
