"""Robotiq 2F gripper client over Modbus (ROS-free).

Two transports, one register layout (interfaces.md, "Robotiq 2F gripper"):

* ``tcp``: Modbus TCP (Universal Controller / gateway, port 502): the
  command is written with FC16 from register 0, the status is read with
  FC04 (read input registers) from register 0.
* ``rtu``: Modbus RTU over RS-485/USB, what a bare 2F-85 speaks: 115200 8N1,
  unit 9, the command is written with FC16 from 0x03E8, the status is read
  with FC03 (read holding registers) from 0x07D0.

Each 16-bit register holds two bytes big-endian (``reg = b0 << 8 | b1``).
Command bytes: ``[rACT | rGTO<<3 | rATR<<4, 0, 0, rPR, rSP, rFR]``. Status
bytes: ``[gACT | gGTO<<3 | gSTA<<4 | gOBJ<<6, 0, gFLT, gPR, gPO, gCU]``.

Connection loss is not an exception: :meth:`RobotiqClient.poll` keeps the
last good status, sets ``gFLT`` to :data:`COMM_FAULT` and retries the
connection every ``reconnect_period_s`` (monotonic wall time).
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, replace
from typing import Callable, Optional, Sequence

from etasl_ros_control.exceptions import HardwareInterfaceError

__all__ = [
    "COMM_FAULT", "GripperCommand", "GripperStatus", "ModbusLayout", "RobotiqClient",
    "TCP_LAYOUT", "RTU_LAYOUT", "pack_command", "unpack_command", "pack_status",
    "unpack_status",
]

_LOG = logging.getLogger(__name__)

#: Host-side fault code reported in ``gFLT`` while the gripper cannot be
#: reached. It is the gripper's own code 0x09 ("no communication during at
#: least 1 second"), so code that treats any non-zero gFLT as a fault, or
#: 0x09 as "communication lost", does the right thing. ``RobotiqClient.connected``
#: tells a host-side loss from a fault the gripper reported itself.
COMM_FAULT = 0x09

NUM_REGISTERS = 3


@dataclass(frozen=True)
class GripperCommand:
    """Robot output (``Robotiq2FGripper_robot_output``), all fields 0..255.

    Attributes:
        rACT: 1 activates, 0 resets the gripper.
        rGTO: 1 moves to rPR, 0 stops.
        rATR: 1 starts automatic release.
        rPR: position request [0 open .. 255 closed].
        rSP: speed [0 slowest .. 255 fastest].
        rFR: force [0 .. 255].
    """

    rACT: int = 0
    rGTO: int = 0
    rATR: int = 0
    rPR: int = 0
    rSP: int = 0
    rFR: int = 0


@dataclass(frozen=True)
class GripperStatus:
    """Robot input (``Robotiq2FGripper_robot_input``), all fields 0..255.

    Attributes:
        gACT: activation echo.
        gGTO: go-to echo.
        gSTA: 0 reset, 1 activating, 3 activation complete.
        gOBJ: 0 moving, 1 contact while opening, 2 contact while closing,
            3 at requested position.
        gFLT: fault code (0 none; :data:`COMM_FAULT` when unreachable).
        gPR: position request echo [0..255].
        gPO: finger position [0 open .. 255 closed].
        gCU: finger current [approx. 10 mA per count].
    """

    gACT: int = 0
    gGTO: int = 0
    gSTA: int = 0
    gOBJ: int = 0
    gFLT: int = 0
    gPR: int = 0
    gPO: int = 0
    gCU: int = 0


COMMAND_FIELDS = ("rACT", "rGTO", "rATR", "rPR", "rSP", "rFR")
STATUS_FIELDS = ("gACT", "gGTO", "gSTA", "gOBJ", "gFLT", "gPR", "gPO", "gCU")


def _u8(name: str, value: int) -> int:
    v = int(value)
    if not 0 <= v <= 255:
        raise HardwareInterfaceError(f"{name}={value} out of range 0..255")
    return v


def _bytes_to_registers(b: Sequence[int]) -> list[int]:
    return [(b[i] << 8) | b[i + 1] for i in range(0, len(b), 2)]


def _registers_to_bytes(regs: Sequence[int]) -> list[int]:
    if len(regs) < NUM_REGISTERS:
        raise HardwareInterfaceError(f"expected {NUM_REGISTERS} registers, got {len(regs)}")
    out: list[int] = []
    for r in regs[:NUM_REGISTERS]:
        out += [(int(r) >> 8) & 0xFF, int(r) & 0xFF]
    return out


def pack_command(cmd: GripperCommand) -> list[int]:
    """Command -> 3 Modbus registers.

    Raises:
        HardwareInterfaceError: a field is outside 0..255.
    """
    for name in COMMAND_FIELDS:
        _u8(name, getattr(cmd, name))
    b0 = (cmd.rACT & 1) | (cmd.rGTO & 1) << 3 | (cmd.rATR & 1) << 4
    return _bytes_to_registers([b0, 0, 0, cmd.rPR, cmd.rSP, cmd.rFR])


def unpack_command(regs: Sequence[int]) -> GripperCommand:
    """3 Modbus registers -> command (the gripper's side)."""
    b = _registers_to_bytes(regs)
    return GripperCommand(rACT=b[0] & 1, rGTO=(b[0] >> 3) & 1, rATR=(b[0] >> 4) & 1,
                          rPR=b[3], rSP=b[4], rFR=b[5])


def pack_status(st: GripperStatus) -> list[int]:
    """Status -> 3 Modbus registers (the gripper's side)."""
    b0 = (st.gACT & 1) | (st.gGTO & 1) << 3 | (st.gSTA & 3) << 4 | (st.gOBJ & 3) << 6
    return _bytes_to_registers([b0, 0, st.gFLT & 0xFF, st.gPR & 0xFF, st.gPO & 0xFF,
                                st.gCU & 0xFF])


def unpack_status(regs: Sequence[int]) -> GripperStatus:
    """3 Modbus registers -> status."""
    b = _registers_to_bytes(regs)
    return GripperStatus(gACT=b[0] & 1, gGTO=(b[0] >> 3) & 1, gSTA=(b[0] >> 4) & 3,
                         gOBJ=(b[0] >> 6) & 3, gFLT=b[2], gPR=b[3], gPO=b[4], gCU=b[5])


@dataclass(frozen=True)
class ModbusLayout:
    """Where a transport writes the command and reads the status.

    Attributes:
        command_address: first register written with FC16.
        status_address: first register read.
        status_function: 3 (read holding registers) or 4 (read input registers).
    """

    command_address: int
    status_address: int
    status_function: int


TCP_LAYOUT = ModbusLayout(command_address=0, status_address=0, status_function=4)
RTU_LAYOUT = ModbusLayout(command_address=0x03E8, status_address=0x07D0, status_function=3)

TRANSPORTS = ("tcp", "rtu")


class RobotiqClient:
    """Synchronous Robotiq 2F client; one thread must own it.

    Args:
        transport: ``"tcp"`` or ``"rtu"``.
        address: TCP host (tcp).
        port: TCP port (tcp).
        device: serial device path (rtu).
        baudrate: serial speed [bit/s] (rtu).
        unit: Modbus unit/slave id (9 on a bare 2F-85).
        timeout_s: connect and response timeout [s].
        reconnect_period_s: minimum time between connection attempts [s].
        clock: monotonic clock [s], injectable for tests.

    Raises:
        HardwareInterfaceError: unknown transport or missing device.
    """

    def __init__(self, transport: str = "tcp", address: str = "127.0.0.1", port: int = 502,
                 device: str = "/dev/ttyUSB0", baudrate: int = 115200, unit: int = 9,
                 timeout_s: float = 0.2, reconnect_period_s: float = 0.5,
                 clock: Callable[[], float] = time.monotonic):
        if transport not in TRANSPORTS:
            raise HardwareInterfaceError(
                f"unknown transport '{transport}'; valid: {', '.join(TRANSPORTS)}")
        if transport == "rtu" and not device:
            raise HardwareInterfaceError("transport 'rtu' needs a serial device path")
        self.transport = transport
        self.layout = TCP_LAYOUT if transport == "tcp" else RTU_LAYOUT
        self.unit = int(unit)
        self.reconnect_period_s = float(reconnect_period_s)
        self._clock = clock
        self._client = self._make_client(transport, address, int(port), device,
                                         int(baudrate), float(timeout_s))
        self._connected = False
        self._last_attempt = -float("inf")
        self._status = GripperStatus(gFLT=COMM_FAULT)
        self._pending: Optional[GripperCommand] = None
        self._pending_lock = threading.Lock()
        self.comm_errors = 0
        self.connects = 0
        self.last_error = "not connected"

    @staticmethod
    def _make_client(transport: str, address: str, port: int, device: str, baudrate: int,
                     timeout_s: float):
        from pymodbus.client import ModbusSerialClient, ModbusTcpClient
        if transport == "tcp":
            return ModbusTcpClient(address, port=port, timeout=timeout_s, retries=0)
        return ModbusSerialClient(device, baudrate=baudrate, bytesize=8, parity="N",
                                  stopbits=1, timeout=timeout_s, retries=0)

    @property
    def connected(self) -> bool:
        """True after the last transaction succeeded."""
        return self._connected

    @property
    def status(self) -> GripperStatus:
        """Last status (last good one with gFLT = COMM_FAULT while unreachable)."""
        return self._status

    def connect(self) -> bool:
        """Try to (re)connect now; never raises. Returns True when connected."""
        self._last_attempt = self._clock()
        try:
            self._client.close()
            ok = bool(self._client.connect())
        except Exception as exc:  # noqa: BLE001 - pymodbus/pyserial raise many types
            self._fail(f"connect failed: {exc}")
            return False
        if not ok:
            self._fail("connect failed")
            return False
        # A serial port "connects" even without a gripper: confirm with a read.
        return self._read_status()

    def command(self, cmd: GripperCommand) -> None:
        """Queue a command; the next :meth:`poll` writes it (and retries until it is written).

        Thread-safe: may be called from a subscriber thread while another
        thread polls. A newer command replaces one not yet written.

        Raises:
            HardwareInterfaceError: a field is outside 0..255.
        """
        pack_command(cmd)
        with self._pending_lock:
            self._pending = cmd

    def poll(self) -> GripperStatus:
        """One cycle: reconnect if due, write a queued command, read the status.

        Never raises; on failure the last good status is kept with
        ``gFLT = COMM_FAULT``.
        """
        if not self._connected:
            if self._clock() - self._last_attempt < self.reconnect_period_s:
                return self._status
            if not self.connect():
                return self._status
        cmd = self._pending
        if cmd is not None:
            if not self._write(cmd):
                return self._status
            with self._pending_lock:
                if self._pending is cmd:
                    self._pending = None
        self._read_status()
        return self._status

    def close(self) -> None:
        """Close the connection (a later :meth:`poll` reconnects)."""
        try:
            self._client.close()
        except Exception:  # noqa: BLE001
            pass
        self._connected = False

    def _write(self, cmd: GripperCommand) -> bool:
        try:
            rr = self._client.write_registers(self.layout.command_address, pack_command(cmd),
                                              device_id=self.unit)
        except Exception as exc:  # noqa: BLE001
            return self._fail(f"write failed: {exc}")
        if rr.isError():
            return self._fail(f"write rejected: {rr}")
        return True

    def _read_status(self) -> bool:
        try:
            if self.layout.status_function == 4:
                rr = self._client.read_input_registers(self.layout.status_address,
                                                       count=NUM_REGISTERS, device_id=self.unit)
            else:
                rr = self._client.read_holding_registers(self.layout.status_address,
                                                         count=NUM_REGISTERS, device_id=self.unit)
        except Exception as exc:  # noqa: BLE001
            return self._fail(f"read failed: {exc}")
        if rr.isError() or len(getattr(rr, "registers", [])) < NUM_REGISTERS:
            return self._fail(f"read rejected: {rr}")
        self._status = unpack_status(rr.registers)
        if not self._connected:
            self.connects += 1
            self._connected = True
            self.last_error = ""
        return True

    def _fail(self, reason: str) -> bool:
        if self._connected:
            _LOG.warning("robotiq: %s", reason)
        self.comm_errors += 1
        self.last_error = reason
        self._connected = False
        self._last_attempt = self._clock()
        self._status = replace(self._status, gFLT=COMM_FAULT)
        try:
            self._client.close()
        except Exception:  # noqa: BLE001
            pass
        return False
