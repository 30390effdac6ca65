"""The one check that a bench runs in a shell with the catkin workspace sourced (it launches the stack or needs
the generated messages): a clear exit naming the fix instead of a failure deep in a launch."""
from __future__ import annotations

import os
import shutil
import sys


def workspace_problem() -> str | None:
    """What is missing for roslaunch and the generated messages, or None when the workspace is sourced."""
    if shutil.which("roslaunch") is None:
        return "roslaunch is not on PATH"
    try:
        import rospkg
        rospkg.RosPack().get_path("etasl_ros_control")
    except Exception:  # noqa: BLE001 - rospkg missing or the package not on ROS_PACKAGE_PATH: same fix
        return "roslaunch cannot find the package etasl_ros_control"
    # the devel space's package holds the generated msg/srv; src/ (which benches put first on sys.path) does not
    if not any(os.path.isfile(os.path.join(p, "etasl_ros_control", "msg", "__init__.py")) for p in sys.path if p):
        return "the generated messages (etasl_ros_control.msg) are not on the Python path"
    return None


def require_workspace(prog: str) -> None:
    """Exit with the fix when the workspace is not sourced."""
    why = workspace_problem()
    if why:
        sys.exit(f"{prog}: {why}: run `source .ws/devel/setup.bash` first (`make ws` builds it)")
