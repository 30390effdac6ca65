"""The Net F/T driver loop without ROS, against the RDT simulator over real UDP on 127.0.0.1."""
from __future__ import annotations

import time

import numpy as np
import pytest

from etasl_ros_control.devices.netft import NetFTClient, RdtHealth
from etasl_ros_control.devices.netft_driver import NetFTDriver
from etasl_ros_control.devices.netft_sim import NetFTSimulator
from etasl_ros_control.exceptions import ConfigError

WRENCH = (1.5, -2.0, 25.0, 0.1, -0.2, 0.05)


@pytest.fixture
def sim():
    s = NetFTSimulator(port=0, rate_hz=200.0, source=WRENCH).start()
    yield s
    s.stop()


def driver_for(sim, **kw):
    client = NetFTClient("127.0.0.1", sim.port, max_age_s=0.1)
    return NetFTDriver(client, RdtHealth(25, kw.pop("recover_after", 5)), **kw)


def run(driver, seconds=None, until=None, timeout_s=5.0):
    """Loop passes as the node does; returns (events, wrenches passed on)."""
    events, passed = [], []
    t_end = time.monotonic() + (seconds if seconds is not None else timeout_s)
    while time.monotonic() < t_end:
        if driver.restart_if_requested(time.monotonic()):
            events.append("restart")
        step = driver.process(driver.receive(), time.monotonic())
        if step.event:
            events.append(step.event)
        if step.force_N is not None:
            passed.append(np.concatenate([step.force_N, step.torque_Nm]))
        if until is not None and until(events):
            return events, passed
    assert until is None, (events, driver.status)
    return events, passed


def test_first_record_ok_and_wrench_in_newton(sim):
    d = driver_for(sim)
    assert d.status == "waiting for data"
    d.start(time.monotonic())
    events, passed = run(d, until=lambda e: "ok" in e)
    assert events == ["ok"] and d.status == "ok"
    _, passed = run(d, seconds=0.1)
    assert passed and np.allclose(passed[-1], WRENCH, atol=1e-6)
    d.client.close()


def test_rate_limit_passes_at_most_rate_hz(sim):
    d = driver_for(sim, rate_hz=20.0)
    d.start(time.monotonic())
    run(d, until=lambda e: "ok" in e)
    packets = d.client.packets
    _, passed = run(d, seconds=1.0)
    assert d.client.packets - packets > 100                  # the sensor streams at 200 Hz
    assert 15 <= len(passed) <= 21
    d.client.close()


def test_start_request_repeated_until_the_sensor_answers(sim):
    sim.silent = True                                        # a sensor that is not up yet
    d = driver_for(sim, restart_period_s=0.1)
    d.start(time.monotonic())
    run(d, seconds=0.35)
    assert d.status == "waiting for data" and d.client.packets == 0
    sim.silent = False
    events, _ = run(d, until=lambda e: "ok" in e)
    assert d.status == "ok"
    d.client.close()


def test_stopped_stream_is_an_error_then_recovers_by_the_repeated_start(sim):
    d = driver_for(sim, restart_period_s=0.2, recover_after=5)
    d.start(time.monotonic())
    run(d, until=lambda e: "ok" in e)
    d.client.stop_streaming()                                # the sensor stops sending
    events, _ = run(d, until=lambda e: "recovered" in e)
    assert events[0] == "error" and d.status == "ok" and d.stats()["recoveries"] == 1
    assert d.stats()["errors"] == 1
    d.client.close()


def test_bias_only_when_ok_and_explicit_restart(sim):
    d = driver_for(sim)
    assert d.bias() == (False, "not biased: waiting for data")
    d.start(time.monotonic())
    run(d, until=lambda e: "ok" in e)
    assert d.bias() == (True, "bias request sent")
    _, passed = run(d, seconds=0.2)
    assert np.allclose(passed[-1], 0.0, atol=1e-6)           # the sensor biased its output
    d.request_restart()
    events, _ = run(d, until=lambda e: "ok" in e)
    assert events == ["restart", "ok"]
    stats = d.stats()
    assert stats["status"] == "ok" and stats["packets"] > 0 and stats["last_status"] == "0x00000000"
    d.client.close()


def test_bad_settings_are_config_errors(sim):
    with pytest.raises(ConfigError, match="rate"):
        driver_for(sim, rate_hz=-1.0)
    with pytest.raises(ConfigError, match="restart period"):
        driver_for(sim, restart_period_s=0.0)
