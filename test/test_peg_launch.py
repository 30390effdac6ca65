"""The whole simulated application (launch/smach_peg.launch), free-running, h6 pegs: 5 insertions.

Runs roslaunch on its own master port (and free device ports) with hardware:=integrator free_running:=true and
exit_on_done:=true (the run report ends the launch), reads report.json. The same check
as a rostest: test/peg_sim.test.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE, free_port

pytestmark = pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")


@pytest.mark.timeout(200)
def test_full_launch_inserts_five_h6_pegs(tmp_path):
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_HOME=str(tmp_path / "ros"), ROS_LOG_DIR=str(tmp_path / "ros" / "log"))
    env.pop("ROS_HOSTNAME", None)
    report_dir = tmp_path / "results"
    args = ["hardware:=integrator", "free_running:=true", "peg_set:=h6", "exit_on_done:=true",
            f"report_dir:={report_dir}", f"gripper_port:={free_port()}",
            f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={free_port(socket.SOCK_DGRAM)}"]
    p = subprocess.Popen(["roslaunch", "-p", str(port), "etasl_ros_control", "smach_peg.launch", *args], env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        p.wait(180)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
    reports = sorted(Path(report_dir).glob("*/report.json"))
    assert reports, "no run report written"
    rep = json.loads(reports[-1].read_text())
    assert rep["outcome"] == "succeeded", rep["reason"]
    assert [p["inserted"] for p in rep["pegs"]] == [True] * 5
    assert rep["limit_violations"] == 0 and rep["saturation_events"] == 0
    assert rep["makespan_s"] < 45.0
    assert set(rep["plots"]) == {"joints.png", "path.png", "forces.png", "timeline.png"}
