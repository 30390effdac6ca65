"""rviz shows the robot: Xvfb + rviz -d config/peg.rviz + robot_state_publisher, screenshot.

Baseline: rviz running with robot_description but no TF (the robot is not
drawn); then robot_state_publisher + a fixed /joint_states start and the
KUKA-orange links must appear. Skipped with the reason when Xvfb/rviz cannot
start on this machine.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import numpy as np
import pytest
from etasl_ros_control.launching import stop_process_group

REPO = Path(__file__).resolve().parents[1]

JOINT_PUB = r'''
import math, rospy
from sensor_msgs.msg import JointState
rospy.init_node("fixed_joint_states")
pub = rospy.Publisher("/joint_states", JointState, queue_size=1)
m = JointState()
m.name = ["joint_a%d" % i for i in range(1, 7)] + ["finger_joint", "right_finger_joint"]
m.position = [0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0, 0.01, 0.01]
r = rospy.Rate(10)
while not rospy.is_shutdown():
    m.header.stamp = rospy.Time.now()
    pub.publish(m)
    r.sleep()
'''


def _stop(proc: subprocess.Popen) -> None:
    stop_process_group(proc, 5.0)


def _screenshot(env: dict) -> np.ndarray | None:
    out = subprocess.run(["import", "-window", "root", "-depth", "8", "ppm:-"], env=env,
                         capture_output=True, timeout=20)
    if out.returncode != 0:
        return None
    data = out.stdout
    parts, pos = [], 0
    while len(parts) < 4:                      # P6, width, height, maxval
        while data[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        parts.append(data[pos:end])
        pos = end
    pos += 1
    w, h = int(parts[1]), int(parts[2])
    return np.frombuffer(data[pos:pos + w * h * 3], np.uint8).reshape(h, w, 3)


def _orange(img: np.ndarray) -> int:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return int(np.count_nonzero((r > 150) & (g > 0.2 * r) & (g < 0.75 * r) & (b < 0.3 * r)))


def _background(img: np.ndarray) -> float:
    return float(np.mean(np.all(np.abs(img.astype(int) - 48) <= 3, axis=-1)))


def _wait_image(env, cond, timeout):
    end = time.monotonic() + timeout
    img = None
    while time.monotonic() < end:
        img = _screenshot(env)
        if img is not None and cond(img):
            return img, True
        time.sleep(0.5)
    return img, False


def test_rviz_draws_robot(roscore, tmp_path):
    for exe in ("Xvfb", "rviz", "import", "robot_state_publisher"):
        if shutil.which(exe) is None and not Path("/usr/lib/robot_state_publisher/robot_state_publisher").exists():
            pytest.skip(f"{exe} not installed")
    procs = []
    try:
        read_fd, write_fd = os.pipe()
        xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write_fd), "-screen", "0", "800x600x24", "-nolisten",
                                 "tcp"], pass_fds=(write_fd,), stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        procs.append(xvfb)
        os.close(write_fd)
        display = b""
        with os.fdopen(read_fd, "rb") as f:
            display = f.readline().strip()
        if not display:
            pytest.skip("Xvfb did not start")
        env = dict(roscore.env, DISPLAY=f":{display.decode()}", LIBGL_ALWAYS_SOFTWARE="1",
                   QT_X11_NO_MITSHM="1", HOME=str(tmp_path))
        master = xmlrpc.client.ServerProxy(roscore.uri)
        master.setParam("/test", "/robot_description", (REPO / "urdf" / "peg_cell.urdf").read_text())

        rviz = subprocess.Popen(["rviz", "-d", str(REPO / "config" / "peg.rviz")], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        procs.append(rviz)
        img, ok = _wait_image(env, lambda im: _background(im) > 0.3 or rviz.poll() is not None, 40)
        if rviz.poll() is not None or not ok:
            err = rviz.stderr.read().decode(errors="replace")[-400:] if rviz.poll() is not None else "no frame"
            pytest.skip(f"rviz could not start under Xvfb: {err}")
        baseline = _orange(img)
        rsp_exe = shutil.which("robot_state_publisher") or "/usr/lib/robot_state_publisher/robot_state_publisher"
        procs.append(subprocess.Popen([rsp_exe], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        procs.append(subprocess.Popen([sys.executable, "-c", JOINT_PUB], env=env, stdout=subprocess.DEVNULL,
                                      stderr=subprocess.DEVNULL, start_new_session=True))
        img, ok = _wait_image(env, lambda im: _orange(im) > baseline + 2000, 40)
        subprocess.run(["import", "-window", "root", str(tmp_path / "rviz.png")], env=env, timeout=20)
        assert ok, f"robot not drawn: {_orange(img)} orange pixels (baseline {baseline}); see {tmp_path / 'rviz.png'}"
        assert baseline < 2000   # without TF the robot is not drawn (UI icons may be orange)
    finally:
        for p in reversed(procs):
            _stop(p)
