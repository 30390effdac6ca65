"""ControlLoop and LimitEnforcer (ROS-free): the per-joint limit rules against an independent numpy
reference, non-finite commands, hardware faults and reconnects as the loop handles them."""
from __future__ import annotations

import numpy as np
import pytest

from etasl_ros_control.control.control_loop import ControlLoop, LimitEnforcer
from etasl_ros_control.control.controller_base import ControllerBase
from etasl_ros_control.control.controller_manager import ControllerManager, ControllerRegistry
from etasl_ros_control.control.hardware_interface import VELOCITY_JOINT_INTERFACE
from etasl_ros_control.control.outbox import Outbox
from etasl_ros_control.hardware.integrator import IntegratorHW
from etasl_ros_control.limits import JointLimitsArrays, VelocityJointSaturation, braking_step, stopping_velocity

J = [f"j{i}" for i in range(6)]
DT = 0.004


def lim(inf_amax: bool = False) -> JointLimitsArrays:
    amax = np.array([10.0, 5.0, 8.0, 20.0, 3.0, np.inf if inf_amax else 12.0])
    return JointLimitsArrays(J, np.full(6, -1.0), np.array([1.0, 1.0, 2.0, 1.0, np.inf, 1.0]),
                             np.array([1.0, 0.8, 1.2, 2.0, 0.5, 1.5]), amax)


def reference(cmd, prev, q, limits, dt, hold, free):
    """The rules as numpy calls (the enforcer's former implementation), on copies."""
    cmd, prev = cmd.copy(), prev.copy()
    amax = np.where(np.isfinite(limits.max_acceleration), limits.max_acceleration, 1e9)
    if hold:
        cmd[:] = braking_step(prev, amax, dt, np.zeros(6))
    elif free.any():
        b = np.copysign(np.maximum(np.abs(prev) - amax * dt, 0.0), prev)
        cmd[free] = b[free]
    a = np.maximum(limits.max_position - q, 0.0)
    b = np.maximum(q - limits.min_position, 0.0)
    vhi = np.minimum(stopping_velocity(a, amax, dt), a / dt)
    vlo = -np.minimum(stopping_velocity(b, amax, dt), b / dt)
    guard = int(np.count_nonzero((cmd > vhi + 1e-9) | (cmd < vlo - 1e-9)))
    np.clip(cmd, vlo, vhi, out=cmd)
    sat = VelocityJointSaturation(limits)
    sat.prev[:] = prev
    n_sat = sat.enforce(cmd, dt)
    return cmd, guard, n_sat


@pytest.mark.parametrize("inf_amax", [False, True])
def test_enforcer_matches_the_numpy_rules(inf_amax):
    limits = lim(inf_amax)
    hw = IntegratorHW(J, initial_position=np.zeros(6), realtime=False)
    enf = LimitEnforcer(hw, limits)
    rng = np.random.default_rng(3)
    for k in range(1500):
        claimed = rng.random(6) < 0.8
        hw.interfaces[VELOCITY_JOINT_INTERFACE].claims.clear()
        for i in np.flatnonzero(claimed):
            hw.interfaces[VELOCITY_JOINT_INTERFACE].claims[J[i]] = "c"
        enf.hold = rng.random() < 0.1
        hw.position[:] = rng.uniform(-1.05, 1.05, 6)          # sometimes beyond a limit
        prev = rng.uniform(-2, 2, 6) * (rng.random(6) < 0.9)
        enf.sat.prev[:] = prev
        cmd = rng.uniform(-3, 3, 6)
        hw.velocity_command[:] = cmd
        g0, s0 = enf.guard_events, enf.saturation_events
        enf.enforce(DT)
        want, guard, sat = reference(cmd, prev, hw.position, limits, DT, enf.hold, ~claimed)
        np.testing.assert_allclose(hw.velocity_command, want, rtol=1e-12, atol=1e-12, err_msg=f"cycle {k}")
        np.testing.assert_allclose(enf.sat.prev, want, rtol=1e-12, atol=1e-12)
        assert enf.guard_events - g0 == guard and enf.saturation_events - s0 == sat, k


def test_a_non_finite_command_brakes_that_joint_and_never_reaches_the_state():
    limits = lim()
    hw = IntegratorHW(J, initial_position=np.zeros(6), realtime=False)
    for j in J:
        hw.interfaces[VELOCITY_JOINT_INTERFACE].claims[j] = "c"
    enf = LimitEnforcer(hw, limits)
    for _ in range(50):
        hw.read(0, DT)
        hw.velocity_command[:] = 0.5
        enf.enforce(DT)
        hw.write(0, DT)
    v = enf.sat.prev.copy()
    hw.read(0, DT)
    hw.velocity_command[:] = 0.5
    hw.velocity_command[1] = np.nan
    hw.velocity_command[2] = np.inf
    enf.enforce(DT)
    assert enf.bad_commands == 2
    assert hw.velocity_command[1] == pytest.approx(v[1] - limits.max_acceleration[1] * DT)
    assert hw.velocity_command[2] == pytest.approx(v[2] - limits.max_acceleration[2] * DT)
    hw.write(0, DT)
    assert np.all(np.isfinite(hw.position)) and np.all(np.isfinite(enf.sat.prev))


