"""Run report: keys and types, nothing unmeasured reads as a number, headline figures from their
sources, the host-side limit check, switch latencies, the lower bound, plots and files."""
from __future__ import annotations

import json
import math
import os
import subprocess

import numpy as np
import pytest

from etasl_ros_control.report.plots import fig_forces, fig_joints, fig_timeline
from etasl_ros_control.report import (HEADLINE_COUNTS, Samples, SwitchLatencies, build_report,
                                      count_limit_violations, headline_figures, validate_report, write_report)

ALL_COUNTS = {k: 0 for k in HEADLINE_COUNTS}
ALL_MAPS = {"robot_limit_violations_by_cause": {"command": 0, "missing_reply": 0},
            "robot_limit_violations_by_joint": [0] * 6,
            "braking_replies_by_cause": {"late_command": 0, "bad_datagram": 0, "error_state": 0},
            "rt_policies": {"kuka_rsi_simulator": {"policy": "SCHED_FIFO", "priority": 60, "requested": None,
                                                   "ok": None}}}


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
    figures = {**ALL_COUNTS, **ALL_MAPS}
    figures.update(kw)
    return build_report(pegs, makespan_s=22.0, lower_bound_s=20.0, cycle_compute_ms={"p50": 0.1, "p99": 1, "max": 2},
                        **figures)


# -- schema -------------------------------------------------------------------------------
def test_build_report_has_the_keys_and_json_types():
    rep = _report(outcome="aborted", reason="force cap exceeded twice on peg 2")
    assert validate_report(rep) == []
    assert rep["pegs"][0]["inserted"] is True and rep["pegs"][1]["inserted"] is False
    assert rep["pegs"][1]["lateral_error_mm"] is None          # NaN -> null
    assert rep["inserted"] == 1 and math.isclose(rep["lb_ratio"], 1.1)
    assert rep["unmeasured"] == {} and rep["not_applicable"] == {}
    assert validate_report({"pegs": [{"inserted": 1}]})         # problems are listed


def test_a_figure_not_given_is_null_listed_as_unmeasured_and_invalid():
    rep = _report(saturation_events=None, late_commands=float("nan"))
    assert rep["saturation_events"] is None and rep["late_commands"] is None     # never 0
    assert set(rep["unmeasured"]) == {"saturation_events", "late_commands"}
    errs = validate_report(rep)
    assert any(e.startswith("unmeasured 'saturation_events'") for e in errs), errs
    assert any(e.startswith("unmeasured 'late_commands'") for e in errs), errs


def test_a_figure_that_does_not_apply_is_null_and_valid():
    rep = _report(late_commands=None, not_applicable={"late_commands": "hardware:=integrator: no RSI link"})
    assert rep["late_commands"] is None and rep["unmeasured"] == {}
    assert validate_report(rep) == []


def test_a_null_figure_listed_nowhere_or_a_float_count_is_invalid():
    rep = _report()
    rep["guard_events"] = None
    assert any("'guard_events' is null but listed neither" in e for e in validate_report(rep))
    rep = _report(guard_events=1.5)
    assert any("'guard_events' must be an integer" in e for e in validate_report(rep))


@pytest.mark.slow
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


# -- headline figures from their sources ---------------------------------------------------
def _ctl(**hw):
    counters = {"late_replies": 2, "missed_replies": 1, "skipped_datagrams": 1, "late_commands": 7,
                "braking_replies": 9,
                "error_state_replies": 0, "saturation_events": 1, "position_guard_events": 2, "position_clamps": 3}
    counters.update(hw)
    return {"saturation_events": 4, "guard_events": 5, "hw_counters": counters,
            "controller_stats": {"etasl_controller_cmd": {"relaxed": 6, "solver_failures": 8},
                                 "joint_state_controller": {"published": 100}},
            "compute_p50_ms": 0.2, "compute_p99_ms": 0.5, "compute_max_ms": 3.0}


ROBOT = {"host_missed": 1, "freeze_credited_cycles": 2, "host_late_not_explained_by_freeze": 1,
         "limit_violations": 3, "limit_violations_by_cause": {"command": 0, "missing_reply": 3},
         "limit_violations_by_joint": [3, 0, 0, 0, 0, 0], "freeze_credit": True, "freeze_credit_reason": "on: ...",
         "rt_policies": {"kuka_rsi_simulator": {"policy": "SCHED_FIFO", "priority": 60, "requested": "SCHED_FIFO 60",
                                                "ok": True}}}
