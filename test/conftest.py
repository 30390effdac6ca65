"""Shared pytest fixtures.

``roscore`` starts a real ROS master on a free port for the test module and
points this process (ROS_MASTER_URI) and every child at it. Tests that need
ROS are skipped, with the reason, when the catkin workspace is not sourced
(run them through ``make test``).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
try:  # the sourced workspace provides the package including generated msg/srv
    import etasl_ros_control.msg  # noqa: F401
except ImportError:  # plain checkout: the pure-Python parts still test
    sys.path.insert(0, str(REPO / "src"))

from etasl_ros_control.launching import free_port, stop_process_group  # noqa: E402,F401  (re-exported for the tests)


def _ros_available() -> bool:
    """True when roscore exists and the workspace with this package is sourced."""
    if shutil.which("roscore") is None or shutil.which("rospack") is None:
        return False
    r = subprocess.run(["rospack", "find", "etasl_ros_control"], capture_output=True, text=True)
    return r.returncode == 0


ROS_AVAILABLE = _ros_available()
requires_ros = pytest.mark.skipif(not ROS_AVAILABLE,
                                  reason="ROS workspace not sourced (run via make test)")


class RosMaster:
    """A roscore process on its own port; ``env`` is the environment for children."""

    def __init__(self, log_dir: Path):
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.env = dict(os.environ, ROS_MASTER_URI=self.uri, ROS_IP="127.0.0.1",
                        ROS_LOG_DIR=str(log_dir), ROS_HOME=str(log_dir))
        self.env.pop("ROS_HOSTNAME", None)
        self.proc = subprocess.Popen(["roscore", "-p", str(self.port)], env=self.env,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     start_new_session=True)
        self._wait()

    def _wait(self, timeout: float = 20.0) -> None:
        import xmlrpc.client
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                xmlrpc.client.ServerProxy(self.uri).getSystemState("/test")
                return
            except OSError:
                time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"roscore did not come up on {self.uri}")

    def stop(self) -> None:
        stop_process_group(self.proc, 10.0)


@pytest.fixture(scope="module")
def roscore(tmp_path_factory):
    """A fresh ROS master for one test module; sets ROS_MASTER_URI in os.environ."""
    if not ROS_AVAILABLE:
        pytest.skip("ROS workspace not sourced (run via make test)")
    master = RosMaster(tmp_path_factory.mktemp("roslog"))
    old = {k: os.environ.get(k) for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_LOG_DIR", "ROS_HOME")}
    os.environ.update({k: master.env[k] for k in old})
    try:
        yield master
    finally:
        master.stop()
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
