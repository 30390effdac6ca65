"""Run a launch file of this package on its own ROS master and always tear it down.

Used by ``make sim`` (nodes/run_sim.py), the benches and the tests that start nodes or whole launches;
:func:`start_roscore` is the one "start a ROS master and wait for it" of the tests and benches.
"""
from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import time
import xmlrpc.client
from typing import Mapping, Optional, Sequence

from .exceptions import EtaslError


#: ports handed out come from below the kernel's ephemeral range (32768-60999 by default):
#: a socket some other process binds to port 0 in the meantime cannot take them
PORT_RANGE = (20000, 32768)
_handed_out: set[tuple[int, int]] = set()


def free_port(kind: int = socket.SOCK_STREAM) -> int:
    """A port free on 127.0.0.1 right now (TCP by default; ``socket.SOCK_DGRAM`` for UDP).

    Picked at random in ``PORT_RANGE`` and never the same twice in one process, so
    ports chosen for several nodes before any of them binds do not collide, neither
    with each other nor with the ephemeral ports the started nodes bind meanwhile.
    """
    lo, hi = PORT_RANGE
    rng = random.SystemRandom()
    for _ in range(200):
        port = rng.randrange(lo, hi)
        if (kind, port) in _handed_out:
            continue
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        _handed_out.add((kind, port))
        return port
    raise EtaslError(f"no free {'UDP' if kind == socket.SOCK_DGRAM else 'TCP'} port in {lo}-{hi - 1}")


def ros_shutting_down() -> bool:
    """rospy's shutdown has begun: its hooks (which close the node's topics) run before ``rospy.is_shutdown()``
    turns true, so a timer publishing then gets "publish() to a closed topic", which is no fault."""
    import rospy.core
    return bool(rospy.core.is_shutdown_requested())


def publish_unless_shut_down(pub, msg) -> bool:
    """``pub.publish(msg)``; False (and nothing raised) when rospy's shutdown closed the topic meanwhile: a
    thread or a subscriber callback that publishes races the shutdown hooks, and rospy then raises
    ``ROSException("publish() to a closed topic")`` which, at shutdown, is no fault. Raises otherwise."""
    import rospy
    try:
        pub.publish(msg)
        return True
    except rospy.ROSException:
        if ros_shutting_down() or rospy.is_shutdown():
            return False
        raise


def strip_ros_args(argv: Sequence[str]) -> list[str]:
    """``argv`` without ROS remappings and private parameters (``name:=value``, ``__name:=...``, ``_param:=...``):
    the one argument stripping of every node (what ``rospy.myargv`` does, without importing rospy)."""
    return [a for a in argv if ":=" not in a]


def wait_or_kill(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    """Wait ``timeout_s`` [s] for a child asked to stop to exit, then SIGKILL it (and reap it)."""
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout_s)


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


def start_roscore(env: Mapping[str, str], timeout_s: float = 30.0, caller_id: str = "/launching") -> subprocess.Popen:
    """Start ``roscore`` on ``env``'s ``ROS_MASTER_URI`` (127.0.0.1:port, see :func:`isolated_ros_env`) in its
    own process group and poll the master until it answers (deadline ``timeout_s`` [s]).

    Raises:
        EtaslError: the master did not answer in time (the process group is stopped).
    """
    uri = env["ROS_MASTER_URI"]
    port = uri.rsplit(":", 1)[1].strip("/")
    proc = subprocess.Popen(["roscore", "-p", port], env=dict(env), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    master = xmlrpc.client.ServerProxy(uri)
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            master.getSystemState(caller_id)
            return proc
        except OSError:
            if time.monotonic() > deadline or proc.poll() is not None:
                stop_process_group(proc, 10.0)
                raise EtaslError(f"roscore did not come up on {uri} within {timeout_s:g} s") from None
            time.sleep(0.05)
