"""Device driver nodes against their simulators, as processes on a real roscore.

The ROS side of each check runs in a short-lived probe process (its own
rospy node), so this module never calls rospy.init_node in the pytest
process. Simulators run with ``--no-ros`` on free loopback ports.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import free_port

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = REPO / "scripts"
PY = sys.executable

PROBE = r'''
import importlib, json, math, sys, time
import rospy

def load(kind, t):
    pkg, name = t.split("/")
    return getattr(importlib.import_module(pkg + "." + kind), name)

def build(cls, fields):
    kw = {}
    for name, typ in zip(cls.__slots__, cls._slot_types):
        if name in fields:
            v = fields[name]
            kw[name] = build(load("msg", typ), v) if isinstance(v, dict) else v
    return cls(**kw)

def to_dict(m):
    if hasattr(m, "__slots__"):
        return {k: to_dict(getattr(m, k)) for k in m.__slots__}
    if hasattr(m, "to_sec"):
        return m.to_sec()
    return m

steps = json.loads(sys.argv[1])
rospy.init_node("probe", anonymous=True, disable_signals=True)
last, subs, pubs, out = {}, {}, {}, []
for step in steps:
    if "publish" in step:
        topic, typ, fields = step["publish"]
        if topic not in pubs:
            pubs[topic] = rospy.Publisher(topic, load("msg", typ), queue_size=1, latch=True)
        deadline = time.monotonic() + 20.0
        while pubs[topic].get_num_connections() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        pubs[topic].publish(build(load("msg", typ), fields))
    if "call" in step:
        name, typ = step["call"]
        rospy.wait_for_service(name, 20)
        resp = rospy.ServiceProxy(name, load("srv", typ))()
        out.append(to_dict(resp))
    if "until" in step:
        topic, typ, cond = step["until"]
        if topic not in subs:
            subs[topic] = rospy.Subscriber(topic, load("msg", typ),
                                           lambda m, t=topic: last.__setitem__(t, m))
        deadline = time.monotonic() + step.get("timeout", 20.0)
        while True:
            m = last.get(topic)
            if m is not None and eval(cond, {"math": math}, {"m": m}):
                out.append(to_dict(m))
                break
            if time.monotonic() > deadline:
                print(json.dumps({"timeout": step, "last": to_dict(m)}))
                sys.exit(1)
            time.sleep(0.01)
print(json.dumps(out))
'''


def probe(env: dict, steps: list, timeout_s: float = 40.0) -> list:
    """Run the probe steps in a child rospy node; returns the recorded messages/responses."""
    res = subprocess.run([PY, "-c", PROBE, json.dumps(steps)], env=env, capture_output=True,
                         text=True, timeout=timeout_s)
    assert res.returncode == 0, f"probe failed: {res.stdout[-2000:]} {res.stderr[-2000:]}"
    return json.loads(res.stdout.strip().splitlines()[-1])


class Proc:
    """A child process in its own session, stopped with SIGINT (then SIGKILL)."""

    def __init__(self, args: list, env: dict, ready: bool = False):
        self.p = subprocess.Popen([PY, *map(str, args)], env=env, start_new_session=True,
                                  stdout=subprocess.PIPE if ready else subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, text=True)
        self.ready_line = ""
        if ready:
            self.ready_line = self.p.stdout.readline().strip()
            assert self.ready_line.startswith("READY"), f"no READY line: '{self.ready_line}'"

    def signal(self, sig: int) -> None:
        os.killpg(self.p.pid, sig)

    def stop(self) -> None:
        if self.p.poll() is None:
            try:
                self.signal(signal.SIGCONT)
                self.signal(signal.SIGINT)
                self.p.wait(10)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                os.killpg(self.p.pid, signal.SIGKILL)
                self.p.wait(5)
        if self.p.stdout:
            self.p.stdout.close()


@pytest.fixture
def procs():
    started: list[Proc] = []
    yield started
    for p in reversed(started):
        p.stop()


GRIPPER_SIM = ["--no-ros", "--activation-time", "0.05", "--travel-time-slow", "0.4",
               "--travel-time-fast", "0.1", "--object-at", "120"]
IN_T = "etasl_ros_control/Robotiq2FGripper_robot_input"
OUT_T = "etasl_ros_control/Robotiq2FGripper_robot_output"
IN, OUT = "/Robotiq2FGripperRobotInput", "/Robotiq2FGripperRobotOutput"


def cmd(**kw) -> dict:
    fields = dict(rACT=1, rGTO=0, rATR=0, rPR=0, rSP=255, rFR=100)
    fields.update(kw)
    return {"publish": [OUT, OUT_T, fields]}


def test_gripper_command_round_trip_and_server_down(roscore, procs):
    sim = Proc([SCRIPTS / "robotiq_2f_simulator", *GRIPPER_SIM, "--port", "0"], roscore.env,
               ready=True)
    procs.append(sim)
    port = int(sim.ready_line.split()[2])
    procs.append(Proc([SCRIPTS / "robotiq_2f_driver", "__name:=gripper", "_transport:=tcp",
                       "_address:=127.0.0.1", f"_port:={port}", "_rate:=50",
                       "_reconnect_period:=0.1"], roscore.env))
    out = probe(roscore.env, [
        {"until": [IN, IN_T, "m.gFLT == 0"]},
        {**cmd(), "until": [IN, IN_T, "m.gSTA == 3"]},
        {**cmd(rGTO=1, rPR=255), "until": [IN, IN_T, "m.gOBJ == 2"]},
        {**cmd(rGTO=1, rPR=0), "until": [IN, IN_T, "m.gOBJ == 3 and m.gPR == 0"]},
    ])
    assert out[1]["gACT"] == 1
    assert (out[2]["gPO"], out[2]["gPR"]) == (120, 255)   # stopped on the peg
    assert (out[3]["gPO"], out[3]["gFLT"]) == (0, 0)

    sim.stop()  # gripper server down: fault in the status, node keeps publishing
    down = probe(roscore.env, [{"until": [IN, IN_T, "m.gFLT == 0x09"]}])[0]
    assert (down["gSTA"], down["gOBJ"]) == (3, 3)  # last good status kept
    sim2 = Proc([SCRIPTS / "robotiq_2f_simulator", *GRIPPER_SIM, "--port", str(port)],
                roscore.env, ready=True)
    procs.append(sim2)
    back = probe(roscore.env, [{**cmd(), "until": [IN, IN_T, "m.gFLT == 0 and m.gSTA == 3"]}])
    assert back[0]["gACT"] == 1


WS_T = "geometry_msgs/WrenchStamped"
STATUS = "/netft_driver/status"


def test_netft_stream_bias_stale_restart(roscore, procs):
    sim = Proc([SCRIPTS / "netft_simulator", "--no-ros", "--port", "0", "--rate", "200",
                "--wrench", "1", "2", "25", "0.1", "0.2", "0.3"], roscore.env, ready=True)
    procs.append(sim)
    port = int(sim.ready_line.split()[2])
    procs.append(Proc([SCRIPTS / "netft_driver", "__name:=netft_driver", "_address:=127.0.0.1",
                       f"_port:={port}", "_max_age:=0.2", "_frame_id:=ft_sensor"], roscore.env))
    out = probe(roscore.env, [
        {"until": ["/netft_data", WS_T, "abs(m.wrench.force.z - 25) < 1e-9"]},
        {"until": [STATUS, "std_msgs/String", "m.data == 'ok'"]},
        {"call": ["/netft_driver/bias", "std_srvs/Trigger"]},
        {"until": ["/netft_data", WS_T, "abs(m.wrench.force.z) < 1e-9"]},
    ])
    assert out[0]["header"]["frame_id"] == "ft_sensor"
    assert out[0]["wrench"]["torque"]["x"] == pytest.approx(0.1)
    assert out[2]["success"] is True
    assert out[3]["wrench"]["force"]["x"] == pytest.approx(0.0, abs=1e-9)

    sim.signal(signal.SIGSTOP)  # the sensor goes silent
    try:
        out = probe(roscore.env, [
            {"until": [STATUS, "std_msgs/String", "m.data.startswith('error: no RDT data')"]},
            {"call": ["/netft_driver/bias", "std_srvs/Trigger"]},
        ])
        assert out[1]["success"] is False  # services keep answering while in error
    finally:
        sim.signal(signal.SIGCONT)
    out = probe(roscore.env, [
        {"call": ["/netft_driver/restart", "std_srvs/Trigger"]},
        {"until": [STATUS, "std_msgs/String", "m.data == 'ok'"]},
        {"until": ["/netft_data", WS_T, "True"]},
    ])
    assert out[0]["success"] is True


def test_netft_plain_wrench_fed_by_scene_topic(roscore, procs):
    """Simulator in ROS mode: the scene's wrench topic drives the plain-Wrench driver output."""
    port = free_port(socket.SOCK_DGRAM)
    procs.append(Proc([SCRIPTS / "netft_simulator", "__name:=netft_sim", "--port", str(port),
                       "--rate", "100", "--wrench", "0", "0", "-3", "0", "0", "0"],
                      roscore.env, ready=True))
    procs.append(Proc([SCRIPTS / "netft_driver", "__name:=netft_plain", "_address:=127.0.0.1",
                       f"_port:={port}", "_wrench_type:=plain", "netft_data:=wrench_plain"],
                      roscore.env))
    contact = {"force": {"x": 0.0, "y": 4.0, "z": -20.0}, "torque": {"x": 0.0, "y": 0.0, "z": 0.5}}
    out = probe(roscore.env, [
        {"until": ["/wrench_plain", "geometry_msgs/Wrench", "abs(m.force.z + 3) < 1e-9"]},
        {"publish": ["/netft_sim/wrench", "geometry_msgs/Wrench", contact],
         "until": ["/wrench_plain", "geometry_msgs/Wrench", "abs(m.force.z + 20) < 1e-9"]},
    ])
    assert out[0]["force"]["x"] == 0.0
    assert out[1]["force"]["y"] == pytest.approx(4.0)
    assert out[1]["torque"]["z"] == pytest.approx(0.5)


