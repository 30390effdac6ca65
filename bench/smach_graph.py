#!/usr/bin/env python3
"""smach_graph figures: the wall time graphviz takes to draw the five-peg machine and the picture's size,
collapsed per peg (smach_graph's default) and whole (``--full``, for comparison), per active state.

Usage: .venv/bin/python bench/smach_graph.py [--repeat 3] [--no-full]
Prints one line per drawing and one JSON line ({view: {active: {render_s, width_px, height_px}}}, the
load average): timings vary with the host. The target: collapsed, under 5 s and under 2000 px a side.
"""
import argparse
import json
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
from _workspace import require_workspace  # noqa: E402

require_workspace("bench/smach_graph.py")   # the gripper states need the generated messages

from etasl_ros_control.sequence.graph import machine_structure, render, to_dot  # noqa: E402
from etasl_ros_control.sequence.peg import PegProgress, PegSequenceConfig, build_peg_machine  # noqa: E402
from etasl_ros_control.sequence.states import StopFlag  # noqa: E402


def _png_size(path: str) -> tuple[int, int]:
    head = Path(path).read_bytes()[:24]
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="drawings per case (the best is reported)")
    ap.add_argument("--no-full", action="store_true", help="skip the whole (uncollapsed) drawing (~1 min)")
    a = ap.parse_args()
    logging.disable(logging.DEBUG)
    sm = build_peg_machine(PegSequenceConfig(), None, StopFlag(), PegProgress(5, lambda s: None), lambda: 0.0)
    s = machine_structure(sm, "peg_sequence")
    views = {"collapsed": dict(collapse=True, common_edges=False)}
    if not a.no_full:
        views["full"] = dict(collapse=False, common_edges=True)
    out: dict = {"states": len(s["states"]), "transitions": len(s["transitions"])}
    with tempfile.TemporaryDirectory() as tmp:
        png = os.path.join(tmp, "g.png")
        for view, kw in views.items():
            out[view] = {}
            for active in ("WAIT_HARDWARE", "LIFT_1", "INSERT_3", "SUCCEEDED"):
                best = None
                for _ in range(a.repeat if view == "collapsed" else 1):
                    t0 = time.monotonic()
                    render(to_dot(s, active, **kw), png, timeout_s=300.0)
                    dt = time.monotonic() - t0
                    best = dt if best is None else min(best, dt)
                w, h = _png_size(png)
                out[view][active] = {"render_s": round(best, 3), "width_px": w, "height_px": h}
                print(f"{view:9s} active {active:14s} {best:6.2f} s  {w} x {h} px", flush=True)
    out["loadavg_1min"] = os.getloadavg()[0]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
