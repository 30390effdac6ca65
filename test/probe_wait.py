"""The wait loop of the node probes (scripts run with ``python -c`` against a real scene_simulator node)."""
from __future__ import annotations

import time
from typing import Callable, Optional


def wait_until(cond: Callable[[], bool], what: str, timeout_s: float,
               tick: Optional[Callable[[], None]] = None, detail: Callable[[], object] = lambda: "") -> None:
    """Poll ``cond`` every 20 ms (``tick`` first: e.g. publish the joint states the node needs) until it holds;
    a condition on a message not yet received (TypeError, KeyError) is not yet true. Raises SystemExit naming
    ``what`` and ``detail()`` after ``timeout_s`` [s, monotonic]."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if tick is not None:
            tick()
        try:
            if cond():
                return
        except (TypeError, KeyError):
            pass
        time.sleep(0.02)
    raise SystemExit(f"timeout waiting for {what}: {detail()}")