class _Push(ControllerBase):
    def init(self, hw, params, env):
        self.claimed = [(VELOCITY_JOINT_INTERFACE, list(hw.joint_names))]
        self._cmd = hw.get(VELOCITY_JOINT_INTERFACE).command
        self.events = []
        return True

    def update(self, time, period):
        self._cmd[:] = 0.2

    def on_hardware_event(self, time, text):
        self.events.append(text)


class _FlakyHW(IntegratorHW):
    """An integrator that can lose its 'robot' like the RSI driver does (fault, restart, reconnect)."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.fault = ""
        self.connection_id = 1
        self.reconnected = False
        self.silent = False
        self.restarts = 0
        self._back = False

    def wait_for_cycle(self, timeout):
        self.reconnected, self._back = self._back, False
        if self.silent:
            return False
        if self.fault:
            return False
        return super().wait_for_cycle(timeout)

    def lose(self, reason):
        self.silent = True
        self.fault = reason

    def restart(self):
        self.restarts += 1
        self.fault = ""

    def come_back(self):
        self.silent = False
        self.connection_id += 1
        self._back = True


def test_hardware_loss_aborts_every_running_controller_and_reconnect_is_announced():
    reg = ControllerRegistry()
    reg.register("t/Push", _Push)
    hw = _FlakyHW(J, initial_position=np.zeros(6), realtime=False)
    cm = ControllerManager(hw, {"p": {"type": "t/Push"}, "q": {"type": "t/Push"}}.get, registry=reg)
    box = Outbox()
    box.start()
    loop = ControlLoop(hw, cm, lim(), outbox=box)
    assert cm.load_controller("p") and cm.load_controller("q") and cm.switch_controller(["p"], [], 2)
    for _ in range(10):
        assert loop.step()
    hw.lose("no RSI datagram for 1.00 s (limit 1.00 s)")
    assert not loop.step()
    assert cm.get("p").state == "aborted"
    assert cm.get("p").abort_reason == "hardware: no RSI datagram for 1.00 s (limit 1.00 s)"
    assert cm.get("q").state == "initialized"            # not running: left alone
    assert loop.hw_fault and loop.hw_losses == 1
    assert not hw.interfaces[VELOCITY_JOINT_INTERFACE].claims
    # explicit restart through the loop thread, then the robot comes back
    loop.request_hw_restart()
    assert not loop.step() and hw.restarts == 1
    hw.come_back()
    assert loop.step()
    assert cm.get("p").events == ["hardware: reconnected"]
    assert cm.get("q").events == ["hardware: lost: no RSI datagram for 1.00 s (limit 1.00 s)", "hardware: reconnected"]
    assert cm.get("p").state == "aborted"                # stays stopped until started again
    assert loop.hw_fault == "" and loop.hw_recoveries == 1
    assert cm.switch_controller(["p"], [], 2)
    assert loop.step() and cm.get("p").state == "running"
    box.stop()
    assert box.errors == 0 and box.done >= 2


def test_a_robot_lost_after_a_controller_aborted_on_its_own_fault_is_named_on_its_events():
    """Faults two at a time (bench/faults.py --pairs, rsi_robot_restart+netft_silent): the controller aborted on a
    stale input, then the robot is lost. It is not aborted again, but the loss is named to it (its e_event), as
    the reconnect is: before, it heard only 'hardware: reconnected', of a loss nobody had named to it."""
    reg = ControllerRegistry()
    reg.register("t/Push", _Push)
    hw = _FlakyHW(J, initial_position=np.zeros(6), realtime=False)
    cm = ControllerManager(hw, {"p": {"type": "t/Push"}, "jsc": {"type": "t/Push"}}.get, registry=reg)
    loop = ControlLoop(hw, cm, lim())
    assert cm.load_controller("p") and cm.switch_controller(["p"], [], 2)
    for _ in range(5):
        assert loop.step()
    cm.get("p").abort_request(loop.time, "input 'netft_data' stale (1.02 s > 1.00 s)")
    assert cm.load_controller("jsc") and cm.switch_controller(["jsc"], [], 2)
    assert loop.step() and cm.get("jsc").state == "running"
    hw.lose("no RSI datagram for 1.00 s (limit 1.00 s)")
    assert not loop.step()
    assert cm.get("jsc").state == "aborted" and cm.get("jsc").events == []      # aborted by it: its own error
    p = cm.get("p")
    assert p.state == "aborted" and p.abort_reason == "input 'netft_data' stale (1.02 s > 1.00 s)"  # kept
    assert p.events == ["hardware: lost: no RSI datagram for 1.00 s (limit 1.00 s)"]
    loop.request_hw_restart()
    assert not loop.step() and p.events == ["hardware: lost: no RSI datagram for 1.00 s (limit 1.00 s)"]  # once
    hw.come_back()
    assert loop.step()
    assert p.events[-1] == "hardware: reconnected" and cm.get("jsc").events == ["hardware: reconnected"]


def test_cycle_stats_percentiles_agree_with_numpy_to_the_bin_width():
    from etasl_ros_control.control.control_loop import CycleStats
    rng = np.random.default_rng(5)
    compute = rng.gamma(4.0, 40e-6, 20000)
    latency = compute + rng.gamma(2.0, 100e-6, 20000)
    latency[17] = 0.2                      # beyond the histogram: counted in its last bin, max exact
    st = CycleStats()
    for c, l in zip(compute, latency):
        st.add(c, l, l > 0.004)
    d = st.summary()
    assert d["cycles"] == 20000 and d["missed_cycles"] == int(np.count_nonzero(latency > 0.004))
    for key, a, q in (("compute_p50_ms", compute, 50), ("compute_p99_ms", compute, 99),
                      ("latency_p50_ms", latency, 50), ("latency_p99_ms", latency, 99)):
        assert abs(d[key] - np.percentile(a * 1e3, q)) <= 0.0011, key
    assert d["compute_max_ms"] == pytest.approx(compute.max() * 1e3)
    assert d["latency_max_ms"] == pytest.approx(200.0)


def test_reset_stats_swaps_in_cleared_preallocated_statistics():
    """reset_stats allocates nothing: the spare histograms are cleared in place and swapped in."""
    hw = IntegratorHW(J, initial_position=np.zeros(6), realtime=False)
    cm = ControllerManager(hw, {}.get)
    loop = ControlLoop(hw, cm, lim())
    for _ in range(20):
        loop.step()
    old = loop.stats
    spare_hist = loop._spare_stats.hist_compute
    assert old.n == 20 and old.hist_compute.sum() == 20
    loop.reset_stats()
    assert loop.stats.hist_compute is spare_hist and loop.stats.n == 0 and loop.stats.max_compute == 0.0
    loop.step()
    assert loop.stats.n == 1 and loop.stats.hist_compute.sum() == 1
    loop.reset_stats()                       # the dropped set comes back cleared
    assert loop.stats is old and old.n == 0 and old.hist_compute.sum() == 0 and old.hist_latency.sum() == 0


def test_gc_pauses_counts_collections_of_any_thread_and_resets():
    import gc
    import threading
    from etasl_ros_control.control.realtime import GcPauses
    pauses = GcPauses().install()
    try:
        t = threading.Thread(target=gc.collect, name="collector")
        t.start()
        t.join()
        d = pauses.summary()
        assert d["collections"][2] >= 1 and d["max_ms"] > 0.0 and d["max_generation"] in (0, 1, 2)
        assert d["max_thread"] in ("collector", threading.current_thread().name)
        pauses.reset()
        assert pauses.summary() == {"collections": [0, 0, 0], "max_ms": 0.0, "max_generation": -1,
                                    "max_thread": "", "over_1ms": 0}
    finally:
        gc.callbacks.remove(pauses._callback)


def test_locked_memory_does_not_fault_in_a_new_threads_stack():
    """After lock_memory() a new thread's 8 MB stack is not populated (pthread_create runs under the
    GIL: populating it held the control loop for milliseconds)."""
    import os
    import subprocess
    import sys
    if os.geteuid() != 0:
        pytest.skip("mlockall needs root or CAP_IPC_LOCK")
    code = """
