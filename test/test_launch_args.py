"""Launch hygiene through the real roslaunch, each on its own master port: bad argument values refused while
the launch file is parsed (non-zero, the valid values in words), one stack per master, record:=true into a
report_dir that does not exist yet (the bag has /tf_static, report.json names it), no stale parameters."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import time
import xmlrpc.client
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE, free_port

from etasl_ros_control.launching import isolated_ros_env, run_launch, stop_process_group
from etasl_ros_control.nodes.launch_check import check_value

pytestmark = pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")


def test_check_value_names_the_valid_values():
    assert check_value("robot", "ur10") == "invalid robot 'ur10': valid: kr6, ur5e"
    assert check_value("robot", "ur5e") == ""
    assert check_value("rsi_mode", "pos") == "invalid rsi_mode 'pos': valid: velocity, position"
    assert check_value("physics", "bullet") == "invalid physics 'bullet': valid: mujoco, rules"
    assert check_value("record", "yes") == "invalid record 'yes': valid: true, false"
    assert check_value("n_pegs", "0") == "invalid n_pegs '0': valid: 1 .. 5"
    assert check_value("speed", "fast") == "invalid speed 'fast': valid: a number"
    assert check_value("fault", "") == "" and check_value("whatever", "x") == ""


def _roslaunch(tmp_path: Path, launch: str, *args: str, port: int | None = None, timeout: float = 60.0):
    port = port or free_port()
    env = isolated_ros_env(port, str(tmp_path / "ros"))
    t0 = time.monotonic()
    r = subprocess.run(["roslaunch", "-p", str(port), "etasl_ros_control", launch, *args], env=env,
                       capture_output=True, text=True, timeout=timeout, start_new_session=True)
    return r, time.monotonic() - t0


@pytest.mark.timeout(200)
@pytest.mark.parametrize("launch,arg,valid", [
    ("smach_peg.launch", "peg_set:=h7", "valid: loose, d9, h6"),
    ("etasl_demo.launch", "robot:=ur10", "valid: kr6, ur5e"),
    ("smach_peg.launch", "hardware:=kukarsi", "valid: kuka_rsi, integrator"),
    ("smach_peg.launch", "rsi_mode:=pos", "valid: velocity, position"),
    ("etasl_demo.launch", "rsi_mode:=relative", "valid: velocity, position"),
    ("smach_peg.launch", "task_language:=python", "valid: py, lua"),
])
def test_a_bad_argument_value_ends_the_launch_at_once_naming_the_valid_values(tmp_path, launch, arg, valid):
    r, dt = _roslaunch(tmp_path, launch, arg)
    out = r.stdout + r.stderr
    assert r.returncode != 0, out
    name, value = arg.split(":=")
    assert f"{launch}: invalid {name} '{value}': {valid}" in out, out
    assert dt < 30.0, dt
    assert "Traceback" not in out


def test_the_rsi_auto_reconnect_default_follows_sim():
    """The launch files' defaults: a real KR C4 (sim:=false) is re-armed by hand (docs/kuka_rsi.md)."""
    import xml.etree.ElementTree as ET
    here = Path(__file__).resolve().parents[1] / "launch"
    for name in ("smach_peg.launch", "etasl_demo.launch"):
        args = {a.get("name"): a for a in ET.parse(here / name).getroot().iter("arg")}
        assert args["rsi_auto_reconnect"].get("default") == "$(arg sim)", name
        assert args["rsi_mode"].get("default") == "velocity", name
    cad = {a.get("name") for a in ET.parse(here / "cad_assembly.launch").getroot().iter("arg")}
    assert "rsi_mode" in cad


