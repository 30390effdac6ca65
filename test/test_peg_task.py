"""The peg-in-hole task file: loads, chains its groups, meets the error goals offline, caps the force."""
from __future__ import annotations

import numpy as np
import pytest

from etasl_ros_control.sequence.lower_bound import segment_lower_bound, trapezoid_time
from etasl_ros_control.sequence.offline import HOME, OfflineConfig, OfflinePegRun, make_solver

TWO_PEGS = {"n_pegs": 2}


@pytest.fixture(scope="module")
def solver_limits():
    """One compiled two-peg task shared by the module (compilation is cached on disk)."""
    return make_solver(TWO_PEGS)


def _run(solver_limits, **kw):
    s, lim = solver_limits
    cfg = OfflineConfig(n_pegs=kw.pop("n_pegs", 1), **kw)
    run = OfflinePegRun(cfg, s, lim)
    return run.run(), run


def test_task_declares_the_interface(solver_limits):
    s, _ = solver_limits
    assert s.input_types == {"speed": "Scalar", **{f"peg{i}_frame": "Frame" for i in range(1, 6)},
                             "block_frame": "Frame", "netft_data": "Wrench"}
    assert set(s.output_types) == {"ee_frame", "netft_transform", *[f"peg_hole_{i}" for i in range(1, 6)]}
    for i in (1, 2):
        for g in ("pickup_lineup", "pickup_closein", "lift", "insertion_lineup", "insert", "retract"):
            assert f"global.{g}_{i}" in s.groups
    assert "global.home" in s.groups and "global.hold" in s.groups
    hard = [r.name for r in s.ctx.rows if r.priority < 2]
    assert hard == ["gripper_above_table"]


def test_motion_rows_are_geometric3_mates_with_the_time_optimal_law(solver_limits):
    s, _ = solver_limits
    by_group: dict[str, list] = {}
    for r in s.ctx.rows:
        by_group.setdefault(r.group, []).append(r)
    for i in (1, 2):
        for g in ("pickup_lineup", "pickup_closein", "lift", "insertion_lineup", "insert", "retract"):
            rows = [r for r in by_group[f"global.{g}_{i}"] if not r.name.endswith("_force_limit")]
            names = sorted(r.name for r in rows)
            axial = f"{g}_{i}.plane.plane" if g == "pickup_closein" else f"{g}_{i}.plane.distance"
            # Concentric: 3 alignment rows (Gibbs vector) + 3 projection rows; one point-plane row
            assert names == sorted([f"{g}_{i}.concentric.align[{k}]" for k in range(3)]
                                   + [f"{g}_{i}.concentric.axis[{k}]" for k in range(3)] + [axial])
            assert all(r.controller == "time_optimal" and r.max_velocity > 0 and r.max_acceleration > 0
                       for r in rows)
        force = [r for r in by_group[f"global.insert_{i}"] if r.name.endswith("_force_limit")]
        assert len(force) == 1 and not force[0].equality


def test_hole_outputs_follow_the_block_input(solver_limits):
    s, _ = solver_limits
    s.start(HOME, 0.0)
    s.update(HOME, 0.004)
    h1 = s.output("peg_hole_1")[9:12]
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.1]
    s.set_input("block_frame", T)
    s.update(HOME, 0.008)
    h1b = s.output("peg_hole_1")[9:12]
    assert np.linalg.norm(h1b - h1) > 0.01
    assert h1b[2] == pytest.approx(0.1)


def test_one_peg_noise_off_meets_the_goals(solver_limits):
    res, run = _run(solver_limits, noise=False, seed=3)
    assert res["succeeded"], res["abort_reason"]
    p = res["pegs"][0]
    assert p["inserted"] is True and p["retries"] == 0
    assert p["lateral_error_mm"] <= 0.01
    assert p["depth_error_mm"] <= 0.1
    assert res["limit_violations"] == 0 and res["saturation_events"] == 0 and res["failed_solves"] == 0
    assert res["makespan_s"] <= 1.3 * res["lower_bound_s"]
    # the monitors chained the groups in this order (payload = the switch they applied)
    payloads = [e for _, e in run.rec.events if e != "exit"]   # each exit monitor: "exit", then this
    assert payloads == ["-global.pickup_lineup_1 +global.pickup_closein_1",
                        "fingers_around_1",      # the close-in's no-switch monitor: the gripper starts closing
                        "-global.pickup_closein_1 +global.hold",
                        "-global.lift_1 +global.insertion_lineup_1",
                        "-global.insertion_lineup_1 +global.insert_1",
                        "-global.insert_1 +global.hold",
                        "-global.retract_1 +global.pickup_lineup_2",
                        "-global.home +global.hold"]


