"""The fully connected path: ``smach_peg.launch sim:=false connected:=true`` starts no simulator.

Every device runs outside the launch, as a process of its own on its own port, as the real
devices would: the robot (``kuka_rsi_simulator``, started once the host's RSI port is bound, as an
operator starts the KRL program), the gripper (``robotiq_2f_simulator``: a Modbus TCP server), the
F/T sensor (``netft_simulator``: an RDT server) and a camera (``test/camera_stub.py``: a PoseStamped
publisher). A stand-in for the physical world runs outside the launch too: ``scene_simulator`` +
``sim_bridge``, fed by the robot's own joint state (``/kuka_rsi_simulator/joint_states``) and the
gripper's own state (``/robotiq_2f_simulator/status``), never by the host's topics; it gives the
gripper server its object, the RDT server its contact wrench and the camera its part poses, and its
state judges the insertions. Runs with ``scan_source:=camera`` and ``scan_source:=fixed``.
"""
from __future__ import annotations

import json
import socket
import subprocess
import time
from pathlib import Path

import pytest

from conftest import ROS_AVAILABLE, RosMaster, free_port

from etasl_ros_control.launching import stop_process_group

pytestmark = pytest.mark.skipif(not ROS_AVAILABLE, reason="ROS workspace not sourced (run via make test)")
REPO = Path(__file__).resolve().parents[1]
SIMULATORS = ("kuka_rsi_simulator", "robotiq_2f_simulator", "netft_simulator", "scene_simulator", "sim_bridge",
              "fault_injector")


def _nodes(*args: str) -> list[str]:
    r = subprocess.run(["roslaunch", "--nodes", "etasl_ros_control", "smach_peg.launch", *args],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    return [ln.strip().lstrip("/") for ln in r.stdout.splitlines() if ln.strip().startswith("/")]


def test_connected_launch_starts_no_simulator():
    connected = _nodes("sim:=false", "connected:=true")
    assert not [n for n in connected if n in SIMULATORS], connected
    assert {"etasl_control_node", "robotiq_2f_driver", "netft_driver", "pose_republisher", "peg_sequence",
            "run_report"} <= set(connected)
    sim = _nodes("sim:=true")        # the same file with the simulators, for contrast
    assert {"kuka_rsi_simulator", "robotiq_2f_simulator", "netft_simulator", "scene_simulator"} <= set(sim)


def _udp_bound(port: int) -> bool:
    """A UDP socket is bound to ``port`` (local_address column of /proc/net/udp)."""
    with open("/proc/net/udp") as fh:
        return any(ln.split()[1].endswith(f":{port:04X}") for ln in fh.read().splitlines()[1:])


class _World:
    """The devices and the physical world, each a separate process on the test's master."""

    def __init__(self, env: dict, log_dir: Path, grip_port: int, ft_port: int):
        self.env, self.log_dir, self.procs = env, log_dir, []
        self.start("robotiq_2f_simulator", "robotiq_2f_simulator", "--port", str(grip_port), "_status_rate:=20")
        self.start("netft_simulator", "netft_simulator", "--port", str(ft_port))
        self.start("scene_simulator", "scene_simulator", "_joint_states_topic:=/kuka_rsi_simulator/joint_states",
                   "_gripper_topic:=/robotiq_2f_simulator/status", "_camera_prefix:=/world/camera_view",
                   "_scan_rate_hz:=20", "_peg_set:=h6", "_seed:=1", "_max_input_age:=2.0")
        self.start("sim_bridge", "sim_bridge", "_joint_states_topic:=/kuka_rsi_simulator/joint_states")
        self.procs.append(self._popen("camera_pipeline", [str(REPO / "test" / "camera_stub.py")]))

    def _popen(self, name: str, cmd: list[str]) -> subprocess.Popen:
        out = open(self.log_dir / f"{name}.out", "w")
        return subprocess.Popen(cmd, env=self.env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)

    def start(self, name: str, node: str, *args: str) -> None:
        self.procs.append(self._popen(name, ["rosrun", "etasl_ros_control", node, f"__name:={name}", *args]))

    def scene_state(self) -> dict:
        r = subprocess.run(["rostopic", "echo", "-n", "1", "-p", "/scene_simulator/state"], env=self.env,
                           capture_output=True, text=True, timeout=30)
        line = [ln for ln in r.stdout.splitlines() if not ln.startswith("%")][-1]
        return json.loads(line.split(",", 1)[1])

    def close(self) -> None:
        for p in reversed(self.procs):
            stop_process_group(p, 10.0)


@pytest.mark.timeout(420)
@pytest.mark.parametrize("scan_source", ["camera", "fixed"])
def test_connected_path_with_every_device_outside_the_launch_inserts_five_pegs(tmp_path, scan_source):
    master = RosMaster(tmp_path)
    world = launch = robot = None
    rsi_port, grip_port, ft_port = free_port(socket.SOCK_DGRAM), free_port(), free_port(socket.SOCK_DGRAM)
    report_dir = tmp_path / "results"
    try:
        world = _World(master.env, tmp_path, grip_port, ft_port)
        out = open(tmp_path / "launch.out", "w+")
        launch = subprocess.Popen(
            ["roslaunch", "etasl_ros_control", "smach_peg.launch", "sim:=false", "connected:=true",
             f"scan_source:={scan_source}", "rsi_bind:=127.0.0.1", "rsi_robot_host:=127.0.0.1", f"rsi_port:={rsi_port}", "rsi_cpu:=last",
             "gripper_address:=127.0.0.1", f"gripper_port:={grip_port}", "netft_address:=127.0.0.1",
             f"netft_port:={ft_port}", f"report_dir:={report_dir}", "exit_on_done:=true",
             # the RDT server stand-in is a Python process on a shared VM, not a sensor's firmware:
             # it may pause longer than a real Net F/T's 0.2 s allowance (the simulated devices get 2 s too)
             "netft_driver_max_age:=2.0"],
            env=master.env, stdout=out, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        deadline = time.monotonic() + 120
        while not _udp_bound(rsi_port):          # the operator starts the KRL program once the host listens
            assert launch.poll() is None and time.monotonic() < deadline, (tmp_path / "launch.out").read_text()[-4000:]
            time.sleep(0.2)
        time.sleep(1.0)
        robot = subprocess.Popen(
            ["rosrun", "etasl_ros_control", "kuka_rsi_simulator", "__name:=kuka_rsi_simulator", "_host:=127.0.0.1",
             f"_port:={rsi_port}", "_joint_states_rate:=50", "_cpu:=last", "_shared_cpu:=true"],
            env=master.env, stdout=open(tmp_path / "robot.out", "w"), stderr=subprocess.STDOUT, start_new_session=True)
        try:
            code = launch.wait(300)
        except subprocess.TimeoutExpired:
            code = None
        text = (tmp_path / "launch.out").read_text()
        assert code == 0, text[-4000:]
        scene = world.scene_state()                                   # the world judges
        pegs = scene["pegs"]
        assert [pegs[f"peg_{i}"]["state"] for i in range(1, 6)] == ["inserted"] * 5, scene
        assert [pegs[f"peg_{i}"]["passed"] for i in range(1, 6)] == [True] * 5, scene
        rep = json.loads(sorted(report_dir.glob("*/report.json"))[-1].read_text())
        assert rep["outcome"] == "succeeded", rep["reason"]
        assert rep["limit_violations"] == 0
    finally:
        for p in (launch, robot):
            if p is not None:
                stop_process_group(p, 20.0)
        if world is not None:
            world.close()
        master.stop()