def _wait_for_node(master, name: str, timeout_s: float, proc=None, not_uri: str = "") -> bool:
    """Until ``name`` is registered on ``master`` at a URI other than ``not_uri`` (True), ``timeout_s`` [s]
    passed or ``proc`` ended (False). ``not_uri`` skips a stopped node's registration the master still holds."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and (proc is None or proc.poll() is None):
        try:
            code, _, uri = master.lookupNode("/t", name)
            if code == 1 and uri != not_uri:
                return True
        except OSError:
            pass
        time.sleep(0.5)
    return False


@pytest.mark.timeout(300)
def test_a_second_stack_on_the_same_master_is_refused_and_stale_parameters_are_cleared(tmp_path, roscore):
    """etasl_demo (UR5e, integrator) runs; a second launch on its master refuses; after it, smach_peg.launch
    on the same long-running master starts with none of the UR5e's parameters ('no joint' errors)."""
    port = int(roscore.uri.rstrip("/").rsplit(":", 1)[1])
    env = dict(roscore.env)
    first = subprocess.Popen(["roslaunch", "-p", str(port), "etasl_ros_control", "etasl_demo.launch", "robot:=ur5e",
                              "joints:=shoulder_pan_joint,shoulder_lift_joint,elbow_joint,wrist_1_joint,"
                              "wrist_2_joint,wrist_3_joint"],
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    master = xmlrpc.client.ServerProxy(roscore.uri)
    try:
        if not _wait_for_node(master, "/etasl_control_node", 120.0):
            pytest.fail("etasl_demo.launch did not start")
        r, dt = _roslaunch(tmp_path, "smach_peg.launch", port=port)
        out = r.stdout + r.stderr
        assert r.returncode != 0 and "/etasl_control_node already runs on" in out and "one smach_peg.launch per " \
            "master" in out, out
        assert first.poll() is None               # the running stack is untouched
        assert master.getParam("/t", "/etasl_control_node/joints")[2].startswith("shoulder_pan_joint")
        first_uri = master.lookupNode("/t", "/etasl_control_node")[2]
    finally:
        stop_process_group(first, 30.0)
    # the UR5e's parameters stay on the master (~joints, ~initial_position, ...); smach_peg.launch sets no
    # ~joints of its own: it clears its nodes' namespaces first, so the KR6 cell starts without the UR5e's
    assert master.getParam("/t", "/etasl_control_node/joints")[0] == 1        # left behind by the UR5e demo
    second = subprocess.Popen(["roslaunch", "-p", str(port), "etasl_ros_control", "smach_peg.launch",
                               "hardware:=integrator", "free_running:=true", f"report_dir:={tmp_path / 'r'}",
                               f"gripper_port:={free_port()}", f"netft_port:={free_port(socket.SOCK_DGRAM)}",
                               f"rsi_port:={free_port(socket.SOCK_DGRAM)}"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        # the first node's registration may outlive it for a moment: wait for the second stack's own node
        assert _wait_for_node(master, "/etasl_control_node", 120.0, second, not_uri=first_uri), second.poll()
        assert master.getParam("/t", "/etasl_control_node/joints")[0] != 1      # cleared
        assert master.getParam("/t", "/etasl_control_node/initial_position")[0] != 1
        assert master.getParam("/t", "/etasl_controller_cmd/joints")[2][0] == "joint_a1"
        time.sleep(10.0)
        assert second.poll() is None            # the control node (required) still runs
    finally:
        stop_process_group(second, 30.0)
        out = second.stdout.read()
    assert "no joint" not in out and "Traceback" not in out, out


@pytest.mark.timeout(400)
def test_record_makes_the_report_dir_records_tf_static_and_the_report_names_the_bag(tmp_path):
    report_dir = tmp_path / "not" / "there" / "yet"
    port = free_port()
    rc = run_launch("smach_peg.launch", ["hardware:=integrator", "free_running:=true", "n_pegs:=1", "record:=true",
                                         "exit_on_done:=true", f"report_dir:={report_dir}",
                                         f"gripper_port:={free_port()}",
                                         f"netft_port:={free_port(socket.SOCK_DGRAM)}",
                                         f"rsi_port:={free_port(socket.SOCK_DGRAM)}"],
                    port, isolated_ros_env(port, str(tmp_path / "ros")), timeout_s=300)
    assert rc is not None, "the launch did not end"
    reports = sorted(report_dir.glob("*/report.json"))
    assert reports, f"no report in {report_dir}: {list(report_dir.rglob('*'))}"
    rep = json.loads(reports[-1].read_text())
    bag = rep["bag"]
    assert bag and os.path.dirname(bag) == str(report_dir) and bag.endswith(".bag"), bag
    deadline = time.monotonic() + 20
    while not os.path.exists(bag) and time.monotonic() < deadline:      # rosbag renames .active on exit
        time.sleep(0.5)
    assert os.path.exists(bag), list(report_dir.iterdir())
    import rosbag
    with rosbag.Bag(bag) as b:
        topics = b.get_type_and_topic_info().topics
    assert "/tf_static" in topics and topics["/tf_static"].message_count >= 1, sorted(topics)
    assert topics["/joint_states"].message_count > 100


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_ctrl_c_mid_run_ends_without_error_traceback_or_red_banner(tmp_path):
    """Ctrl-C (SIGINT to the terminal's process group) while peg 2 is on its way: the console and every
    node's log end without an ERROR, a traceback or roslaunch's red "process has died" banner; the
    sequence says it was preempted."""
    import signal
    port = free_port()
    env = isolated_ros_env(port, str(tmp_path / "ros"))
    out_path = tmp_path / "console.out"
    with open(out_path, "w") as out:
        p = subprocess.Popen(["roslaunch", "-p", str(port), "etasl_ros_control", "smach_peg.launch", "sim:=true",
                              f"report_dir:={tmp_path / 'results'}", f"gripper_port:={free_port()}",
                              f"netft_port:={free_port(socket.SOCK_DGRAM)}",
                              f"rsi_port:={free_port(socket.SOCK_DGRAM)}"],
                             env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 200
        while "peg 1 placed" not in out_path.read_text():
            assert p.poll() is None and time.monotonic() < deadline, out_path.read_text()[-3000:]
            time.sleep(0.2)
        os.killpg(p.pid, signal.SIGINT)
        p.wait(60)
    finally:
        stop_process_group(p, 20.0)
    console = out_path.read_text()
    bad = [ln for ln in console.splitlines() if "ERROR" in ln or "Traceback" in ln or "process has died" in ln
           or "\x1b[31m" in ln]
    assert not bad, "\n".join(bad[:20])
    assert "preempted" in console, console[-3000:]
    # what the nodes said on /rosout (rosout.log: every node's rospy.log* lines), and no node's log ends in a
    # traceback (the master's own log is rosmaster's business: it reports nodes gone mid-notification)
    rosout = list((tmp_path / "ros" / "log").rglob("rosout.log"))
    assert rosout, list((tmp_path / "ros" / "log").rglob("*"))
    said = rosout[0].read_text(errors="replace").splitlines()
    assert not [ln for ln in said if " ERROR " in ln or " FATAL " in ln], [ln for ln in said if "ERROR" in ln][:10]
    assert any("WARN /peg_sequence" in ln for ln in said), said[-10:]
    tracebacks = [f.name for f in (tmp_path / "ros" / "log").rglob("*.log")
                  if f.name != "master.log" and "Traceback" in f.read_text(errors="replace")]
    assert not tracebacks, tracebacks
