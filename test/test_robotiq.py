"""Robotiq 2F client and simulator: packing, TCP and RTU (through a pty pair), faults."""
from __future__ import annotations

import os
import select
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from etasl_ros_control.devices.robotiq import (
    COMM_FAULT, GripperCommand, GripperStatus, RobotiqClient, pack_command, pack_status,
    unpack_command, unpack_status)
from etasl_ros_control.devices.robotiq_sim import GripperModel, PtyNullModem, RobotiqSimulator
from etasl_ros_control.exceptions import HardwareInterfaceError

u8 = st.integers(0, 255)
bit = st.integers(0, 1)

OPEN = GripperCommand(rACT=1, rGTO=1, rPR=0, rSP=255, rFR=100)
CLOSE = GripperCommand(rACT=1, rGTO=1, rPR=255, rSP=255, rFR=100)


def poll_until(client: RobotiqClient, pred, timeout_s: float = 10.0) -> GripperStatus:
    """Poll every 10 ms until pred(status) holds; fail after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        s = client.poll()
        if pred(s):
            return s
        assert time.monotonic() < deadline, f"condition not reached, last status {s}, " \
                                            f"error '{client.last_error}'"
        time.sleep(0.01)


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def fast_model(**kw) -> GripperModel:
    return GripperModel(activation_time_s=0.05, travel_time_slow_s=0.4, travel_time_fast_s=0.1,
                        **kw)


# -- packing ----------------------------------------------------------------
def test_pack_command_matches_manual_example():
    # Robotiq manual: open at full speed/force is "09 00 | 00 00 | FF FF".
    assert pack_command(GripperCommand(rACT=1, rGTO=1, rPR=0, rSP=255, rFR=255)) \
        == [0x0900, 0x0000, 0xFFFF]
    assert pack_command(GripperCommand(rACT=1, rGTO=1, rATR=1, rPR=0x12, rSP=0x34, rFR=0x56)) \
        == [0x1900, 0x0012, 0x3456]


def test_unpack_status_matches_manual_examples():
    grip = unpack_status([0xB900, 0x00FF, 0xBD00])  # grasp completed on an object
    assert grip == GripperStatus(gACT=1, gGTO=1, gSTA=3, gOBJ=2, gFLT=0, gPR=255, gPO=0xBD, gCU=0)
    opened = unpack_status([0xF900, 0x0000, 0x0D00])  # opening completed
    assert (opened.gOBJ, opened.gPO, opened.gSTA) == (3, 13, 3)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(bit, bit, bit, u8, u8, u8)
def test_command_round_trip(act, gto, atr, pr, sp, fr):
    cmd = GripperCommand(act, gto, atr, pr, sp, fr)
    regs = pack_command(cmd)
    assert all(0 <= r <= 0xFFFF for r in regs) and len(regs) == 3
    assert unpack_command(regs) == cmd


@settings(max_examples=200, deadline=None, derandomize=True)
@given(bit, bit, st.integers(0, 3), st.integers(0, 3), u8, u8, u8, u8)
def test_status_round_trip(act, gto, sta, obj, flt, pr, po, cu):
    s = GripperStatus(act, gto, sta, obj, flt, pr, po, cu)
    assert unpack_status(pack_status(s)) == s


def test_out_of_range_command_rejected():
    with pytest.raises(HardwareInterfaceError, match="rPR=256"):
        pack_command(GripperCommand(rPR=256))
    client = RobotiqClient("tcp", port=1)
    with pytest.raises(HardwareInterfaceError):
        client.command(GripperCommand(rSP=-1))


def test_unknown_transport_names_choices():
    with pytest.raises(HardwareInterfaceError, match="tcp, rtu"):
        RobotiqClient("udp")


# -- model (injected clock) -------------------------------------------------
def test_activation_sequence_and_faults():
    clk = FakeClock()
    m = GripperModel(activation_time_s=0.5, clock=clk)
    assert m.status().gSTA == 0
    m.apply(GripperCommand(rGTO=1))
    assert m.status().gFLT == 0x07  # go-to without activation
    m.apply(GripperCommand(rACT=1))
    s = m.status()
    assert (s.gACT, s.gSTA, s.gFLT) == (1, 1, 0)
    m.apply(CLOSE)
    assert m.status().gFLT == 0x05  # action before activation completed
    clk.t += 0.6
    s = m.status()
    assert s.gSTA == 3 and s.gFLT == 0
    m.apply(GripperCommand(rACT=0))
    assert (m.status().gSTA, m.status().gACT) == (0, 0)


def test_travel_time_depends_on_speed():
    clk = FakeClock()
    m = GripperModel(activation_time_s=0.0, travel_time_slow_s=4.0, travel_time_fast_s=1.0,
                     clock=clk)
    m.apply(GripperCommand(rACT=1))
    clk.t += 0.01
    m.status()
    m.apply(GripperCommand(rACT=1, rGTO=1, rPR=255, rSP=255))
    clk.t += 0.5
    assert m.status().gPO == pytest.approx(127, abs=1)
    assert m.status().gOBJ == 0
    clk.t += 0.6
    s = m.status()
    assert (s.gPO, s.gOBJ) == (255, 3)
    m.apply(GripperCommand(rACT=1, rGTO=1, rPR=0, rSP=0))  # slow: 4 s full stroke
    clk.t += 1.0
    assert m.status().gPO == pytest.approx(255 - 64, abs=1)


def test_object_stops_fingers_while_closing():
    clk = FakeClock()
    width = {"at": 140.0}
    m = GripperModel(activation_time_s=0.0, travel_time_fast_s=0.5, clock=clk,
                     object_at=lambda: width["at"])
    m.apply(GripperCommand(rACT=1))
    clk.t += 0.01
    m.apply(CLOSE)
    clk.t += 1.0
    s = m.status()
    assert (s.gPO, s.gOBJ) == (140, 2) and s.gCU > 0
    m.apply(OPEN)
    clk.t += 1.0
    assert (m.status().gPO, m.status().gOBJ) == (0, 3)
    width["at"] = None
    m.apply(CLOSE)
    clk.t += 1.0
    assert (m.status().gPO, m.status().gOBJ) == (255, 3)


# -- Modbus TCP ---------------------------------------------------------------
def test_tcp_activate_grip_release():
    peg = {"at": 150.0}
    with RobotiqSimulator(fast_model(object_at=lambda: peg["at"])) as sim:
        port = sim.start_tcp(0)
        client = RobotiqClient("tcp", address="127.0.0.1", port=port, timeout_s=1.0)
        try:
            s = poll_until(client, lambda s: client.connected)
            assert s.gSTA == 0 and s.gFLT == 0
            client.command(GripperCommand(rACT=1))
            s = poll_until(client, lambda s: s.gSTA == 3)
            assert s.gACT == 1
            client.command(CLOSE)
            s = poll_until(client, lambda s: s.gOBJ == 2)
            assert (s.gPO, s.gPR, s.gGTO) == (150, 255, 1)
            client.command(OPEN)
            s = poll_until(client, lambda s: s.gOBJ == 3)
            assert (s.gPO, s.gPR) == (0, 0)
        finally:
            client.close()


def test_tcp_server_down_reports_fault_and_reconnects():
    model = fast_model()
    sim = RobotiqSimulator(model)
    port = sim.start_tcp(0)
    client = RobotiqClient("tcp", port=port, timeout_s=0.5, reconnect_period_s=0.05)
    try:
        client.command(GripperCommand(rACT=1))
        good = poll_until(client, lambda s: s.gSTA == 3)
        sim.stop()
        s = poll_until(client, lambda s: not client.connected)
        assert s.gFLT == COMM_FAULT
        assert (s.gACT, s.gSTA, s.gPO) == (good.gACT, good.gSTA, good.gPO)  # last good kept
        client.command(CLOSE)  # queued while the gripper is unreachable
        for _ in range(3):     # polling while down never raises
            assert client.poll().gFLT == COMM_FAULT
        errors = client.comm_errors
        assert errors >= 1
        sim = RobotiqSimulator(model)
        sim.start_tcp(port)
        s = poll_until(client, lambda s: client.connected and s.gOBJ == 3)
        assert (s.gFLT, s.gPO, s.gPR) == (0, 255, 255)  # the queued command was written
        assert client.connects == 2
    finally:
        client.close()
        sim.stop()


def test_tcp_client_starts_before_server():
    port_holder = RobotiqSimulator(fast_model())
    port = port_holder.start_tcp(0)
    port_holder.stop()  # a port known to be free now, with nothing listening
    client = RobotiqClient("tcp", port=port, timeout_s=0.3, reconnect_period_s=0.05)
    try:
        assert client.poll().gFLT == COMM_FAULT and not client.connected
        with RobotiqSimulator(fast_model()) as sim:
            sim.start_tcp(port)
            s = poll_until(client, lambda s: client.connected)
            assert s.gFLT == 0
    finally:
        client.close()


# -- Modbus RTU through a pseudo-terminal pair ---------------------------------
def test_rtu_through_pty_pair():
    peg = {"at": 100.0}
    with PtyNullModem() as modem, RobotiqSimulator(fast_model(object_at=lambda: peg["at"]),
                                                   unit=9) as sim:
        server_end, client_end = modem.ends
        sim.start_rtu(server_end, baudrate=115200)
        client = RobotiqClient("rtu", device=client_end, baudrate=115200, unit=9, timeout_s=1.0)
        try:
            poll_until(client, lambda s: client.connected)
            client.command(GripperCommand(rACT=1))
            poll_until(client, lambda s: s.gSTA == 3)
            client.command(CLOSE)
            s = poll_until(client, lambda s: s.gOBJ == 2)
            assert s.gPO == 100
            client.command(OPEN)
            poll_until(client, lambda s: s.gOBJ == 3 and s.gPO == 0)
        finally:
            client.close()


def _crc16(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def _transact(fd: int, frame: bytes, n: int, timeout_s: float = 5.0) -> bytes:
    os.write(fd, frame)
    out = b""
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        r, _, _ = select.select([fd], [], [], 0.1)
        if r:
            out += os.read(fd, 64)
    return out


def test_rtu_wire_frames_from_manual():
    """Raw frames of the Robotiq manual, FC03 and FC04 status reads at 0x07D0."""
    with PtyNullModem() as modem, RobotiqSimulator(fast_model(), unit=9) as sim:
        sim.start_rtu(modem.ends[0])
        fd = os.open(modem.ends[1], os.O_RDWR | os.O_NOCTTY)
        try:
            # activate: 09 10 03E8 0003 06 0100 0000 0000 CRC
            body = bytes.fromhex("091003E8000306010000000000")
            frame = body + _crc16(body).to_bytes(2, "little")
            assert _transact(fd, frame, 8) == bytes.fromhex("091003E800030130")
            req = bytes.fromhex("090307D00003040E")  # manual's status request
            resp = _transact(fd, req, 11)
            assert resp[:3] == bytes.fromhex("090306")
            assert _crc16(resp[:-2]).to_bytes(2, "little") == resp[-2:]
            assert unpack_status([int.from_bytes(resp[3 + 2 * i:5 + 2 * i], "big")
                                  for i in range(3)]).gACT == 1
            body = bytes.fromhex("090407D00003")
            resp = _transact(fd, body + _crc16(body).to_bytes(2, "little"), 11)
            assert resp[:3] == bytes.fromhex("090406")
        finally:
            os.close(fd)


def test_rtu_mute_gripper_faults_then_recovers():
    with PtyNullModem() as modem, RobotiqSimulator(fast_model(), unit=9) as sim:
        sim.start_rtu(modem.ends[0])
        client = RobotiqClient("rtu", device=modem.ends[1], unit=9, timeout_s=0.2,
                               reconnect_period_s=0.05)
        try:
            client.command(GripperCommand(rACT=1))
            poll_until(client, lambda s: s.gSTA == 3)
            sim.mute = True
            s = poll_until(client, lambda s: s.gFLT == COMM_FAULT)
            assert s.gSTA == 3 and not client.connected
            assert "failed" in client.last_error
            sim.mute = False
            s = poll_until(client, lambda s: client.connected and s.gFLT == 0)
            assert s.gSTA == 3
        finally:
            client.close()


def test_simulator_executable_rtu_link(tmp_path):
    """The simulator process creates its null-modem, links the client end and serves it."""
    import subprocess
    import sys
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    script = repo / "scripts" / "robotiq_2f_simulator"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [env.get("PYTHONPATH"), str(repo / "src")]))
    link = tmp_path / "ttyRobotiq"
    p = subprocess.Popen([sys.executable, str(script), "--no-ros", "--transport", "rtu",
                          "--unit", "9", "--activation-time", "0.05", "--link", str(link)],
                         stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                         start_new_session=True, env=env)
    try:
        assert p.stdout.readline().split() == ["READY", "rtu", str(link)]
        client = RobotiqClient("rtu", device=str(link), unit=9, timeout_s=1.0)
        try:
            client.command(GripperCommand(rACT=1))
            assert poll_until(client, lambda s: s.gSTA == 3).gACT == 1
        finally:
            client.close()
    finally:
        p.send_signal(2)
        p.wait(10)
        p.stdout.close()
    assert not link.exists()  # removed on shutdown