def test_gripper_simulator_object_from_scene_topic(roscore, procs):
    """Simulator in ROS mode: ~object_position says where the peg stops the fingers."""
    port = free_port()
    procs.append(Proc([SCRIPTS / "robotiq_2f_simulator", "__name:=gripper_sim", "--port",
                       str(port), "--activation-time", "0.05", "--travel-time-fast", "0.1"],
                      roscore.env, ready=True))
    procs.append(Proc([SCRIPTS / "robotiq_2f_driver", "__name:=gripper", f"_port:={port}",
                       "_rate:=50"], roscore.env))
    out = probe(roscore.env, [
        {"publish": ["/gripper_sim/object_position", "std_msgs/Float64", {"data": 200.0}]},
        {**cmd(), "until": [IN, IN_T, "m.gSTA == 3"]},
        {**cmd(rGTO=1, rPR=255), "until": [IN, IN_T, "m.gOBJ == 2"]},
    ])
    assert out[1]["gPO"] == 200


def test_gripper_simulator_status_follows_every_change_not_only_its_rate(roscore, procs):
    """~status is published on each change of the gripper's state (a world fed by it learns of a grasp
    as soon as the host's driver does), whatever ~status_rate: here one periodic message per 20 s."""
    port = free_port()
    procs.append(Proc([SCRIPTS / "robotiq_2f_simulator", "__name:=gripper_sim", "--port", str(port),
                       "--activation-time", "0.05", "--travel-time-fast", "0.1", "_status_rate:=0.05"],
                      roscore.env, ready=True))
    procs.append(Proc([SCRIPTS / "robotiq_2f_driver", "__name:=gripper", f"_port:={port}", "_rate:=50"],
                      roscore.env))
    status = ["/gripper_sim/status", IN_T]
    out = probe(roscore.env, [
        {"publish": ["/gripper_sim/object_position", "std_msgs/Float64", {"data": 200.0}]},
        {**cmd(), "until": [IN, IN_T, "m.gSTA == 3"]},
        {"until": [*status, "m.gSTA == 3"], "timeout": 10.0},     # latched: the state at connection
        {**cmd(rGTO=1, rPR=255), "until": [IN, IN_T, "m.gOBJ == 2"]},
        {"until": [*status, "m.gOBJ == 2 and m.gPR == 255"], "timeout": 2.0},
        {**cmd(rGTO=1, rPR=0), "until": [IN, IN_T, "m.gPR == 0"]},
        {"until": [*status, "m.gPR == 0"], "timeout": 2.0},
    ])
    assert out[3]["gPO"] == 200 and out[5]["gPR"] == 0