HOST = {"total": 0, "by_kind": {"position": 0, "velocity": 0, "acceleration": 0}, "by_joint": [0] * 6}


def test_every_headline_figure_of_an_rsi_sim_run_comes_from_its_source():
    h = headline_figures("rsi_sim", _ctl(), "", ROBOT, "", HOST)
    f = h["figures"]
    assert h["unmeasured"] == {} and h["not_applicable"] == {}
    assert f["saturation_events"] == 4 + 1 and f["guard_events"] == 5 + 2 + 3
    assert f["late_commands"] == 7 and f["braking_replies"] == 9
    assert f["braking_replies_by_cause"] == {"late_command": 7, "bad_datagram": 2, "error_state": 0}
    assert f["relaxed_solves"] == 6 and f["failed_solves"] == 8
    # host clock: late + never answered (missed, or skipped for a newer one already queued)
    assert f["late_rsi_replies"] == f["late_rsi_replies_robot_clock"] == 1 and f["late_rsi_replies_host_clock"] == 4
    assert f["freeze_credited_cycles"] == 2 and f["host_late_not_explained_by_freeze"] == 1
    assert f["robot_limit_violations"] == 3 and f["robot_limit_violations_by_cause"]["missing_reply"] == 3
    assert "kuka_rsi_simulator" in f["rt_policies"]
    assert set(h["sources"]) >= set(HEADLINE_COUNTS)
    pegs = [{"peg": 1, "inserted": True, "time_s": 1.0, "lateral_error_mm": 0.0, "depth_error_mm": 0.0,
             "max_force_n": 1.0, "retries": 0}]
    rep = build_report(pegs, 10.0, 9.0, {"p50": 0.1, "p99": 0.2, "max": 0.3}, unmeasured=h["unmeasured"],
                       not_applicable=h["not_applicable"], **f)
    assert validate_report(rep) == []


def test_a_failed_control_report_fetch_lists_the_missing_figures_and_fails_validation():
    h = headline_figures("rsi_sim", None, "/etasl_control_node/report: timeout exceeded", ROBOT, "", HOST)
    for k in ("saturation_events", "guard_events", "late_commands", "braking_replies", "relaxed_solves",
              "failed_solves", "late_rsi_replies_host_clock"):
        assert h["unmeasured"][k].startswith("control report unavailable: /etasl_control_node/report"), k
        assert k not in h["figures"]
    rep = build_report([], 10.0, 9.0, unmeasured=h["unmeasured"], not_applicable=h["not_applicable"], **h["figures"])
    assert rep["saturation_events"] is None and rep["late_commands"] is None
    errs = validate_report(rep)
    assert any(e.startswith("unmeasured 'saturation_events': control report unavailable") for e in errs), errs


def test_the_integrator_harness_has_no_rsi_figures_and_judges_with_its_own_counters():
    ctl = _ctl()
    ctl["hw_counters"] = {"cycles": 10, "limit_violations": 0, "limit_violations_by_cause": {"command": 0,
                          "missing_reply": 0}, "limit_violations_by_joint": [0] * 6}
    h = headline_figures("integrator", ctl, "", None, "", HOST, rt_policies={"etasl_control_node[1]": {}})
    f, na = h["figures"], h["not_applicable"]
    for k in ("late_commands", "braking_replies", "late_rsi_replies", "late_rsi_replies_robot_clock",
              "late_rsi_replies_host_clock", "freeze_credited_cycles", "host_late_not_explained_by_freeze"):
        assert k in na and k not in f
    assert f["saturation_events"] == 4 and f["guard_events"] == 5 and f["robot_limit_violations"] == 0
    assert h["unmeasured"] == {}


def test_against_a_real_robot_the_late_replies_are_the_hosts_and_robot_counts_do_not_apply():
    h = headline_figures("rsi_robot", _ctl(), "", None, "", HOST, rt_policies={"etasl_control_node[1]": {}})
    assert h["figures"]["late_rsi_replies"] == 4 and "host clock" in h["sources"]["late_rsi_replies"]
    na = set(h["not_applicable"])
    assert {"robot_limit_violations", "late_rsi_replies_robot_clock", "freeze_credited_cycles"} <= na
    assert h["unmeasured"] == {}


# -- the host's limit check ------------------------------------------------------------------
LIM = dict(qmin=np.full(2, -1.0), qmax=np.full(2, 1.0), vmax=np.full(2, 0.5), amax=np.full(2, 10.0))


