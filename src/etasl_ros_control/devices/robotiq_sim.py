"""Robotiq 2F gripper simulator: a real pymodbus server (ROS-free).

:class:`GripperModel` is the gripper: activation sequence, finger travel at
a speed set by rSP, object detection from an ``object_at`` callable, fault
codes 0x05 / 0x07. :class:`RobotiqSimulator` serves it over Modbus TCP (on
127.0.0.1 only) or Modbus RTU on a serial device, answering both register
sets of interfaces.md:

* command, FC16: registers 0..2 (TCP) and 0x03E8..0x03EA (RTU);
* status, FC03 or FC04: registers 0..2 and 0x07D0..0x07D2 (FC03 at 0..2
  reads back the command, as holding registers do).

:class:`PtyNullModem` joins two pseudo-terminals so a serial server and a
serial client can talk on one machine (a virtual null-modem cable).
"""
from __future__ import annotations

import asyncio
import math
import os
import select
import threading
import time
import tty
from typing import Callable, Mapping, Optional

import numpy as np

from etasl_ros_control.devices.robotiq import (
    NUM_REGISTERS, GripperCommand, GripperStatus, pack_status, unpack_command)
from etasl_ros_control.exceptions import HardwareInterfaceError

__all__ = ["GripperModel", "RobotiqSimulator", "PtyNullModem", "ACTIVATION_TIME_S", "TRAVEL_TIME_SLOW_S",
           "TRAVEL_TIME_FAST_S", "STROKE_MM", "contact_counts", "nominal_stroke_time_s"]

#: the model's nominal timing [s] (the simulator node's defaults; the run report's lower bound):
#: activation, and full stroke (0..255 counts) at rSP 0 and at rSP 255 (2F-85 at full speed)
ACTIVATION_TIME_S = 0.5
TRAVEL_TIME_SLOW_S = 4.25
TRAVEL_TIME_FAST_S = 0.57
#: finger opening at position 0 counts [mm] (2F-85)
STROKE_MM = 85.0


def contact_counts(diameter_m: float, stroke_mm: float = STROKE_MM) -> float:
    """Finger position [counts 0..255] at which an object of width ``diameter_m`` [m] is touched."""
    return float(min(max((stroke_mm - diameter_m * 1e3) / stroke_mm * 255.0, 0.0), 255.0))


def object_between_fingers(pegs: Mapping[str, Mapping], T_base_tip: np.ndarray, lateral_tolerance_m: float,
                           axial_tolerance_m: float, stroke_mm: float = STROKE_MM) -> float:
    """Finger position [counts] at which a peg between the open fingers is touched; NaN when none is.

    ``pegs``: the scene state's pegs (``position_m`` in the base frame [m], ``state``, ``diameter_m``);
    ``T_base_tip``: the gripper's ``peg_tip`` frame (z along the fingers). A peg counts when it is in
    the rack or held, within ``lateral_tolerance_m`` of the tip's z axis and ``axial_tolerance_m``
    along it (the layout's grasp tolerances): the gripper sees only what is between its fingers.
    """
    z = T_base_tip[:3, 2]
    for p in pegs.values():
        if p.get("state") not in ("in_rack", "grasped") or p.get("position_m") is None:
            continue
        d = np.asarray(p["position_m"], float) - T_base_tip[:3, 3]
        ax = float(np.dot(d, z))
        if np.linalg.norm(d - ax * z) <= lateral_tolerance_m and abs(ax) <= axial_tolerance_m:
            return contact_counts(float(p.get("diameter_m") or 0.02), stroke_mm)
    return math.nan


def nominal_stroke_time_s(from_counts: float, to_counts: float, rSP: int = 255,
                          travel_time_slow_s: float = TRAVEL_TIME_SLOW_S,
                          travel_time_fast_s: float = TRAVEL_TIME_FAST_S) -> float:
    """Finger travel time [s] from ``from_counts`` to ``to_counts`` (0 open .. 255 closed) at speed rSP.

    The model's own rule (:meth:`GripperModel.speed_counts_per_s`): full-stroke time
    interpolated linearly in rSP between the slow and the fast one, constant speed.
    """
    t_full = travel_time_slow_s + (travel_time_fast_s - travel_time_slow_s) * (min(max(rSP, 0), 255) / 255.0)
    return abs(float(to_counts) - float(from_counts)) / 255.0 * max(t_full, 1e-3)

FAULT_ACTION_DELAYED = 0x05   # motion asked before activation completed
FAULT_NOT_ACTIVATED = 0x07    # motion asked with rACT = 0

TCP_COMMAND, RTU_COMMAND = 0, 0x03E8
TCP_STATUS, RTU_STATUS = 0, 0x07D0