import threading, time
from etasl_ros_control.control.realtime import lock_memory
assert lock_memory() == ""
def kb(key):
    return int(open("/proc/self/status").read().split(key + ":")[1].split()[0])
locked = kb("VmLck")
before = kb("VmRSS")
ev = threading.Event()
t = threading.Thread(target=ev.wait); t.start()
after = kb("VmRSS")
ev.set(); t.join()
print(locked, before, after)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    locked, before, after = map(int, r.stdout.split())
    assert locked > 1000                 # what was mapped is locked
    assert after - before < 2048, (before, after)    # resident: not the whole new stack (8192 kB)


def test_outbox_runs_posts_in_order_and_calls_after_the_loops_wake():
    import threading
    import time
    box = Outbox()
    order = []
    box.start()
    try:
        for i in range(5):
            box.post(order.append, i)
        assert order == []                       # nothing runs before the loop wakes the worker
        box.wake()
        t0 = time.monotonic()
        while len(order) < 5 and time.monotonic() - t0 < 5:
            time.sleep(0.01)
        assert order == [0, 1, 2, 3, 4]
        result = []
        th = threading.Thread(target=lambda: result.append(box.call(lambda: threading.current_thread().name)))
        th.start()
        time.sleep(0.1)
        assert not result                        # waits for the loop's next wake
        box.wake()
        th.join(2.0)
        assert result == ["outbox"]              # ran in the worker thread
        assert box.call(lambda: 7, timeout=0.05) == 7     # no wake: runs in the caller after the timeout
        assert box.stats()["late_calls"] == 1
    finally:
        box.stop()
