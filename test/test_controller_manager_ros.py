"""controller_manager services on a real roscore: fields, md5 sums, load/switch/list,
strictness, `rosservice call` from a subprocess, spawner, CLI, /joint_states."""
from __future__ import annotations

import os
import select
import signal
import subprocess
import time

import pytest

import etasl_ros_control
import pkgutil
from etasl_ros_control.launching import stop_process_group

# conftest puts src/ first on sys.path; add the catkin devel space's generated msg/srv modules.
etasl_ros_control.__path__ = pkgutil.extend_path(etasl_ros_control.__path__, "etasl_ros_control")

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# md5 sums of the real controller_manager_msgs (ros-controls/ros_control, noetic-devel,
# controller_manager_msgs/srv/*.srv and msg/ControllerState.msg, HardwareInterfaceResources.msg).
# The texts (e.g. SwitchController: string[] start_controllers, string[] stop_controllers,
# int32 strictness, int32 BEST_EFFORT=1, int32 STRICT=2, bool start_asap, float64 timeout
# --- bool ok) were looked up and their md5 sums computed by genmsg's rules; they agree with
# the md5 sums published by an independent generator of the same package (elixir rosbridge
# message set, "def md5sum").
REAL_MD5 = {
    "SwitchController": "b29a7abc673b2c54c14b54e50f8d06a5",
    "ListControllers": "1341feb2e63fa791f855565d0da950d8",
    "LoadController": "647e5c54b8d6468952d8d31f1efe96c0",
    "UnloadController": "647e5c54b8d6468952d8d31f1efe96c0",
    "ListControllerTypes": "c1d4cd11aefa9f97ba4aeb5b33987f4e",
    "ReloadControllerLibraries": "40e8c411fd1797d2e2c486018f846040",
}
REAL_MSG_MD5 = {"ControllerState": "aeb6b261d97793ab74099a3740245272"}

REAL_SWITCH_TEXT = """string[] start_controllers
string[] stop_controllers
int32 strictness
int32 BEST_EFFORT=1
int32 STRICT=2
bool start_asap
float64 timeout
---
bool ok
"""


def test_srv_md5_sums_equal_controller_manager_msgs():
    from etasl_ros_control import msg, srv
    for name, md5 in REAL_MD5.items():
        assert getattr(srv, name)._md5sum == md5, name
    for name, md5 in REAL_MSG_MD5.items():
        assert getattr(msg, name)._md5sum == md5, name


def test_switch_md5_from_real_text():
    """Recompute SwitchController's md5 from the real text with genmsg (constants included)."""
    import genmsg
    import genmsg.msg_loader as ml
    ctx = genmsg.MsgContext.create_default()
    spec = ml.load_srv_from_string(ctx, REAL_SWITCH_TEXT, "controller_manager_msgs/SwitchController")
    ml.load_depends(ctx, spec, {})
    assert genmsg.compute_md5(ctx, spec) == REAL_MD5["SwitchController"]


def _set_params(master_uri: str, params: dict) -> None:
    import xmlrpc.client
    m = xmlrpc.client.ServerProxy(master_uri)
    for k, v in params.items():
        code, msg_, _ = m.setParam("/test", k, v)
        assert code == 1, msg_


@pytest.fixture(scope="module")
def node(roscore):
    _set_params(roscore.uri, {
        "/use_sim_time": True,
        "/jsc": {"type": "joint_state_controller/JointStateController", "publish_rate": 50.0},
        "/jsc2": {"type": "joint_state_controller/JointStateController", "publish_rate": 10.0},
        "/jsc3": {"type": "joint_state_controller/JointStateController"},
        "/bad_rate": {"type": "joint_state_controller/JointStateController", "publish_rate": -1},
        "/bad_type": {"type": "nope/Nope"},
    })
    proc = subprocess.Popen(["rosrun", "etasl_ros_control", "etasl_control_node", "_realtime:=false"],
                            env=roscore.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True, text=True)
    import rospy
    try:
        rospy.wait_for_service("/controller_manager/list_controllers", timeout=30)
    except rospy.ROSException:
        proc.kill()
        pytest.fail("control node did not come up: " + (proc.communicate(timeout=5)[0] or "")[-2000:])
    yield proc
    stop_process_group(proc, 15.0)


def _svc(name, cls):
    import rospy
    return rospy.ServiceProxy("/controller_manager/" + name, cls)


def _states():
    from etasl_ros_control.srv import ListControllers
    return {c.name: c.state for c in _svc("list_controllers", ListControllers)().controller}


def test_load_list_switch_strictness(node):
    from etasl_ros_control.srv import (ListControllers, ListControllerTypes, LoadController,
                                       SwitchController, UnloadController)
    load = _svc("load_controller", LoadController)
    switch = _svc("switch_controller", SwitchController)
    assert load("jsc").ok
    assert not load("jsc").ok                    # already loaded
    assert not load("bad_type").ok and not load("bad_rate").ok and not load("missing").ok
    listing = _svc("list_controllers", ListControllers)().controller
    c = [x for x in listing if x.name == "jsc"][0]
    assert (c.state, c.type) == ("initialized", "joint_state_controller/JointStateController")
    assert c.claimed_resources[0].hardware_interface == "hardware_interface::JointStateInterface"
    assert list(c.claimed_resources[0].resources) == []
    assert not switch(["jsc", "ghost"], [], 2, False, 0.0).ok       # STRICT: unknown fails
    assert _states()["jsc"] == "initialized"
    assert switch(["jsc", "ghost"], [], 1, False, 0.0).ok           # BEST_EFFORT skips it
    assert _states()["jsc"] == "running"
    assert not switch(["jsc"], [], 2, False, 0.0).ok                # already running
    assert not switch(["jsc"], ["jsc"], 1, False, 0.0).ok           # both lists
    assert not _svc("unload_controller", UnloadController)("jsc").ok  # running
    types = _svc("list_controller_types", ListControllerTypes)()
    assert "etasl_ros_controllers/EtaslController" in types.types
    assert "etasl_ros_control/EtaslController" in types.types
    assert switch([], ["jsc"], 2, True, 1.0).ok
    assert _states()["jsc"] == "stopped"
    assert _svc("unload_controller", UnloadController)("jsc").ok
    assert "jsc" not in _states()