def test_monitor_switches_groups_in_the_firing_cycle(solver_limits):
    s, lim = solver_limits
    run = OfflinePegRun(OfflineConfig(n_pegs=2, noise=False), s, lim)
    s.start(run.q, 0.0)
    run._scan_inputs()
    run._activate("+global.pickup_lineup_1")
    for _ in range(2000):
        run._step()
        if s.events:
            break
    assert s.events == ["exit", "-global.pickup_lineup_1 +global.pickup_closein_1"]
    assert s.active_groups == ["global", "global.pickup_closein_1"]


def test_force_cap_stops_the_insertion_and_the_retry_succeeds(solver_limits):
    # the first bar estimate is 1.2 mm off: the peg hits the bar beside the hole
    res, run = _run(solver_limits, noise=False, hole_bias_m=(0.0012, 0.0, 0.0), bias_scans=1)
    p = res["pegs"][0]
    assert p["retries"] == 1
    assert p["collisions"] >= 1
    assert p["inserted"] is True, res
    # the attempt ends at the force cap or, the task's force-guided search on, when the spiral gives up
    # (the rules world keeps a collided peg collided until it is above the entry: it cannot find the hole)
    caps = [e for _, e in run.rec.events
            if e in ("-global.insert_1 +global.insertion_lineup_1", "-global.search_1 +global.insertion_lineup_1")]
    assert len(caps) == 1
    assert res["limit_violations"] == 0


def test_force_cap_twice_aborts_with_the_robot_stopped(solver_limits):
    res, run = _run(solver_limits, noise=False, hole_bias_m=(0.0012, 0.0, 0.0), bias_scans=99)
    assert not res["succeeded"]
    assert "force cap" in res["abort_reason"]
    assert res["pegs"][0]["inserted"] is False
    assert np.all(np.abs(run.rec.qdot[-1]) < 1e-6)
    assert res["limit_violations"] == 0


def test_stop_request_mid_insertion_aborts_and_brakes(solver_limits):
    res, run = _run(solver_limits, noise=False, stop_at_s=0.0, record=True)
    assert not res["succeeded"] and res["abort_reason"] == "stop requested"
    assert np.all(np.abs(run.rec.qdot[-1]) < 1e-6)


def test_trapezoid_lower_bound():
    assert trapezoid_time(0.0, 1.0, 10.0) == 0.0
    assert trapezoid_time(1.0, 0.5, 10.0) == pytest.approx(1.0 / 0.5 + 0.5 / 10.0)
    assert trapezoid_time(0.01, 1.0, 10.0) == pytest.approx(2 * np.sqrt(0.01 / 10.0))
    assert segment_lower_bound([0, 0], [1.0, -2.0], [1.0, 1.0], [10.0, 10.0]) == pytest.approx(2.1)


def test_peg_missing_from_the_rack_aborts_at_the_grasp(solver_limits):
    s, lim = solver_limits
    run = OfflinePegRun(OfflineConfig(n_pegs=1, noise=False), s, lim)
    peg = run.scene.pegs[0]
    T_slot = peg.T_base.copy()
    peg.state = "dropped"
    peg.T_base = T_slot.copy()
    peg.T_base[:3, 3] += [0.0, 0.0, -1.0]        # gone from the rack ...
    scan = run.scene.scan

    def stale_scan():                             # ... while the camera still reports it there
        d = scan()
        d["peg_1"] = run.scene.camera.T_camera_base @ T_slot
        return d
    run.scene.scan = stale_scan
    res = run.run()
    assert not res["succeeded"]
    # the gripper closes on nothing (gOBJ 3), not on the peg the sequence meant to pick
    assert res["abort_reason"].startswith("gripper closed without an object"), res["abort_reason"]
    assert np.all(np.abs(run.rec.qdot[-1]) < 1e-6)
    assert res["limit_violations"] == 0
