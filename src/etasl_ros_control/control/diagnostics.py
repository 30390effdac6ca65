"""Loop report -> diagnostic_msgs/DiagnosticArray (published off the real-time thread)."""
from __future__ import annotations

from typing import Any, Mapping


def to_status_list(report: Mapping[str, Any], hw_name: str = "control_loop") -> list:
    """One DiagnosticStatus per area: loop timing, limits, controllers, hardware counters.

    Level OK (0) normally; WARN (1) on missed cycles, saturation or guard
    events; ERROR (2) for an aborted controller.
    """
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    def kv(d: Mapping[str, Any]) -> list:
        return [KeyValue(key=str(k), value=str(v)) for k, v in d.items()]

    timing = {k: report[k] for k in ("cycles", "missed_cycles", "silent_timeouts", "compute_p50_ms",
                                     "compute_p99_ms", "compute_max_ms") if k in report}
    lim = {k: report.get(k, 0) for k in ("saturation_events", "guard_events")}
    lim["hold"] = report.get("hold", False)
    ctrls = dict(report.get("controllers", {}))
    aborted = [n for n, s in ctrls.items() if s == "aborted"]
    out = [
        DiagnosticStatus(level=1 if timing.get("missed_cycles") else 0, name=f"{hw_name}: timing",
                         message=f"{timing.get('missed_cycles', 0)} missed cycles", values=kv(timing)),
        DiagnosticStatus(level=1 if lim["saturation_events"] or lim["guard_events"] else 0,
                         name=f"{hw_name}: joint limits",
                         message=f"{lim['saturation_events']} saturation events", values=kv(lim)),
        DiagnosticStatus(level=2 if aborted else 0, name=f"{hw_name}: controllers",
                         message=("aborted: " + ", ".join(aborted)) if aborted else "ok", values=kv(ctrls)),
        DiagnosticStatus(level=0, name=f"{hw_name}: hardware", message=str(report.get("hw_status", "")),
                         values=kv(report.get("hw_counters", {}))),
    ]
    for name, extra in report.get("controller_stats", {}).items():
        out.append(DiagnosticStatus(level=0, name=f"{hw_name}: {name}", message="", values=kv(extra)))
    return out
