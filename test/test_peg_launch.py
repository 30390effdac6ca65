"""The whole simulated application (launch/smach_peg.launch), free-running, h6 pegs: 5 insertions.

Runs the rostest ``test/peg_sim.test`` (its own master; hardware:=integrator
free_running:=true; its check node waits for the run report and asserts the 5
insertions, 0 limit violations and saturations, makespan < 45 s), with camera noise off
(and with it the gripper's centring residual) and free device ports, then reads
report.json: the issue's error goals hold, lateral error at entry <= 0.01 mm and
depth error <= 0.1 mm per peg, and the plots are written.
"""
from __future__ import annotations

import json
import socket
import subprocess
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE, free_port

from etasl_ros_control.launching import isolated_ros_env, stop_process_group

pytestmark = pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")


@pytest.mark.timeout(330)
def test_rostest_full_launch_inserts_five_h6_pegs(tmp_path):
    report_dir = tmp_path / "results"
    args = ["noise:=false", f"report_dir:={report_dir}", f"gripper_port:={free_port()}",
            f"netft_port:={free_port(socket.SOCK_DGRAM)}", f"rsi_port:={free_port(socket.SOCK_DGRAM)}"]
    env = isolated_ros_env(free_port(), str(tmp_path / "ros"))
    env["ROS_TEST_RESULTS_DIR"] = str(tmp_path / "test_results")
    p = subprocess.Popen(["rostest", "etasl_ros_control", "peg_sim.test", *args], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=320)
    finally:
        stop_process_group(p, 20.0)
    assert p.returncode == 0, out[-3000:]
    assert "SUCCESS" in out and "peg_sim" in out, out[-3000:]
    reports = sorted(Path(report_dir).glob("*/report.json"))
    assert reports, "no run report written"
    rep = json.loads(reports[-1].read_text())
    assert rep["outcome"] == "succeeded", rep["reason"]
    assert [p["inserted"] for p in rep["pegs"]] == [True] * 5
    errors = [(p["lateral_error_mm"], p["depth_error_mm"], p["scene_state"]) for p in rep["pegs"]]
    assert max(e[0] for e in errors) <= 0.01 and max(e[1] for e in errors) <= 0.1, errors
    assert rep["limit_violations"] == 0 and rep["saturation_events"] == 0
    assert set(rep["plots"]) == {"joints.png", "path.png", "forces.png", "timeline.png"}
