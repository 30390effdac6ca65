"""Run a launch file of this package on its own ROS master and always tear it down.

Used by ``make sim`` (nodes/run_sim.py), the benches and the tests that start nodes or whole launches.
"""
from __future__ import annotations

import os
import signal
import socket
import subprocess
from typing import Mapping, Optional, Sequence


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port free on 127.0.0.1 right now (TCP by default; ``socket.SOCK_DGRAM`` for UDP)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def isolated_ros_env(port: int, home: Optional[str] = None) -> dict:
    """This process's environment pointed at a master on 127.0.0.1:``port`` (and logs under ``home``)."""
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1")
    env.pop("ROS_HOSTNAME", None)
    if home is not None:
        env.update(ROS_HOME=str(home), ROS_LOG_DIR=os.path.join(str(home), "log"))
    return env


def run_launch(launch_file: str, args: Sequence[str], port: int, env: Mapping[str, str], timeout_s: float,
               quiet: bool = True) -> Optional[int]:
    """``roslaunch -p port etasl_ros_control launch_file args...`` until it exits or ``timeout_s`` [s].

    A launch still running then (or on Ctrl-C) is stopped as a whole process
    group: SIGINT, then SIGKILL after 20 s. Returns the exit code, or None when
    it had to be stopped.
    """
    out = subprocess.DEVNULL if quiet else None
    p = subprocess.Popen(["roslaunch", "-p", str(port), "etasl_ros_control", launch_file, *args], env=dict(env),
                         stdout=out, stderr=out, start_new_session=True)
    try:
        return p.wait(timeout_s)
    except subprocess.TimeoutExpired:
        return None
    finally:
        stop_process_group(p, 20.0)


def stop_process_group(p: subprocess.Popen, grace_s: float = 10.0) -> None:
    """End a process started with ``start_new_session=True`` and everything it started.

    SIGINT to its process group (ROS nodes shut down cleanly), SIGKILL after
    ``grace_s`` [s] wall time. Nothing happens when it has exited already.
    """
    if p.poll() is not None:
        return
    try:
        os.killpg(p.pid, signal.SIGINT)
        p.wait(grace_s)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(5)
    except ProcessLookupError:
        p.wait(5)
