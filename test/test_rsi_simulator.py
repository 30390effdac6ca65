"""Robot-side RSI simulator: RSI's own stops, corrections, servo lag, fault injection (real UDP)."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from etasl_ros_control.hardware.kuka_rsi.rsi_xml import RsiState, format_reply
from etasl_ros_control.hardware.rsi_simulator import Faults, RsiSimulator

pytestmark = pytest.mark.timeout(60)
REPO = Path(__file__).resolve().parents[1]
START = (0.0, -90.0, 90.0, 0.0, 90.0, 0.0)


class Host:
    """A minimal host on a real socket answering every datagram with ``answer(state)``."""

    def __init__(self, mode: str, answer):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.address = self.sock.getsockname()
        self.mode = mode
        self.answer = answer
        self.state = RsiState(mode)
        self.received = []
        self._stop = False
        self._th = threading.Thread(target=self._loop, daemon=True)
        self._th.start()

    def _loop(self):
        self.sock.settimeout(0.05)
        while not self._stop:
            try:
                data, addr = self.sock.recvfrom(8192)
            except socket.timeout:
                continue
            except OSError:
                return
            self.received.append(data)
            try:
                ipoc = self.state.parse(data)
            except Exception:
                continue
            vals = self.answer(self.state)
            if vals is not None:
                self.sock.sendto(format_reply(self.mode, vals, ipoc), addr)

    def close(self):
        self._stop = True
        self._th.join(2)
        self.sock.close()


def run_until(sim: RsiSimulator, cond, limit_s: float = 20.0) -> None:
    t_end = time.monotonic() + limit_s
    while not cond() and time.monotonic() < t_end:
        sim.run(0.05)


@pytest.fixture
def host_sim(request):
    made = []

    def make(mode, answer, **kw):
        host = Host(mode, answer)
        sim = RsiSimulator(host.address, mode=mode, **kw)
        made.append((host, sim))
        return host, sim

    yield make
    for host, sim in made:
        sim.close()
        host.close()


def test_no_replies_stop_rsi_after_100(host_sim):
    host, sim = host_sim("position", lambda s: None)
    run_until(sim, lambda: sim.stopped)
    st = sim.stats()
    assert st["stopped"] and st["stop_reason"] == "RSI stopped: 100 late or missing replies"
    assert st["late_or_missing"] == 100 and st["missing_replies"] == 100
    n = len(host.received)
    sim.run(0.05)                               # a stopped robot sends nothing
    assert len(host.received) == n
    # the robot's Delay element counts them
    last = RsiState("position")
    last.parse(host.received[-1])
    assert last.delay == 99


def test_correction_beyond_90_deg_trips_axiscorrmon(host_sim):
    host, sim = host_sim("position", lambda s: (0.0, 0.0, 0.0, 0.0, 0.0, 91.0), max_late=10**9)
    run_until(sim, lambda: sim.stopped)
    assert sim.stop_reason.startswith("AXISCORRMON: A6 correction 91.000 deg outside +-90")
    assert np.all(np.abs(sim.actual_deg - np.array(START)) <= 90.0)


def test_joint_limit_trips_the_robot(host_sim):
    host, sim = host_sim("velocity", lambda s: (0.0, 0.0, 0.0, 0.0, 0.5, 0.0), max_late=10**9)
    run_until(sim, lambda: sim.stopped)
    assert sim.stop_reason.startswith("software limit switch A5")
    assert sim.actual_deg[4] <= 120.0


def test_velocity_increments_accumulate_and_servo_lag_follows(host_sim):
    answers = []

    def answer(s):
        answers.append(1)
        return (0.01, 0.0, 0.0, 0.0, 0.0, -0.02) if len(answers) <= 50 else (0.0,) * 6

    host, sim = host_sim("velocity", answer, servo_tau=0.02, max_late=10**9, trace=1000)
    run_until(sim, lambda: sim.c["replies_ok"] >= 20 and sim.velocity_deg_s[0] > 0)
    lagging = sim.actual_deg - np.array(START)
    assert 0 < lagging[0] < sim.target_deg[0] - START[0]
    run_until(sim, lambda: len(answers) >= 200)
    applied = np.sum([r for _, r in sim.trace if r is not None], axis=0)
    np.testing.assert_allclose(sim.target_deg - np.array(START), applied, atol=1e-9)
    assert 0 < applied[0] <= 0.5 + 1e-9 and applied[5] == pytest.approx(-2 * applied[0])
    np.testing.assert_allclose(sim.actual_deg, sim.target_deg, atol=1e-6)   # lag settled


def test_fault_injection_is_seeded_and_counted(host_sim):
    faults = Faults(drop_rate=0.05, duplicate_rate=0.05, reorder_rate=0.05, garbage_rate=0.05,
                    burst_length=3, burst_period=50, seed=11)
    counts = []
    for _ in range(2):
        host, sim = host_sim("velocity", lambda s: (0.0,) * 6, faults=faults, max_late=10**9)
        sim.run(max_cycles=200)
        st = sim.stats()
        counts.append({k: st[k] for k in ("dropped", "garbage", "duplicated", "reordered")})
    assert counts[0] == counts[1]
    assert all(v > 0 for v in counts[0].values())
    assert counts[0]["dropped"] >= 3 * 3


def test_cli_no_ros_runs_for_a_duration_and_prints_stats():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as host:
        host.bind(("127.0.0.1", 0))
        env = dict(os.environ, PYTHONPATH=str(REPO / "src"))
        out = subprocess.run(
            [sys.executable, str(REPO / "scripts" / "kuka_rsi_simulator"), "--no-ros", "--port",
             str(host.getsockname()[1]), "--mode", "position", "--duration", "0.2", "--drop-rate", "0.5"],
            env=env, capture_output=True, text=True, timeout=30)
        assert out.returncode == 0, out.stderr
        st = json.loads(out.stdout.strip().splitlines()[-1])
        assert st["mode"] == "position" and st["cycles"] > 0 and st["dropped"] > 0
        host.settimeout(1.0)
        assert b"<ASPos" in host.recv(8192)


class _StallOnce:
    """Stands in for the simulator module's ``select``: the first wait of cycle ``at`` sleeps ``stall_s``.

    ``running`` is clear while the stall lasts: a host that waits on it is frozen with the
    simulator (both on one stalled CPU)."""

    def __init__(self, sim, at: int, stall_s: float):
        import select as real
        self.real, self.sim, self.at, self.stall_s, self.done = real, sim, at, stall_s, False
        self.running = threading.Event()
        self.running.set()

    def select(self, r, w, x, timeout):
        if not self.done and self.sim.cycle == self.at:
            self.done = True
            self.running.clear()
            time.sleep(self.stall_s)          # the simulator is not running (a stolen CPU)
            self.running.set()
            return [], [], []
        return self.real.select(r, w, x, timeout)


def _delay_host_at(ipoc_cycle: list, delay_s: float, gate: list | None = None):
    """Host answer: zero increments; the datagram of the 20th cycle is answered ``delay_s`` late.
    With ``gate`` ([a _StallOnce]) the host is frozen while the simulator is (it waits for it)."""
    def answer(state):
        ipoc_cycle[0] += 1
        if gate:
            if ipoc_cycle[0] == 21:           # a host on the stalled CPU cannot answer before the stall began
                deadline = time.monotonic() + 1.0
                while not gate[0].done and time.monotonic() < deadline:
                    time.sleep(0.0002)
            gate[0].running.wait(1.0)
        if ipoc_cycle[0] == 21:
            time.sleep(delay_s)
        return [0.0] * 6
    return answer


def test_own_stall_between_cycles_is_not_blamed_on_the_host(host_sim):
    host, sim = host_sim("velocity", lambda s: [0.0] * 6, overrun_tolerance=0.005)

    class StallingControl:               # polled once per cycle, after the reply deadline
        n = 0

        def poll(self):
            self.n += 1
            if self.n == 20:
                time.sleep(0.03)
            return False

    sim.run(control=StallingControl(), max_cycles=60)
    st = sim.stats()
    assert st["overruns"] >= 1
    assert st["late_or_missing"] == 0 and st["replies_ok"] == 60


def _run_with_one_stall(host_sim, monkeypatch, host_delay_s: float, stall_s: float = 0.03,
                        shared_cpu: bool = True, freeze_credit: bool | None = True,
                        host_frozen_too: bool = False, period: float = 0.004) -> tuple[dict, bool]:
    """40 cycles; the simulator stalls ``stall_s`` right after sending cycle 20's datagram,
    which the host answers ``host_delay_s`` after receipt (``host_frozen_too``: after the stall
    ended, as a host on the same stalled CPU). ``freeze_credit`` True states that the priority
    condition of the credit holds (this test process is not real-time; None: the audit decides).
    Returns the stats and whether the robot took that reply (the other cycles depend on this
    test process's timing)."""
    import etasl_ros_control.hardware.rsi_simulator as mod
    # threshold 2 ms here: this test's host sleeps, so the CPU idles, and a virtual machine wakes a
    # sleeper on an idle CPU up to ~1 ms late (the launch's I/O child spins: 0.2 ms is enough there)
    gate: list = []
    host, sim = host_sim("velocity", _delay_host_at([0], host_delay_s, gate if host_frozen_too else None),
                         shared_cpu=shared_cpu, freeze_threshold=0.002, trace=64, freeze_credit=freeze_credit,
                         period=period)
    stall = _StallOnce(sim, at=20, stall_s=stall_s)
    gate.append(stall)
    monkeypatch.setattr(mod, "select", stall)
    sim.run(max_cycles=40)
    assert stall.done
    st = sim.stats()
    return st, st["trace"][20][1] is not None


def test_the_robots_time_stands_still_while_the_simulator_is_frozen(host_sim, monkeypatch):
    # answered 31 ms after the datagram, 30 ms of which the robot was frozen: 1 ms robot time
    st, taken = _run_with_one_stall(host_sim, monkeypatch, 0.031)
    assert taken and st["freezes"] >= 1 and st["frozen_us"] >= 29_000
    assert st["freeze_credited_cycles"] >= 1 and st["credited_us"] == st["frozen_us"]


def test_a_reply_that_came_while_the_simulator_was_frozen_is_in_time(host_sim, monkeypatch):
    # after the deadline in wall time, but the robot's time stood still
    st, taken = _run_with_one_stall(host_sim, monkeypatch, 0.012)
    assert taken and st["freezes"] >= 1 and st["freeze_credited_cycles"] >= 1


def test_a_freeze_across_the_deadline_is_not_blamed_on_a_host_frozen_with_it(host_sim, monkeypatch):
    # frozen 25 ms from just after the send, past the deadline of a 20 ms cycle (long, so that
    # this test's threads have time to answer on a loaded machine); the host, on the same
    # stalled CPU, answers as soon as the stall ends: late by the wall clock, credited
    st, taken = _run_with_one_stall(host_sim, monkeypatch, 0.0, stall_s=0.025, host_frozen_too=True, period=0.02)
    assert taken and st["freezes"] >= 1
    assert st["late_wall_clock"] >= 1 and st["freeze_credited_cycles"] >= 1


def test_without_the_priority_condition_a_freeze_is_not_credited(host_sim, monkeypatch):
    # only the simulator stalls; the unfrozen host answers 5 ms late. This test process runs
    # SCHED_OTHER, so the audit turns the credit off: the host is late as the robot counts
    st, taken = _run_with_one_stall(host_sim, monkeypatch, 0.005, stall_s=0.0055, freeze_credit=None)
    assert not st["freeze_credit"] and "not real-time" in st["freeze_credit_reason"], st["freeze_credit_reason"]
    assert "kuka_rsi_simulator" in st["rt_policies"]
    assert not taken and st["freezes"] >= 1 and st["host_missed"] >= 1
    assert st["credited_us"] == 0 and st["freeze_credited_cycles"] == 0
    assert st["host_late_not_explained_by_freeze"] >= 1
    assert st["late_wall_clock"] == st["freeze_credited_cycles"] + st["host_late_not_explained_by_freeze"]


def test_without_a_shared_cpu_the_simulators_freeze_is_not_the_hosts(host_sim, monkeypatch):
    st, taken = _run_with_one_stall(host_sim, monkeypatch, 0.005, stall_s=0.0055, shared_cpu=False)
    assert not taken and st["freezes"] == 0 and st["host_missed"] >= 1


def test_a_reply_later_than_the_time_given_back_stays_late(host_sim, monkeypatch):
    # 36 ms after the datagram, 30 ms frozen: 6 ms robot time, later than the 4 ms period
    st, taken = _run_with_one_stall(host_sim, monkeypatch, 0.036)
    assert not taken and st["freezes"] >= 1
    assert st["host_missed"] == st["missing_replies"] and st["late_replies"] >= 1


class _FakeFreeze:
    """Stands in for the simulator module's ``time`` and ``select``: at the first wait of cycle
    ``at`` the clock jumps by ``jump_s`` without sleeping (a freeze of exactly that length)."""

    def __init__(self, sim, at: int, jump_s: float):
        import select as real_select
        import time as real_time
        self.rs, self.rt, self.sim, self.at, self.jump_s = real_select, real_time, sim, at, jump_s
        self.offset, self.done = 0.0, False

    def monotonic(self):
        return self.rt.monotonic() + self.offset

    def time(self):
        return self.rt.time() + self.offset

    def select(self, r, w, x, timeout):
        if not self.done and self.sim.cycle == self.at:
            self.done = True
            self.offset += self.jump_s
            return [], [], []
        return self.rs.select(r, w, x, timeout)


def test_the_credit_is_the_lateness_of_the_wake_up_not_the_intended_sleep(host_sim, monkeypatch):
    import etasl_ros_control.hardware.rsi_simulator as mod
    # a 50 ms cycle, so that a wait may be 20 ms long and the difference shows on a loaded machine
    host, sim = host_sim("velocity", lambda s: [0.0] * 6, shared_cpu=True, freeze_credit=True,
                         freeze_threshold=0.002, freeze_slice=0.020, period=0.05)
    fake = _FakeFreeze(sim, at=5, jump_s=0.060)
    monkeypatch.setattr(mod, "select", fake)
    monkeypatch.setattr(mod, "time", fake)
    sim.run(max_cycles=8)
    st = sim.stats()
    assert fake.done and st["freezes"] >= 1
    # the wait asked to sleep 20 ms and came back 60 ms later: 40 ms of freeze, not 60
    assert 40_000 <= st["frozen_us"] < 50_000, st["frozen_us"]


def test_a_late_host_is_late_when_the_simulator_kept_its_time(host_sim):
    host, sim = host_sim("velocity", _delay_host_at([0], 0.006))
    sim.run(max_cycles=40)
    st = sim.stats()
    assert st["missing_replies"] >= 1 and st["host_missed"] == st["missing_replies"]


def test_missing_replies_to_dropped_datagrams_are_not_the_hosts(host_sim):
    host, sim = host_sim("velocity", lambda s: [0.0] * 6, faults=Faults(burst_length=5, burst_period=20))
    sim.run(max_cycles=60)
    st = sim.stats()
    assert st["dropped"] == 10 and st["missing_replies"] == 10 and st["host_missed"] == 0


def test_the_simulators_own_late_send_does_not_shorten_the_hosts_window(host_sim):
    # cycle 20's datagram leaves 1.5 ms late (the simulator stalled); the host answers it
    # 3 ms after receipt, within its period from the send but after the nominal deadline
    host, sim = host_sim("velocity", _delay_host_at([0], 0.003), trace=64)
    real_flush, done = sim._flush, []

    def late_flush(now):
        if sim.cycle == 20 and not done:
            done.append(1)
            time.sleep(0.0015)
            now = time.monotonic()
        real_flush(now)
    sim._flush = late_flush
    sim.run(max_cycles=40)
    st = sim.stats()
    assert done and st["trace"][20][1] is not None      # that cycle's reply was taken


# -- the robot judges its executed motion ---------------------------------------------------
def _kr6_limits(vmax: float = 0.5, amax: float = 10.0, qmax_a1: float | None = None):
    from etasl_ros_control.limits import JointLimitsArrays
    lo, hi = np.radians([-170, -190, -120, -185, -120, -350]), np.radians([170, 45, 156, 185, 120, 350])
    if qmax_a1 is not None:
        hi[0] = qmax_a1
    return JointLimitsArrays([f"joint_a{i}" for i in range(1, 7)], lo, hi, np.full(6, vmax), np.full(6, amax))


def _ramp_host(v_target: float, amax: float, dt: float = 0.004, n_ramp: int | None = None):
    """Velocity-mode host: A1 speeds up at ``amax`` to ``v_target`` [rad/s] and cruises (increments in deg)."""
    state = {"v": 0.0}

    def answer(_s):
        dv = amax * dt
        state["v"] = min(v_target, state["v"] + dv)
        return [np.degrees(state["v"] * dt), 0.0, 0.0, 0.0, 0.0, 0.0]
    return answer


def test_a_motion_at_exactly_the_limits_is_no_violation(host_sim):
    # speeding up at exactly amax to exactly vmax: within the wire's rounding, nothing is broken
    host, sim = host_sim("velocity", _ramp_host(0.5, 10.0), limits=_kr6_limits(0.5, 10.0), max_late=10**9)
    sim.run(max_cycles=80)
    st = sim.stats()
    assert st["replies_ok"] >= 70 and st["max_robot_velocity"][0] == pytest.approx(0.5, rel=1e-4)
    assert st["limit_violations_by_cause"]["command"] == 0
    # (this test's host thread may miss a reply on a loaded machine: the robot's own +0 is the other cause)
    assert st["limit_violations_by_cause"]["missing_reply"] == 0 or st["missing_replies"] > 0


def test_commands_over_the_velocity_and_acceleration_limits_are_counted_as_the_hosts(host_sim):
    # the host asks 0.6 rad/s at once from rest on A1: every cycle over vmax, the first also over amax
    host, sim = host_sim("velocity", lambda s: [np.degrees(0.6 * 0.004), 0, 0, 0, 0, 0],
                         limits=_kr6_limits(0.5, 10.0), max_late=10**9)
    sim.run(max_cycles=40)
    st = sim.stats()
    n = st["replies_ok"]
    assert n >= 30
    assert st["limit_violations_by_kind"]["velocity"] == n and st["limit_violations_by_kind"]["acceleration"] >= 1
    assert st["limit_violations_by_cause"]["command"] >= n
    assert st["limit_violations_by_cause"]["missing_reply"] == 0 or st["missing_replies"] > 0
    by_joint = st["limit_violations_by_joint"]
    assert by_joint[0] == st["limit_violations"] and sum(by_joint[1:]) == 0


def test_a_position_beyond_the_limits_is_counted(host_sim):
    # the judged limit for A1 is 0.002 rad: a slow motion in its limits for speed passes it
    host, sim = host_sim("velocity", _ramp_host(0.1, 10.0), limits=_kr6_limits(qmax_a1=0.002), max_late=10**9,
                         start_deg=(0.0, -90.0, 90.0, 0.0, 90.0, 0.0))
    sim.run(max_cycles=60)
    st = sim.stats()
    assert np.degrees(0.002) < sim.actual_deg[0]
    assert st["limit_violations_by_kind"]["position"] >= 1 and st["limit_violations_by_kind"]["velocity"] == 0
    assert st["limit_violations_by_cause"]["command"] >= st["limit_violations_by_kind"]["position"] \
        - st["missing_replies"] >= 1


def test_lost_datagrams_while_moving_are_the_missing_reply_cause(host_sim):
    # cruising at 0.3 rad/s; each lost datagram makes the robot add nothing for a cycle (velocity mode):
    # it stops and restarts A1 within two cycles, beyond amax, but not by the host's commands
    host, sim = host_sim("velocity", _ramp_host(0.3, 10.0), limits=_kr6_limits(0.5, 10.0), max_late=10**9,
                         faults=Faults(burst_length=2, burst_period=40))
    sim.run(max_cycles=120)
    st = sim.stats()
    assert st["dropped"] >= 4
    assert st["limit_violations_by_cause"]["missing_reply"] >= 2
    assert st["limit_violations_by_cause"]["command"] == 0


def test_without_limits_the_robot_does_not_judge_and_says_so(host_sim):
    host, sim = host_sim("velocity", lambda s: [1.0, 0, 0, 0, 0, 0], max_late=10**9)
    sim.run(max_cycles=10)
    st = sim.counters()
    assert st["limit_violations"] is None and st["limit_violations_by_joint"] is None


def test_round_trip_figures_come_from_a_bounded_histogram(host_sim):
    # every in-time reply's round trip is counted in a fixed set of bins (a soak of hours neither grows the
    # robot's memory nor stops counting after a fixed number of cycles)
    host, sim = host_sim("position", lambda s: (0.0,) * 6)
    bins = sim._rtt_hist.shape
    run_until(sim, lambda: sim.stats()["replies_ok"] >= 50)
    st = sim.stats()
    assert sim._n_rtt == int(sim._rtt_hist.sum()) == st["replies_ok"]
    assert 0.0 < st["rtt_p50_ms"] <= st["rtt_p99_ms"] <= st["rtt_max_ms"]
    assert sim._rtt_hist.shape == bins