class GripperModel:
    """Time-driven model of a 2F gripper (positions in counts 0 open .. 255 closed).

    Args:
        activation_time_s: time gSTA stays 1 after rACT 0 -> 1 [s].
        travel_time_slow_s: full-stroke time at rSP = 0 [s].
        travel_time_fast_s: full-stroke time at rSP = 255 [s].
        object_at: callable returning the finger position [counts] at which
            an object between the fingers is touched, or None when there is
            none (e.g. from the scene: peg width -> position).
        clock: monotonic clock [s].
    """

    def __init__(self, activation_time_s: float = ACTIVATION_TIME_S, travel_time_slow_s: float = TRAVEL_TIME_SLOW_S,
                 travel_time_fast_s: float = TRAVEL_TIME_FAST_S,
                 object_at: Optional[Callable[[], Optional[float]]] = None,
                 clock: Callable[[], float] = time.monotonic):
        self.activation_time_s = float(activation_time_s)
        self.travel_time_slow_s = float(travel_time_slow_s)
        self.travel_time_fast_s = float(travel_time_fast_s)
        self.object_at = object_at
        self._clock = clock
        self._lock = threading.Lock()
        self._cmd = GripperCommand()
        self._pos = 0.0
        self._sta = 0
        self._obj = 0
        self._flt = 0
        self._act_done_at = math.inf
        self._t = clock()

    def speed_counts_per_s(self, rSP: int) -> float:
        """Finger speed [counts/s] for a speed request rSP (0..255)."""
        t_full = self.travel_time_slow_s + (self.travel_time_fast_s - self.travel_time_slow_s) \
            * (rSP / 255.0)
        return 255.0 / max(t_full, 1e-3)

    def apply(self, cmd: GripperCommand) -> None:
        """Take a command written by the host."""
        with self._lock:
            self._advance(self._clock())
            prev = self._cmd
            self._cmd = cmd
            if not cmd.rACT:
                self._sta, self._obj = 0, 0
                self._flt = FAULT_NOT_ACTIVATED if cmd.rGTO else 0
                self._act_done_at = math.inf
                return
            if not prev.rACT:
                self._sta, self._flt = 1, 0
                self._act_done_at = self._t + self.activation_time_s
            if cmd.rGTO and self._sta != 3:
                self._flt = FAULT_ACTION_DELAYED
            elif cmd.rGTO:
                self._flt = 0
                self._obj = 0
            self._advance(self._t)

    def status(self) -> GripperStatus:
        """Status now."""
        with self._lock:
            self._advance(self._clock())
            cmd = self._cmd
            moving = self._sta == 3 and cmd.rGTO and self._obj == 0
            if self._obj == 2:
                cu = max(1, cmd.rFR // 4)
            elif moving:
                cu = 10
            else:
                cu = 0
            return GripperStatus(gACT=cmd.rACT, gGTO=cmd.rGTO, gSTA=self._sta, gOBJ=self._obj,
                                 gFLT=self._flt, gPR=cmd.rPR, gPO=int(round(self._pos)), gCU=cu)

    def _advance(self, now: float) -> None:
        dt = max(0.0, now - self._t)
        self._t = now
        cmd = self._cmd
        if self._sta == 1 and now >= self._act_done_at:
            self._sta = 3
            self._pos = 0.0
            if self._flt == FAULT_ACTION_DELAYED:
                self._flt = 0
        if self._sta != 3 or not cmd.rGTO or self._obj != 0:
            return
        target = float(cmd.rPR)
        obj = self.object_at() if self.object_at is not None else None
        step = self.speed_counts_per_s(cmd.rSP) * dt
        if target > self._pos:  # closing
            stop = target
            if obj is not None and self._pos <= obj < target:
                stop = obj
            self._pos = min(stop, self._pos + step)
            if self._pos >= stop:
                self._obj = 2 if stop < target else 3
        elif target < self._pos:  # opening
            self._pos = max(target, self._pos - step)
            if self._pos <= target:
                self._obj = 3
        else:
            self._obj = 3


class RobotiqSimulator:
    """Modbus server around a :class:`GripperModel`, run in a background thread.

    Args:
        model: the gripper.
        unit: Modbus unit id answered (0 answers every id).

    Set :attr:`mute` to True to stop answering (requests are swallowed).
    """

    def __init__(self, model: Optional[GripperModel] = None, unit: int = 0):
        self.model = model or GripperModel()
        self.unit = int(unit)
        self.mute = False
        self.requests = 0
        self._loop: Optional[asyncio.AbstractEventLoop] = None
        self._thread: Optional[threading.Thread] = None
        self._server = None
        self.port: Optional[int] = None

    # -- register map -----------------------------------------------------
    def _device(self):
        from pymodbus.simulator import DataType, SimData, SimDevice

        def regs(addr: int) -> SimData:
            return SimData(addr, count=NUM_REGISTERS, values=0, datatype=DataType.REGISTERS)

        holding = [regs(TCP_COMMAND), regs(RTU_COMMAND), regs(RTU_STATUS)]
        inputs = [regs(TCP_STATUS), regs(RTU_STATUS)]
        def bits() -> list[SimData]:
            return [SimData(0, count=16, values=False, datatype=DataType.BITS)]

        return SimDevice(self.unit, simdata=(bits(), bits(), holding, inputs),
                         action=self._action)

    async def _action(self, fc: int, start: int, address: int, count: int,
                      registers: list[int], values: Optional[list]) -> None:
        self.requests += 1
        if values is not None and fc == 16:
            for base in (TCP_COMMAND, RTU_COMMAND):
                off = address - base
                if 0 <= off < NUM_REGISTERS:
                    regs = registers[base - start: base - start + NUM_REGISTERS]
                    regs[off: off + len(values)] = list(values)[:NUM_REGISTERS - off]
                    self.model.apply(unpack_command(regs))
            return None
        status = pack_status(self.model.status())
        for base in ((RTU_STATUS,) if fc == 3 else (TCP_STATUS, RTU_STATUS)):
            i = base - start
            if 0 <= i and i + NUM_REGISTERS <= len(registers):
                registers[i: i + NUM_REGISTERS] = status
        return None

    def _trace_packet(self, sending: bool, data: bytes) -> bytes:
        return b"" if (sending and self.mute) else data

    # -- lifecycle --------------------------------------------------------
    def start_tcp(self, port: int = 0, host: str = "127.0.0.1", timeout_s: float = 5.0) -> int:
        """Serve Modbus TCP on host:port (port 0 picks a free one); returns the port."""
        if host not in ("127.0.0.1", "localhost"):
            raise HardwareInterfaceError(f"simulator binds to loopback only, not '{host}'")

        async def make():
            from pymodbus.server import ModbusTcpServer
            return ModbusTcpServer(self._device(), address=("127.0.0.1", port),
                                   trace_packet=self._trace_packet)

        self._start(make, timeout_s)
        sock = self._server.transport.sockets[0]  # type: ignore[union-attr]
        self.port = sock.getsockname()[1]
        return self.port

    def start_rtu(self, device: str, baudrate: int = 115200, timeout_s: float = 5.0) -> None:
        """Serve Modbus RTU (8N1) on a serial device path."""

        async def make():
            from pymodbus.server import ModbusSerialServer
            return ModbusSerialServer(self._device(), port=device, baudrate=baudrate,
                                      bytesize=8, parity="N", stopbits=1,
                                      trace_packet=self._trace_packet)

        self._start(make, timeout_s)

    def _start(self, make, timeout_s: float) -> None:
        if self._thread is not None:
            raise HardwareInterfaceError("simulator already running")
        ready = threading.Event()
        err: list[BaseException] = []

        def run() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            asyncio.set_event_loop(loop)

            async def main() -> None:
                try:
                    self._server = await make()
                    await self._server.serve_forever(background=True)
                except BaseException as exc:  # noqa: BLE001 - reported to start()
                    err.append(exc)
                    ready.set()
                    return
                ready.set()
                await self._server.serving

            try:
                loop.run_until_complete(main())
            finally:
                loop.close()

        self._thread = threading.Thread(target=run, name="robotiq-sim", daemon=True)
        self._thread.start()
        if not ready.wait(timeout_s) or err:
            self.stop()
            reason = err[0] if err else "timeout"
            raise HardwareInterfaceError(f"robotiq simulator did not start: {reason}")

    def stop(self) -> None:
        """Stop the server and close every connection (idempotent)."""
        loop, server, thread = self._loop, self._server, self._thread
        if loop is not None and server is not None and not loop.is_closed():
            try:
                asyncio.run_coroutine_threadsafe(server.shutdown(), loop).result(5.0)
            except Exception:  # noqa: BLE001
                pass
        if thread is not None:
            thread.join(5.0)
        self._loop = self._server = self._thread = None

    def __enter__(self) -> "RobotiqSimulator":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class PtyNullModem:
    """Two pseudo-terminals cross-connected: bytes written on one arrive on the other.

    ``ends`` are two device paths (``/dev/pts/N``), one for the server and
    one for the client. Both are in raw mode. A daemon thread copies the data.
    """

    def __init__(self):
        self._fds: list[tuple[int, int]] = []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave)
            self._fds.append((master, slave))
        self.ends = (os.ttyname(self._fds[0][1]), os.ttyname(self._fds[1][1]))
        self._stop_r, self._stop_w = os.pipe()
        self._thread = threading.Thread(target=self._run, name="pty-null-modem", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        a, b = self._fds[0][0], self._fds[1][0]
        peer = {a: b, b: a}
        while True:
            r, _, _ = select.select([a, b, self._stop_r], [], [])
            if self._stop_r in r:
                return
            for fd in r:
                try:
                    data = os.read(fd, 4096)
                except OSError:
                    continue
                if data:
                    os.write(peer[fd], data)

    def close(self) -> None:
        """Stop copying and close all descriptors (idempotent)."""
        if self._thread is None:
            return
        os.write(self._stop_w, b"x")
        self._thread.join(2.0)
        self._thread = None
        for master, slave in self._fds:
            for fd in (master, slave):
                try:
                    os.close(fd)
                except OSError:
                    pass
        os.close(self._stop_r)
        os.close(self._stop_w)

    def __enter__(self) -> "PtyNullModem":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
