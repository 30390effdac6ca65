"""The whole simulated application (launch/smach_peg.launch), free-running, h6 pegs: 5 insertions.

Camera noise off (and with it the gripper's centring residual): the issue's error goals
hold, lateral error at entry <= 0.01 mm and depth error <= 0.1 mm per peg.

Runs roslaunch on its own master port (and free device ports) with hardware:=integrator free_running:=true and
exit_on_done:=true (the run report ends the launch), reads report.json. The same check
as a rostest: test/peg_sim.test.
"""
from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE, free_port

from etasl_ros_control.launching import isolated_ros_env, run_launch

pytestmark = pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")


@pytest.mark.timeout(200)
def test_full_launch_inserts_five_h6_pegs(tmp_path):
    port = free_port()
    report_dir = tmp_path / "results"
    args = ["hardware:=integrator", "free_running:=true", "peg_set:=h6", "noise:=false", "exit_on_done:=true",
            f"report_dir:={report_dir}", f"gripper_port:={free_port()}",
            f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={free_port(socket.SOCK_DGRAM)}"]
    run_launch("smach_peg.launch", args, port, isolated_ros_env(port, str(tmp_path / "ros")), timeout_s=180)
    reports = sorted(Path(report_dir).glob("*/report.json"))
    assert reports, "no run report written"
    rep = json.loads(reports[-1].read_text())
    assert rep["outcome"] == "succeeded", rep["reason"]
    assert [p["inserted"] for p in rep["pegs"]] == [True] * 5
    errors = [(p["lateral_error_mm"], p["depth_error_mm"], p["scene_state"]) for p in rep["pegs"]]
    assert max(e[0] for e in errors) <= 0.01 and max(e[1] for e in errors) <= 0.1, errors
    assert rep["limit_violations"] == 0 and rep["saturation_events"] == 0
    assert rep["makespan_s"] < 45.0
    assert set(rep["plots"]) == {"joints.png", "path.png", "forces.png", "timeline.png"}
