"""The kuka_rsi_simulator node under a real ROS master: private params, 4 ms datagrams, clean shutdown."""
from __future__ import annotations

import signal
import socket
import subprocess

import pytest

from etasl_ros_control.hardware.kuka_rsi.rsi_xml import RsiState, format_reply

pytestmark = pytest.mark.timeout(60)


def test_node_plays_the_robot_with_private_params(roscore):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as host:
        host.bind(("127.0.0.1", 0))
        port = host.getsockname()[1]
        proc = subprocess.Popen(
            ["rosrun", "etasl_ros_control", "kuka_rsi_simulator", f"_port:={port}", "_mode:=position",
             "_start_deg:=[10.0, -90.0, 90.0, 0.0, 90.0, 0.0]", "__name:=rsi_sim_test"],
            env=roscore.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        try:
            host.settimeout(20.0)
            state = RsiState("position")
            ipocs = []
            for _ in range(20):
                data, addr = host.recvfrom(8192)
                ipocs.append(state.parse(data))
                host.sendto(format_reply("position", [0.0, 0.0, 0.0, 0.0, 0.0, 0.5], ipocs[-1]), addr)
            assert state.setpoint[0] == pytest.approx(0.17453292519943295)
            # IPOC is a millisecond timestamp stepping by the 4 ms cycle
            assert all((b - a) % 4 == 0 and b > a for a, b in zip(ipocs, ipocs[1:]))
            data, _ = host.recvfrom(8192)
            state.parse(data)
            assert state.position[5] == pytest.approx(0.5 * 0.017453292519943295, abs=1e-6)
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                rc = proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
                rc = None
            err = proc.stderr.read().decode(errors="replace")
            proc.stderr.close()
        assert rc == 0, err