def test_host_check_counts_positions_and_every_sample_pair():
    t = np.array([0.0, 0.004, 0.008, 0.020, 0.024])        # the loop ran late: 12 ms between two samples
    qd = np.array([[0.0, 0.0], [0.04, 0.0], [0.08, 0.0], [0.2, 0.0], [0.2, 0.0]])
    q = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.2], [0.0, 0.0], [0.0, 0.0]])
    r = count_limit_violations(t, q, qd, **LIM, tol=0.02, period=0.004)
    # 0.12 rad/s over 3 cycles is 10 rad/s^2: within; the position 1.2 rad is beyond 1 rad
    assert r["by_kind"] == {"position": 1, "velocity": 0, "acceleration": 0} and r["by_joint"] == [0, 1]
    qd[3, 0] = 0.3                                           # 0.22 rad/s over 3 cycles: 18 rad/s^2
    r = count_limit_violations(t, q, qd, **LIM, tol=0.02, period=0.004)
    assert r["by_kind"]["acceleration"] == 2                 # into the late sample, and out of it
    # the log names each exceedance's sample pair by field: time, joint, |acc| / limit, cycles, stamp gap
    assert [(e["t_s"], e["joint"], e["cycles"]) for e in r["log"]] == [(0.020, 0, 3), (0.024, 0, 1)]
    assert r["log"][0]["acc_over_limit"] == pytest.approx(0.22 / 0.012 / 10.0)
    assert r["log"][0]["stamp_gap_ms"] == pytest.approx(12.0) and r["log"][0]["cycles_from_positions"] is None
    assert count_limit_violations(t[:1], q[:1], np.array([[0.6, 0.0]]), **LIM)["by_kind"]["velocity"] == 1
    assert count_limit_violations(np.zeros(0), None, np.zeros((0, 2)), **LIM) is None


P_S = 0.004


