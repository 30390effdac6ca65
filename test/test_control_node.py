"""The demo launch file: control node (integrator, sim time), spawners, robot_state_publisher.

Checks the controllers come up running, /tf is published from /joint_states, /diagnostics
carries the loop's status, activate_cmd works, and a bad ~hardware fails at start-up
with a clear error."""
from __future__ import annotations

import subprocess
import time

import pytest
from etasl_ros_control.launching import stop_process_group


def _ok(env, *args, timeout=30):
    return subprocess.run(list(args), env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def demo(roscore):
    proc = subprocess.Popen(["roslaunch", "etasl_ros_control", "etasl_demo.launch", "sim:=true"], env=roscore.env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    deadline = time.monotonic() + 40
    try:
        while True:
            r = _ok(roscore.env, "rosrun", "etasl_ros_control", "controller_manager", "list", "--timeout", "5")
            if r.stdout.count("( running )") == 2:
                break
            assert time.monotonic() < deadline and proc.poll() is None, r.stdout + r.stderr
            time.sleep(0.3)
        yield roscore.env
    finally:
        stop_process_group(proc, 20.0)


def test_demo_launch_tf_diagnostics_and_activate(demo):
    tf = _ok(demo, "rostopic", "echo", "-n", "1", "/tf")
    assert "base_link" in tf.stdout and "link_1" in tf.stdout, tf.stdout + tf.stderr
    diag = _ok(demo, "rostopic", "echo", "-n", "1", "/diagnostics")
    assert "joint limits" in diag.stdout and "saturation" in diag.stdout, diag.stdout
    r = _ok(demo, "rosservice", "call", "/etasl_controller_cmd/activate_cmd", "command: '+global.circle'")
    assert "ok: True" in r.stdout, r.stdout + r.stderr


def test_bad_hardware_parameter_fails_clearly(roscore):
    r = _ok(roscore.env, "rosrun", "etasl_ros_control", "etasl_control_node", "__name:=bad_node", "_hardware:=ur5")
    assert r.returncode != 0
    assert "~hardware must be 'integrator' or 'kuka_rsi', got 'ur5'" in r.stdout + r.stderr
