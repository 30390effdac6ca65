"""catkin: every test/*.test is registered with add_rostest inside if(CATKIN_ENABLE_TESTING)
(`catkin_make run_tests` runs them; test_peg_launch.py and test_cad_launch.py run them under pytest)."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_every_rostest_file_is_registered_with_add_rostest():
    cmake = (REPO / "CMakeLists.txt").read_text()
    block = re.search(r"if\(CATKIN_ENABLE_TESTING\)(.*?)endif\(\)", cmake, re.S)
    assert block, "no if(CATKIN_ENABLE_TESTING) block"
    assert "find_package(rostest REQUIRED)" in block.group(1)
    registered = set(re.findall(r"add_rostest\((test/[\w.-]+\.test)", block.group(1)))
    files = {f"test/{p.name}" for p in (REPO / "test").glob("*.test")}
    assert files and registered == files


def test_the_launch_files_default_report_dir_is_the_repositorys_results_folder():
    # smach_peg.launch's report_dir is $(find etasl_ros_control)/results: in make's workspace (a folder of links
    # to the repo's entries) it must be the repo's results/, where make sim and the README look, not a folder
    # of its own inside .ws (a fresh clone's first `roslaunch ... record:=true` wrote there)
    pkg = subprocess.run(["rospack", "find", "etasl_ros_control"], capture_output=True, text=True, check=True,
                         timeout=30).stdout.strip()
    assert os.path.isdir(os.path.join(REPO, "results"))            # tracked by results/.keep
    assert os.path.realpath(os.path.join(pkg, "results")) == os.path.realpath(os.path.join(REPO, "results"))
