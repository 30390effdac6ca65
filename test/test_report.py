"""Run report: JSON keys and types, plots written, sim-latest copy, offline run end to end."""
from __future__ import annotations

import json
import math
import os

import numpy as np

from etasl_ros_control.report import Samples, build_report, validate_report, write_report


def _samples(n: int = 200) -> Samples:
    rng = np.random.default_rng(0)
    t = np.arange(n) * 0.004
    q = np.cumsum(rng.normal(0, 1e-3, (n, 6)), axis=0)
    return Samples(t=t, q=q, joint_names=[f"joint_a{i}" for i in range(1, 7)], vmax=np.full(6, 0.6),
                   amax=np.full(6, 10.0), tip=np.c_[0.5 + q[:, 0], q[:, 1], 0.1 + q[:, 2]],
                   wrench_t=t, wrench=rng.normal(0, 1, (n, 6)),
                   groups=[(0.0, "pickup_lineup_1"), (0.3, "insert_1"), (0.6, "hold")])


def _report(**kw):
    pegs = [{"peg": 1, "inserted": np.bool_(True), "time_s": 3.9, "lateral_error_mm": 0.004,
             "depth_error_mm": 0.003, "max_force_n": 12.0, "retries": 0},
            {"peg": 2, "inserted": False, "time_s": 1.0, "lateral_error_mm": float("nan"),
             "depth_error_mm": None, "max_force_n": 0.0, "retries": 1}]
    return build_report(pegs, makespan_s=22.0, lower_bound_s=20.0, cycle_compute_ms={"p50": 0.1, "p99": 1, "max": 2},
                        **kw)


def test_build_report_has_the_keys_and_json_types():
    rep = _report(outcome="aborted", reason="force cap exceeded twice on peg 2")
    assert validate_report(rep) == []
    assert rep["pegs"][0]["inserted"] is True and rep["pegs"][1]["inserted"] is False
    assert rep["pegs"][1]["lateral_error_mm"] is None          # NaN -> null
    assert rep["inserted"] == 1 and math.isclose(rep["lb_ratio"], 1.1)
    assert validate_report({"pegs": [{"inserted": 1}]})         # problems are listed


def test_write_report_writes_json_and_plots(tmp_path):
    path = write_report(_report(), str(tmp_path), _samples(), stamp="run1", latest="sim-latest")
    assert path == str(tmp_path / "run1" / "report.json")
    rep = json.loads(open(path).read())
    assert validate_report(rep) == []
    assert sorted(rep["plots"]) == ["forces.png", "joints.png", "path.png", "timeline.png"]
    for p in rep["plots"]:
        with open(tmp_path / "run1" / p, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.exists(tmp_path / "sim-latest" / "report.json")


def test_write_report_without_samples(tmp_path):
    path = write_report(_report(), str(tmp_path))
    rep = json.loads(open(path).read())
    assert rep["plots"] == [] and rep["makespan_s"] == 22.0


def test_late_rsi_replies_are_the_robots_count_when_a_simulator_runs():
    from etasl_ros_control.nodes.run_report import late_rsi_replies
    host = {"late_replies": 2, "missed_replies": 1}
    # the simulator was frozen with the host for those: the robot got every reply in time
    assert late_rsi_replies(host, {"host_missed": 0, "missing_replies": 20}) == (0, "robot", 3)
    assert late_rsi_replies(host, {"host_missed": 4}) == (4, "robot", 3)
    assert late_rsi_replies(host, {}) == (3, "host", 3)          # a real robot: the host's clock
    assert late_rsi_replies({}, {}) == (0, "none", 0)           # no RSI (integrator)