def test_rosservice_call_from_subprocess_and_joint_states(node, roscore):
    def call(*args):
        return subprocess.run(["rosservice", "call", *args], env=roscore.env, capture_output=True,
                              text=True, timeout=30)
    r = call("/controller_manager/load_controller", "name: 'jsc2'")
    assert r.returncode == 0 and "ok: True" in r.stdout, r.stdout + r.stderr
    r = call("/controller_manager/switch_controller",
             "{start_controllers: [jsc2], stop_controllers: [], strictness: 2, start_asap: false, timeout: 0.0}")
    assert "ok: True" in r.stdout, r.stdout + r.stderr
    r = call("/controller_manager/list_controllers")
    assert "name: \"jsc2\"" in r.stdout and "state: \"running\"" in r.stdout, r.stdout
    e = subprocess.run(["rostopic", "echo", "-n", "1", "/joint_states"], env=roscore.env, capture_output=True,
                       text=True, timeout=30)
    assert "joint_a6" in e.stdout and "position" in e.stdout, e.stdout + e.stderr
    r = call("/controller_manager/switch_controller",
             "{start_controllers: [], stop_controllers: [jsc2], strictness: 2, start_asap: false, timeout: 0.0}")
    assert "ok: True" in r.stdout
    assert "ok: True" in call("/controller_manager/unload_controller", "name: 'jsc2'").stdout


def _spawn_and_interrupt(roscore, name: str, when: str) -> None:
    env = dict(roscore.env, PYTHONUNBUFFERED="1", PYTHONFAULTHANDLER="1")
    sp = subprocess.Popen(["rosrun", "etasl_ros_control", "spawner", name], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
    out: list[str] = []
    try:
        deadline = time.monotonic() + 30
        if when == "loaded":        # its log line comes just before the start switch call
            while f"spawner: loaded {name}" not in "".join(out):
                left = deadline - time.monotonic()
                assert left > 0 and sp.poll() is None, "spawner did not load: " + "".join(out)
                if select.select([sp.stdout], [], [], left)[0]:     # raw reads: no buffered lines missed
                    out.append(os.read(sp.stdout.fileno(), 65536).decode(errors="replace"))
        else:
            while _states().get(name) != "running":
                assert time.monotonic() < deadline and sp.poll() is None, f"spawner did not start {name}"
                time.sleep(0.02)
        os.killpg(sp.pid, signal.SIGINT)
        try:
            sp.wait(20)
        except subprocess.TimeoutExpired:   # say where it hung: faulthandler prints every thread
            os.killpg(sp.pid, signal.SIGABRT)
            time.sleep(1.0)
            os.killpg(sp.pid, signal.SIGKILL)
            out.append(sp.communicate(timeout=5)[0].decode(errors="replace"))
            pytest.fail(f"spawner still running 20 s after SIGINT ({when}); states {_states()}; output:\n"
                        + "".join(out))
        out.append(sp.communicate(timeout=5)[0].decode(errors="replace"))
        assert name not in _states(), f"SIGINT when {when}: {name} left {_states()[name]}; output:\n" + "".join(out)
    finally:
        if sp.poll() is None:
            os.killpg(sp.pid, signal.SIGKILL)
            sp.wait(5)


def test_cli_and_spawner(node, roscore):
    def cli(*args):
        return subprocess.run(["rosrun", "etasl_ros_control", "controller_manager", *args], env=roscore.env,
                              capture_output=True, text=True, timeout=30)
    r = cli("spawn", "jsc3")
    assert r.returncode == 0 and "Started" in r.stdout, r.stdout + r.stderr
    assert "jsc3 - joint_state_controller/JointStateController ( running )" in cli("list").stdout
    assert cli("kill", "jsc3").returncode == 0
    assert "jsc3" not in _states()
    assert cli("start", "ghost").returncode == 1
    assert "joint_state_controller/JointStateController" in cli("list-types").stdout
    # SIGINT once jsc3 is running, and once right after it is loaded (the start switch
    # is then about to be or being called): either way the spawner exits and leaves nothing loaded
    for when in ("running", "loaded"):
        _spawn_and_interrupt(roscore, "jsc3", when)
    bad = subprocess.run(["rosrun", "etasl_ros_control", "spawner", "bad_type"], env=roscore.env,
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 1


def test_node_stop_service_and_report(node):
    import json
    import rospy
    from std_srvs.srv import Trigger
    assert rospy.ServiceProxy("/etasl_control_node/stop", Trigger)().success
    rep = json.loads(rospy.ServiceProxy("/etasl_control_node/report", Trigger)().message)
    assert rep["hold"] is True and rep["cycles"] > 0 and rep["saturation_events"] == 0
    assert rospy.ServiceProxy("/etasl_control_node/resume", Trigger)().success
