"""ATI Net F/T simulator: a real UDP RDT server on 127.0.0.1 (ROS-free).

Answers start (2), stop (0) and bias (0x42) requests like the sensor and
streams 36-byte RDT records at ``rate_hz`` to whoever asked. The wrench
comes from ``source``: a callable returning six values (Fx, Fy, Fz [N],
Tx, Ty, Tz [N·m]) or a fixed 6-vector (:meth:`NetFTSimulator.set_wrench`),
e.g. the scene's contact force. Bias stores the current raw wrench and
subtracts it from every later record, as the sensor's software bias does.

``rdt_sequence`` restarts at 1 with each start request and increments per
record; ``ft_sequence`` is the sensor's sample counter and never restarts.
Fault injection: :attr:`silent` keeps counting records but sends none (a
cut cable / sensor hang); :attr:`garbage` sends short datagrams instead.
"""
from __future__ import annotations

import math
import select
import socket
import threading
import time
from typing import Callable, Optional, Sequence, Tuple, Union

from etasl_ros_control.devices.netft import (
    CMD_BIAS, CMD_START, CMD_STOP, COUNTS_PER_FORCE, COUNTS_PER_TORQUE, RdtRecord,
    pack_response, unpack_request)
from etasl_ros_control.exceptions import HardwareInterfaceError

__all__ = ["NetFTSimulator"]

WrenchSource = Union[Callable[[], Sequence[float]], Sequence[float]]


class NetFTSimulator:
    """UDP RDT server thread.

    Args:
        port: UDP port on 127.0.0.1 (0 picks a free one; see :attr:`port`).
        rate_hz: RDT output rate [Hz].
        source: wrench source (callable or 6 values) [N, N·m].
        counts_per_force: counts per N.
        counts_per_torque: counts per N·m.
        host: bind address; loopback only.
    """

    def __init__(self, port: int = 0, rate_hz: float = 500.0,
                 source: WrenchSource = (0.0,) * 6,
                 counts_per_force: float = COUNTS_PER_FORCE,
                 counts_per_torque: float = COUNTS_PER_TORQUE, host: str = "127.0.0.1"):
        if host not in ("127.0.0.1", "localhost"):
            raise HardwareInterfaceError(f"simulator binds to loopback only, not '{host}'")
        if not rate_hz > 0:
            raise HardwareInterfaceError(f"rate_hz={rate_hz} must be > 0")
        self.period_s = 1.0 / float(rate_hz)
        self.counts_per_force = float(counts_per_force)
        self.counts_per_torque = float(counts_per_torque)
        self._source = source
        self._lock = threading.Lock()
        self._bias = (0.0,) * 6
        self.silent = False
        self.garbage = False
        self.status_word = 0
        self.requests = 0
        self.bad_requests = 0
        self.sent = 0
        self._client: Optional[Tuple[str, int]] = None
        self._remaining = 0  # records left; -1 = forever
        self._rdt_seq = 0
        self._ft_seq = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", int(port)))
        self._sock.setblocking(False)
        self.port: int = self._sock.getsockname()[1]
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    def set_wrench(self, wrench: WrenchSource) -> None:
        """Replace the source (callable or 6 values [N, N·m])."""
        with self._lock:
            self._source = wrench

    def raw_wrench(self) -> Tuple[float, ...]:
        """Current unbiased wrench (Fx, Fy, Fz, Tx, Ty, Tz) [N, N·m]."""
        with self._lock:
            src = self._source
        w = src() if callable(src) else src
        w = tuple(float(v) for v in w)
        if len(w) != 6 or not all(math.isfinite(v) for v in w):
            raise HardwareInterfaceError(f"wrench source gave {w!r}, expected 6 finite values")
        return w

    @property
    def streaming(self) -> bool:
        """True while a client asked for records that are not all sent."""
        return self._client is not None and self._remaining != 0

    def start(self) -> "NetFTSimulator":
        """Start the server thread; returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="netft-sim", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and close the socket (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None
        self._sock.close()

    def __enter__(self) -> "NetFTSimulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # -- server loop ------------------------------------------------------
    def _handle(self, data: bytes, addr: Tuple[str, int]) -> None:
        try:
            command, count = unpack_request(data)
        except HardwareInterfaceError:
            self.bad_requests += 1
            return
        self.requests += 1
        if command == CMD_START:
            self._client = addr
            self._remaining = -1 if count == 0 else count
            self._rdt_seq = 0
        elif command == CMD_STOP:
            self._remaining = 0
        elif command == CMD_BIAS:
            try:
                self._bias = self.raw_wrench()
            except HardwareInterfaceError:
                self.bad_requests += 1
        else:
            self.bad_requests += 1

    def _emit(self) -> None:
        self._rdt_seq += 1
        if self._remaining > 0:
            self._remaining -= 1
        try:
            w = self.raw_wrench()
        except HardwareInterfaceError:
            return  # a broken source sends nothing (the client sees a gap)
        if self.silent or self._client is None:
            return
        b = self._bias
        rec = RdtRecord(self._rdt_seq, self._ft_seq, self.status_word,
                        (w[0] - b[0], w[1] - b[1], w[2] - b[2]),
                        (w[3] - b[3], w[4] - b[4], w[5] - b[5]))
        data = pack_response(rec, self.counts_per_force, self.counts_per_torque)
        if self.garbage:
            data = data[:20]
        try:
            self._sock.sendto(data, self._client)
            self.sent += 1
        except OSError:
            pass

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            wait = max(0.0, next_t - time.monotonic())
            try:
                r, _, _ = select.select([self._sock], [], [], min(wait, 0.05))
            except (OSError, ValueError):
                return
            if r:
                try:
                    data, addr = self._sock.recvfrom(64)
                except OSError:
                    data = b""
                if data:
                    self._handle(data, addr)
                continue
            now = time.monotonic()
            if now < next_t:
                continue
            self._ft_seq += 1
            if self.streaming:
                self._emit()
            next_t += self.period_s
            if now - next_t > 10 * self.period_s:  # fell far behind: skip, do not burst
                next_t = now + self.period_s