def test_gripper_driver_rtu_through_simulator_null_modem(roscore, procs):
    """RTU transport end to end: the simulator makes a pty null-modem and prints the client end."""
    sim = Proc([SCRIPTS / "robotiq_2f_simulator", *GRIPPER_SIM, "--transport", "rtu",
                "--unit", "9"], roscore.env, ready=True)
    procs.append(sim)
    device = sim.ready_line.split()[2]
    assert os.path.exists(device)
    procs.append(Proc([SCRIPTS / "robotiq_2f_driver", "__name:=gripper_rtu", "_transport:=rtu",
                       f"_device:={device}", "_unit:=9", "_rate:=50"], roscore.env))
    out = probe(roscore.env, [
        {**cmd(), "until": [IN, IN_T, "m.gSTA == 3 and m.gFLT == 0"]},
        {**cmd(rGTO=1, rPR=255), "until": [IN, IN_T, "m.gOBJ == 2"]},
    ])
    assert out[1]["gPO"] == 120


def test_netft_error_bits_are_not_data_and_the_driver_recovers_by_itself(roscore, procs):
    """RDT records flagged 0x80000200 by the sensor: not published, ~status names the bits, counted;
    good records again: ok by itself after ~recover_after, without ~restart; SIGINT to sensor and
    driver at once is no error (the driver used to latch 'no RDT data' while shutting down)."""
    port = free_port(socket.SOCK_DGRAM)
    procs.append(Proc([SCRIPTS / "netft_simulator", "__name:=netft_bits_sim", "--port", str(port),
                       "--rate", "200", "--wrench", "0", "0", "5", "0", "0", "0"], roscore.env, ready=True))
    drv = subprocess.Popen([PY, str(SCRIPTS / "netft_driver"), "__name:=netft_bits", "_address:=127.0.0.1",
                            f"_port:={port}", "_max_age:=0.5", "_recover_after:=20", "netft_data:=bits_data"],
                           env=roscore.env, start_new_session=True, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    status = "/netft_bits/status"
    try:
        probe(roscore.env, [{"until": ["/bits_data", WS_T, "abs(m.wrench.force.z - 5) < 1e-9"]},
                            {"until": [status, "std_msgs/String", "m.data == 'ok'"]}])
        out = probe(roscore.env, [
            {"publish": ["/netft_bits_sim/status_word", "std_msgs/UInt32", {"data": 0x80000200}],
             "until": [status, "std_msgs/String", "m.data.startswith('error')"]},
            {"call": ["/netft_bits/stats", "std_srvs/Trigger"]},
        ])
        assert out[0]["data"] == ("error: sensor status 0x80000200: error summary, "
                                  "excessive strain gage excitation current")
        st0 = json.loads(out[1]["message"])
        assert st0["status_errors"] >= 1 and st0["status_bits"]["excessive strain gage excitation current"] >= 1
        # while the sensor flags its records nothing is published: a consumer's input goes stale
        quiet = subprocess.run([PY, "-c", (
            "import rospy, sys; from geometry_msgs.msg import WrenchStamped\n"
            "rospy.init_node('quiet', anonymous=True, disable_signals=True)\n"
            "got = []\n"
            "rospy.Subscriber('/bits_data', WrenchStamped, got.append)\n"
            "rospy.sleep(1.5)\n"
            "print(len(got))")], env=roscore.env, capture_output=True, text=True, timeout=40)
        assert quiet.stdout.strip().splitlines()[-1] == "0", quiet.stdout + quiet.stderr
        out = probe(roscore.env, [
            {"publish": ["/netft_bits_sim/status_word", "std_msgs/UInt32", {"data": 0}],
             "until": [status, "std_msgs/String", "m.data == 'ok'"]},
            {"until": ["/bits_data", WS_T, "True"]},
            {"call": ["/netft_bits/stats", "std_srvs/Trigger"]},
        ])
        st1 = json.loads(out[2]["message"])
        assert st1["recoveries"] == 1 and st1["status_errors"] > st0["status_errors"] - 1
    finally:
        procs[-1].signal(signal.SIGINT)            # like Ctrl-C in a launch: sensor and driver at once
        os.killpg(drv.pid, signal.SIGINT)
        try:
            log, _ = drv.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(drv.pid, signal.SIGKILL)
            log, _ = drv.communicate(timeout=5)
    assert "recovered after 20 good records in a row (was: error: sensor status 0x80000200" in log, log[-3000:]
    after = log[log.index("recovered after"):]
    assert "error" not in after.split("\n", 1)[1], after       # nothing latched at shutdown
