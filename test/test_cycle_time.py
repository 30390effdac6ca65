"""Cycle time: the blended (TOPP-RA) lower bound, blending across switches, the overlapped gripper (offline)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from etasl_ros_control.sequence.cycle_time import time_breakdown
from etasl_ros_control.sequence.lower_bound import trapezoid_time
from etasl_ros_control.sequence.lower_bound_topp import (Span, axial_law_time, blended_lower_bound,
                                                         path_time_profile, task_contact_caps)
from etasl_ros_control.sequence.offline import TASK_FILE, OfflineConfig, OfflinePegRun, make_solver

DT = 0.004


def _bang_bang(d: float, v: float, a: float, slow: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
    """The analytic time-optimal rest-to-rest profile over ``d`` (limits v, a), played ``slow`` times slower."""
    T = trapezoid_time(d, v, a)
    ta = v / a if d > v * v / a else math.sqrt(d / a)
    vp = a * ta

    def pos(x: float) -> float:
        x = min(x, T)
        if x < ta:
            return 0.5 * a * x * x
        if x < T - ta:
            return 0.5 * a * ta * ta + vp * (x - ta)
        return d - 0.5 * a * (T - x) ** 2
    t = np.arange(0.0, T * slow + DT, DT)
    return t, np.array([pos(x / slow) for x in t]), T


@pytest.mark.parametrize("d", [0.05, 0.4, 1.5])
@pytest.mark.parametrize("slow", [1.0, 1.6, 3.0])
def test_bound_is_below_the_analytic_optimum_of_a_straight_joint_path(d, slow):
    vmax, amax = np.array([2.0, 1.5]), np.array([8.0, 6.0])
    t, p, T_opt = _bang_bang(d, 2.0, 8.0, slow)
    q = np.column_stack([p, 0.3 * p])          # joint 1 is the slowest; joint 2 within its limits
    _, tau = path_time_profile(t, q, vmax, amax)
    # no traversal of this path is faster than the bang-bang one: the bound is below it, and close
    assert tau[-1] <= T_opt
    assert tau[-1] >= 0.9 * T_opt


def test_bound_is_below_a_feasible_traversal_of_a_curved_path_and_its_pieces_add():
    # a quarter circle in two joints, traversed with a smooth (sin^2) speed profile well within the limits
    T = 2.0
    t = np.arange(0.0, T + DT, DT)
    s = (t / T) - np.sin(2 * np.pi * t / T) / (2 * np.pi)      # rest to rest
    q = np.column_stack([np.cos(0.5 * np.pi * s), np.sin(0.5 * np.pi * s)])
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    vmax = np.abs(qd).max(axis=0) * 1.5
    amax = np.abs(qdd).max(axis=0) * 1.5
    res = blended_lower_bound(t, q, vmax, amax, [Span(0.5, 0.9, 0.6, "grasp 1")])
    assert res["motion_s"] < T                       # the run itself is slower than optimal
    sp = res["spans"][0]
    assert 0 < sp["topp_s"] < 0.4 and sp["added_s"] == pytest.approx(0.6 - sp["topp_s"])
    assert res["lb_blended_s"] == pytest.approx(res["motion_s"] + sp["added_s"])
    assert res["lb_blended_s"] <= T + 0.2            # = T plus the span's excess over the run's 0.4 s


def test_axial_law_time_is_below_a_simulation_of_the_law():
    vmax, amax, K, e_end = 0.15, 2.0, 40.0, 1e-5
    for d in (0.002, 0.02, 0.05):
        e, t = d + e_end, 0.0
        while e > e_end:
            e -= min(vmax, K * e, math.sqrt(2 * amax * e)) * 1e-5
            t += 1e-5
        tl = axial_law_time(d, vmax, amax, K, e_end)
        assert tl <= t and tl >= 0.99 * t
    assert axial_law_time(0.02, vmax, amax) == pytest.approx((0.02 - vmax ** 2 / (2 * amax)) / vmax + vmax / amax)


def test_contact_caps_are_read_from_the_task_file_without_running_it(tmp_path):
    caps = task_contact_caps(TASK_FILE, {"insert_vmax": 0.1})
    assert caps["insert_vmax"] == 0.1 and caps["insert_amax"] > 0 and caps["K"] > 0 and caps["depth_tol"] > 0
    bad = tmp_path / "t.py"
    bad.write_text("DEFAULTS = {'K': 1.0}\n")
    with pytest.raises(Exception, match="insert_vmax"):
        task_contact_caps(str(bad))


def test_time_breakdown_splits_the_makespan_by_what_the_robot_did():
    groups = [(0.0, ""), (1.0, "pickup_lineup_1"), (2.0, "hold"), (2.5, "lift_1"), (3.0, "insert_1"),
              (3.5, "hold")]
    states = [(0.0, "SCAN_1"), (0.8, "OPEN_1"), (1.0, "PICKUP_LINEUP_1"), (2.0, "CLOSE_1"), (2.5, "LIFT_1"),
              (3.5, "RELEASE_1"), (3.6, "PLACED_1")]
    b = time_breakdown(groups, 0.0, 4.0, states)
    assert b == pytest.approx({"motion_s": 1.5, "contact_s": 0.5, "gripper_s": 0.6, "scan_s": 0.8,
                               "waiting_s": 0.6})


@pytest.fixture(scope="module")
def one_peg_run():
    solver, limits = make_solver({"n_pegs": 2})
    run = OfflinePegRun(OfflineConfig(n_pegs=1, noise=False, seed=3, record=True), solver, limits)
    return run.run(), run


def test_offline_run_beats_the_stop_and_go_bound_and_stays_above_the_blended_one(one_peg_run):
    res, run = one_peg_run
    assert res["succeeded"], res["abort_reason"]
    assert res["lb_blended_s"] is not None, res["lb_blended_pieces"]
    assert res["lb_blended_s"] <= res["makespan_s"] < res["lower_bound_s"]
    kinds = [s["kind"] for s in res["lb_blended_pieces"]["spans"]]
    assert kinds == ["grasp 1", "contact insert_1"]
    assert res["limit_violations"] == 0 and res["saturation_events"] == 0


def test_blended_switches_keep_the_accelerations_within_the_limits(one_peg_run):
    res, run = one_peg_run
    t, qdot = np.array(run.rec.t), np.array(run.rec.qdot)
    acc = np.abs(np.diff(qdot, axis=0)) / DT
    amax = run.limits.max_acceleration
    # every switch the monitors made while the robot moved (free-space blends), the cycles around it
    moving = [a for a, _ in run.rec.groups[1:] if np.abs(qdot[np.searchsorted(t, a) - 1]).max() > 0.05]
    assert len(moving) >= 3
    for a in moving:
        k = int(np.searchsorted(t, a))
        win = acc[max(k - 3, 0):k + 3]
        assert np.all(win <= amax * (1 + 1e-6) + 1e-6), (a, win.max(axis=0) / amax)


def test_overlapped_gripper_ends_on_the_gripper_status(one_peg_run):
    res, run = one_peg_run
    ev = dict((p, t) for t, p in run.rec.events)
    t_around, t_grasp = ev["fingers_around_1"], ev["-global.pickup_closein_1 +global.hold"]
    t_close = next(t for t, s in run.states if s == "CLOSE_1")
    lift = next(t for t, g in run.rec.groups if g == "lift_1")
    # the close was sent on the fingers_around event, before the robot reached the grasp pose
    assert t_close == pytest.approx(t_around, abs=DT) and t_close < t_grasp
    # the lift started after contact: the gripper model's stroke to the peg since the close, not a fixed time
    d = run.scene.state()["pegs"]["peg_1"]["diameter_m"]
    from etasl_ros_control.devices.robotiq_sim import contact_counts, nominal_stroke_time_s
    assert lift >= t_close + nominal_stroke_time_s(0, contact_counts(d)) - DT
    assert run.scene.state()["pegs"]["peg_1"]["state"] == "inserted"
    # the release: the retract started with the fingers still opening (gOBJ 0 then 3 at open)
    t_rel = next(t for t, s in run.states if s == "RELEASE_1")
    retract = next(t for t, g in run.rec.groups if g.startswith("retract_1"))
    assert retract - t_rel < nominal_stroke_time_s(contact_counts(d), 0) / 2



def test_the_fingers_touch_the_peg_after_the_close_in_came_to_rest(one_peg_run):
    # the grasp is defined by the geometry, not by when the world sees the close: when the fingers reach
    # the peg (a stroke time after the close) the tip is at the grasp pose and at rest, so a world that
    # samples the tool a 50 Hz joint_states period (or three) late still attaches the peg where it is
    res, run = one_peg_run
    from etasl_ros_control.devices.robotiq_sim import contact_counts, nominal_stroke_time_s
    t_close = next(t for t, s in run.states if s == "CLOSE_1")
    d = run.scene.state()["pegs"]["peg_1"]["diameter_m"]
    t_touch = t_close + nominal_stroke_time_s(0, contact_counts(d))
    t_grasp = dict((p, t) for t, p in run.rec.events)["-global.pickup_closein_1 +global.hold"]
    assert t_grasp < t_touch - 0.1
    t, tip = np.array(run.rec.t), np.array(run.rec.tip)
    k, k_late = int(np.searchsorted(t, t_touch)), int(np.searchsorted(t, t_touch - 0.06))
    assert np.linalg.norm(tip[k, :3] - tip[k_late, :3]) < 1e-5      # [m]; the depth tolerance is 1 mm


@pytest.mark.parametrize("close_radius_m, reason", [
    # the close sent 80 mm before the grasp pose: the fingers reach the peg while the tool still moves
    (0.08, "the fingers touched peg 1 before the close-in reached the grasp pose"),
    # 200 mm before: the stroke ends before the peg is between the fingers, they close on nothing
    (0.2, "gripper closed without an object (gOBJ 3)"),
])
def test_a_close_sent_too_early_aborts_naming_what_the_fingers_met(close_radius_m, reason):
    from etasl_ros_control.solver import SolverConfig
    tp = {"n_pegs": 1, "close_radius": close_radius_m, "pickup_height": 0.2}
    solver, limits = make_solver(tp, DT, SolverConfig(codegen=False))
    res = OfflinePegRun(OfflineConfig(n_pegs=1, noise=False, seed=3, record=False, task_params=tp),
                        solver, limits).run()
    assert not res["succeeded"]
    assert res["abort_reason"].startswith(reason), res["abort_reason"]


def test_jittered_host_stamps_are_regularised_to_the_robot_period():
    vmax, amax = np.array([2.0, 1.5]), np.array([8.0, 6.0])
    t, p, T_opt = _bang_bang(0.4, 2.0, 8.0, 1.3)
    q = np.column_stack([p, 0.3 * p])
    jitter = np.random.default_rng(1).uniform(-0.0012, 0.0012, len(t))
    _, clean = path_time_profile(t, q, vmax, amax)
    _, jit = path_time_profile(t + jitter, q, vmax, amax, period_s=DT)
    assert jit[-1] == pytest.approx(clean[-1], rel=1e-9)
    assert jit[-1] <= T_opt


@pytest.mark.parametrize("cut", ["end", "start"])
def test_a_window_cut_while_the_robot_moves_still_has_a_bound_below_the_optimum(cut):
    # the makespan may end on a tolerance before the robot is at rest (CI: "TOPP-RA: no feasible traversal");
    # cut a time-optimal bang-bang run at 97 % (or from 3 %): it is itself the optimum of what is left
    vmax, amax = np.array([2.0, 1.5]), np.array([8.0, 6.0])
    t, p, _ = _bang_bang(0.4, 2.0, 8.0)
    q = np.column_stack([p, 0.3 * p])
    sel = slice(0, int(0.97 * len(t))) if cut == "end" else slice(int(0.03 * len(t)), None)
    t, q = t[sel], q[sel]
    with pytest.raises(RuntimeError):          # the run's own ds/dt = 1 at a moving end is infeasible
        path_time_profile(t, q, vmax, amax)
    res = blended_lower_bound(t, q, vmax, amax)
    assert res["topp_sd_ends"] == 0.0 and res["topp_end_allowance_s"] > 0
    assert 0.9 * (t[-1] - t[0]) <= res["lb_blended_s"] <= t[-1] - t[0]


def test_a_standstill_where_toppras_solver_returns_nan_still_has_a_bound(monkeypatch):
    # 30 /joint_states samples of a CI run (rostest peg_sim, integrator, 8 ms): the robot creeps at rest
    # (q' ~ 1e-6) just before a start at the acceleration limit; seidel's LP returned NaN at one grid point
    # and the report's lb_blended_s was unmeasured ("TOPP-RA: no feasible traversal of the run's path")
    import etasl_ros_control.sequence.lower_bound_topp as topp
    d = np.load(Path(__file__).parent / "data" / "topp_seidel_nan.npz")
    t, q, vmax, amax, period = d["t"], d["q"], d["vmax"], d["amax"], float(d["period"])
    monkeypatch.setattr(topp, "_NAN_GRID_RETRIES", 0)
    with pytest.raises(RuntimeError):           # the solver's NaN, without dropping its grid point
        path_time_profile(t, q, vmax, amax, period_s=period, sd_ends=0.0)
    monkeypatch.undo()
    res = blended_lower_bound(t, q, vmax, amax, period_s=period)
    assert 0.5 * (t[-1] - t[0]) < res["lb_blended_s"] <= t[-1] - t[0]