def _robot(acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What a robot executes from per-cycle accelerations [rad/s^2]: velocity = backward difference."""
    v = np.cumsum(acc, axis=0) * P_S
    return np.cumsum(v, axis=0) * P_S, v


def _received(q: np.ndarray, v: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples as the run report receives them: stamped at receipt (0.1-0.6 ms after the cycle, 8 % of
    the datagrams read 2-12 ms late), published every 8 ms by the stamps (JointStateController's rule),
    positions and velocities rounded to 1e-6 as on the wire."""
    rng = np.random.default_rng(seed)
    delay = rng.uniform(1e-4, 6e-4, len(q))
    late = rng.random(len(q)) < 0.08
    delay[late] += rng.uniform(0.002, 0.012, late.sum())
    stamp = np.maximum.accumulate(np.arange(len(q)) * P_S + delay)
    idx, nxt = [], 0.0
    for k, s in enumerate(stamp):
        if s + 1e-9 < nxt:
            continue
        nxt = nxt + 0.008 if nxt + 0.008 >= s else s + 0.008
        idx.append(k)
    return stamp[idx], np.round(q[idx], 6), np.round(v[idx], 6)


def test_host_check_does_not_count_receipt_jitter_but_counts_a_real_exceedance():
    acc = np.zeros((1000, 2))                # trapezoid moves at 90 % of the 10 rad/s^2 limit
    acc[10:24, 0], acc[200:214, 0], acc[300:314, 1], acc[500:514, 1] = 9.0, -9.0, -9.0, 9.0
    q, v = _robot(acc)
    stamps_only = judged = 0
    for seed in range(5):
        t, qs, vs = _received(q, v, seed)
        stamps_only += count_limit_violations(t, None, vs, **LIM)["by_kind"]["acceleration"]  # main's rule
        r = count_limit_violations(t, qs, vs, **LIM)
        judged += r["by_kind"]["acceleration"]
    assert stamps_only > 0 and judged == 0
    for kind in ("ramp", "step"):           # a real exceedance in the same jittered stream still counts
        bad = acc.copy()
        if kind == "ramp":
            bad[700:710, 0] = 15.0           # 1.5 x the limit for 10 cycles
        else:
            bad[700, 0] = 30.0               # 3 x the limit in one cycle
        q2, v2 = _robot(bad)
        for seed in range(3):
            t, qs, vs = _received(q2, v2, seed)
            r = count_limit_violations(t, qs, vs, **LIM)
            assert r["by_kind"]["acceleration"] >= 1, (kind, seed)
            assert all(e["t_s"] > 699 * P_S for e in r["log"]) and r["log"][0]["cycles_from_positions"] >= 1


def test_host_check_takes_the_robots_cycle_index_when_given():
    t = np.array([0.0, 0.0041, 0.0050])      # the third sample read 3.1 ms early: stamps say 0 cycles
    qd = np.array([[0.0, 0.0], [0.036, 0.0], [0.108, 0.0]])
    lim = dict(LIM, amax=np.full(2, 9.0))
    assert count_limit_violations(t, None, qd, **lim)["by_kind"]["acceleration"] == 1
    r = count_limit_violations(t, None, qd, **lim, cycle=np.array([0, 1, 3]))   # 2 cycles: 9 rad/s^2
    assert r["by_kind"]["acceleration"] == 0


# -- switch latencies ------------------------------------------------------------------------
def test_switches_too_late_or_unasked_are_counted_not_dropped():
    s = SwitchLatencies()
    s.event(1.0, "-global.a +global.b")
    s.groups(1.01, "global.b")                    # a monitor switch after 10 ms
    s.state(2.0, "LIFT_1")
    s.groups(2.05, "global.lift_1")               # a sequence switch after 50 ms
    s.event(3.0, "-global.lift_1 +global.c")
    s.groups(4.5, "global.c")                     # 1.5 s after its e_event: over the limit
    s.groups(5.0, "global.c global.d")            # nothing asked for d
    r = s.summary()
    assert r["n"] == 2 and r["monitor"]["n"] == 1 and r["sequence"]["n"] == 1
    assert r["monitor"]["p50"] == pytest.approx(10.0) and r["sequence"]["p50"] == pytest.approx(50.0)
    assert r["over_limit"] == 1 and r["over_limit_max_ms"] == pytest.approx(1500.0) and r["unmatched"] == 1
    assert r["unmatched_log"] == [[5.0, ["d"]]]


def test_a_switch_asked_by_a_state_the_sequence_has_already_left_is_the_states():
    # the overlapped start: MOVE_1 sends +pickup_lineup_1 and moves on to SCAN_1 before active_groups arrives
    s = SwitchLatencies()
    s.state(1.0, "MOVE_1")
    s.state(1.004, "SCAN_1")
    s.groups(1.03, "global.pickup_lineup_1")
    s.groups(5.0, "global.pickup_lineup_1 global.d")    # MOVE_1 is used up: nothing asked for d
    r = s.summary()
    assert r["sequence"]["n"] == 1 and r["sequence"]["p50"] == pytest.approx(30.0)
    assert r["unmatched"] == 1 and r["unmatched_log"] == [[5.0, ["d"]]]


def test_a_switch_received_before_its_e_event_is_matched_with_it():
    s = SwitchLatencies()
    s.groups(1.0, "global.b")                     # the same cycle's e_event arrives just after
    s.event(1.002, "-global.a +global.b")
    s.groups(2.0, "global.b global.c")            # nothing ever names c
    r = s.summary()
    assert r["monitor"]["n"] == 1 and r["monitor"]["p50"] == 0.0 and r["unmatched"] == 1


def test_a_sequence_state_waiting_for_an_event_is_not_taken_for_the_monitor_switch():
    """PICKUP_LINEUP_2 only waits for its monitor: the switch the monitor makes is the monitor's,
    even when active_groups arrives before the e_event."""
    s = SwitchLatencies()
    s.state(1.0, "PICKUP_LINEUP_2")
    s.groups(1.7, "global.pickup_closein_2")        # 0.7 s later, its e_event still on the way
    s.event(1.701, "exit")
    s.event(1.702, "-global.pickup_lineup_2 +global.pickup_closein_2")
    s.state(2.0, "LIFT_2")
    s.groups(2.01, "global.lift_2")                   # a sequence switch: no e_event names it
    r = s.summary()
    assert r["monitor"]["n"] == 1 and r["monitor"]["max"] == 0.0
    assert r["sequence"]["n"] == 1 and r["sequence"]["max"] == pytest.approx(10.0) and r["unmatched"] == 0


def test_an_exit_monitors_two_payloads_match_the_switch_that_came_before_them():
    """An exit monitor publishes "exit", then its argument; its switch may arrive before both."""
    s = SwitchLatencies()
    for k in range(3):
        t = 1.0 + k
        s.groups(t, f"global.g{k}")                 # the cycle's active_groups first
        s.event(t + 0.001, "exit")                   # then the first payload, which names no group
        s.event(t + 0.002, f"-global.g{k - 1} +global.g{k}")
    r = s.summary()
    assert r["monitor"]["n"] == 3 and r["monitor"]["max"] == 0.0 and r["unmatched"] == 0, r
    s.groups(5.0, "global.g2 global.h")              # nothing names h: unmatched once the limit passed
    s.event(6.5, "exit")
    assert s.summary()["unmatched"] == 1


# -- lower bound -------------------------------------------------------------------------------
def test_the_gripper_part_of_the_bound_is_the_models_nominal_stroke_not_a_measured_time():
    from etasl_ros_control.devices.robotiq_sim import GripperModel, contact_counts
    from etasl_ros_control.sequence.run_recorder import gripper_strokes
    from etasl_ros_control.sequence.lower_bound import gripper_lower_bound, path_lower_bound
    states = [(0.0, "OPEN_1"), (1.0, "CLOSE_1"), (9.0, "LIFT_1"), (12.0, "RELEASE_1"), (30.0, "RETRACT_1")]
    strokes = gripper_strokes(states, {1: 0.02})
    c = contact_counts(0.02)
    assert strokes == [(0.0, c), (c, 0.0)]
    # the model closes at 255 counts / 0.57 s at full speed: the simulator's numbers
    t_model = c / GripperModel().speed_counts_per_s(255)
    assert gripper_lower_bound(strokes, 255) == pytest.approx(2 * t_model)
    # a slower run (the states above took 8 s and 18 s) does not move the bound
    slow = [(0.0, "OPEN_1"), (1.0, "CLOSE_1"), (1.5, "LIFT_1"), (2.0, "RELEASE_1"), (2.5, "RETRACT_1")]
    assert gripper_strokes(slow, {1: 0.02}) == strokes
    seg = [(np.zeros(6), np.full(6, 0.1))]
    assert path_lower_bound(seg, np.full(6, 0.5), np.full(6, 10.0), strokes) == pytest.approx(
        path_lower_bound(seg, np.full(6, 0.5), np.full(6, 10.0)) + 2 * t_model)


# -- the run_report node when the control node does not answer ---------------------------------
@pytest.mark.timeout(90)
def test_run_report_node_without_a_control_node_writes_an_invalid_report_naming_why(roscore, tmp_path):
    env = dict(roscore.env)
    node = subprocess.Popen(["rosrun", "etasl_ros_control", "run_report", f"_report_dir:={tmp_path}",
                             "_harness:=rsi_sim", "_exit_on_done:=true", "__name:=run_report"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        pub = subprocess.Popen(["rostopic", "pub", "-l", "/peg_sequence/result", "std_msgs/String",
                                "data: '{\"outcome\": \"aborted\", \"reason\": \"test\", \"pegs\": []}'"],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            out, _ = node.communicate(timeout=60)
        finally:
            pub.terminate()
            pub.wait(10)
    finally:
        if node.poll() is None:
            node.kill()
            node.wait(10)
    paths = list(tmp_path.glob("*/report.json"))
    assert paths, out[-2000:]
    rep = json.loads(paths[0].read_text())
    assert rep["saturation_events"] is None and rep["late_commands"] is None and rep["limit_violations"] is None
    assert rep["unmeasured"]["saturation_events"].startswith("control report unavailable")
    assert rep["unmeasured"]["late_rsi_replies"].startswith("RSI simulator counters unavailable")
    assert validate_report(rep)


# -- plots: axes, lines and labels of the matplotlib figures ---------------------------------------
def _two_peg_run():
    """A jittered /joint_states stream of two pegs' motions (within the limits) with their group changes."""
    acc = np.zeros((1000, 2))
    acc[10:24, 0], acc[200:214, 0], acc[500:514, 1], acc[700:714, 1] = 9.0, -9.0, 9.0, -9.0
    q, v = _robot(acc)
    t, qs, vs = _received(q, v, 0)
    groups = [(0.0, "global.pickup_lineup_1"), (0.8, "global.insert_1"), (1.6, "global.retract_1"),
              (2.0, "global.pickup_lineup_2"), (2.8, "global.insert_2"), (3.5, "global.home")]
    wt = np.arange(0.0, 3.9, 0.01)
    w = np.zeros((len(wt), 6))
    w[:, 2] = np.where((wt > 0.9) & (wt < 1.5), 25.0, 0.0)
    return Samples(t=t, q=qs, qdot=vs, joint_names=["a1", "a2"], vmax=LIM["vmax"], amax=LIM["amax"],
                   qmin=LIM["qmin"], qmax=LIM["qmax"], wrench_t=wt, wrench=w, groups=groups)


def _hlines(ax) -> set:
    return {round(float(ln.get_ydata()[0]), 6) for ln in ax.get_lines()
            if len(set(np.ravel(ln.get_ydata()))) == 1 and len(ln.get_ydata()) == 2}


def test_joint_plot_shares_one_time_axis_draws_limits_and_differentiates_over_robot_cycles():
    import matplotlib.pyplot as plt
    s = _two_peg_run()
    fig = fig_joints(s)
    ax = fig.axes
    try:
        assert ax[2].get_xlabel() == "time since start [s]" and ax[2].get_xlim()[0] == 0.0
        assert ax[0].get_shared_x_axes().joined(ax[0], ax[2])
        assert {10.0, -10.0} <= _hlines(ax[2]) and {0.5, -0.5} <= _hlines(ax[1]) and {1.0, -1.0} <= _hlines(ax[0])
        acc = np.concatenate([ln.get_ydata() for ln in ax[2].get_lines()[::1] if len(ln.get_ydata()) > 2])
        assert np.abs(acc).max() <= 10.0 * 1.02                     # the robot stayed within 10 rad/s^2 ...
        stamps = np.gradient(s.qdot, s.t, axis=0)                   # ... receipt stamps would say otherwise
        assert np.abs(stamps).max() > 10.0 * 1.02
        assert {t.get_text() for t in ax[0].texts} == {"peg 1", "peg 2"}
    finally:
        plt.close(fig)


def test_force_plot_draws_the_cap_and_the_limit_and_labels_each_insertion_with_its_peg():
    import matplotlib.pyplot as plt
    s = _two_peg_run()
    fig = fig_forces(s)
    try:
        ax = fig.axes[0]
        labels = {ln.get_label(): ln for ln in ax.get_lines()}
        assert "force cap 40 N (task default)" in labels and "in-QP limit 48 N (task default)" in labels
        assert labels["force cap 40 N (task default)"].get_ydata()[0] == 40.0
        assert [t.get_text() for t in ax.texts] == ["peg 1", "peg 2"]
        assert [round(t.get_position()[0], 3) for t in ax.texts] == [1.2, 3.15]   # centred on insert_1, insert_2
        joints = fig_joints(s)
        assert ax.get_xlabel() == "time since start [s]" and ax.get_xlim() == joints.axes[2].get_xlim()  # one axis
        assert ax.get_xlim() == (0.0, float(s.t[-1]))
        plt.close(joints)
    finally:
        plt.close(fig)
    s.force_cap_n, s.force_limit_n = 30.0, 36.0
    fig = fig_forces(s)
    try:
        assert {"force cap 30 N", "in-QP limit 36 N"} <= {ln.get_label() for ln in fig.axes[0].get_lines()}
    finally:
        plt.close(fig)


def test_timeline_has_one_row_per_stage_with_the_peg_in_each_band():
    import matplotlib.pyplot as plt
    s = _two_peg_run()
    fig = fig_timeline(s)
    try:
        ax = fig.axes[0]
        assert [t.get_text() for t in ax.get_yticklabels()] == ["pickup_lineup", "insert", "retract", "home"]
        assert sorted(t.get_text() for t in ax.texts) == ["1", "1", "1", "2", "2"]
        assert ax.get_xlabel() == "time since start [s]" and ax.get_xlim()[0] == 0.0
    finally:
        plt.close(fig)


def test_a_host_count_above_the_robots_says_why_next_to_the_figure():
    ctl = _ctl()
    ctl["hw_counters"] = {"cycles": 10, "limit_violations": 0, "limit_violations_by_cause": {"command": 0,
                          "missing_reply": 0}, "limit_violations_by_joint": [0] * 6}
    host = dict(HOST, total=2, by_kind={"position": 0, "velocity": 0, "acceleration": 2})
    f = headline_figures("integrator", ctl, "", None, "", host, rt_policies={"x": {}})["figures"]
    assert f["robot_limit_violations"] == 0 and f["limit_violations"] == 2
    assert "robot side counted 0" in f["limit_violations_note"] and "limit_violations_log" in f["limit_violations_note"]
    f = headline_figures("integrator", ctl, "", None, "", dict(HOST, total=0), rt_policies={"x": {}})["figures"]
    assert "limit_violations_note" not in f
