#!/usr/bin/env python3
"""Per-cycle compute time of the engine on a KR6 task (input -> evaluation -> QP -> command).

Task: tool frame to a moving frame target (6 rows), a soft posture row on A4,
a hard inequality keeping the tool above z = 0.05 m: 8 scalar rows. Each cycle
sets the target input, runs ``TaskSolver.update`` and integrates the command.

    bench/cycle.py [--cycles N] [--backend daqp|quadprog|osqp|proxqp|qpoases] [--all]

Prints a table and, last, a JSON object: backend, cycles, p50_ms, p99_ms, p999_ms, max_ms.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from _common import KR6_HOME, KR6_JOINTS, emit, kr6_limits, kr6_urdf, pct, realtime_setup

from etasl_ros_control.expressions import Frame, coord_z, origin, rot_x, rotation, vector
from etasl_ros_control.qp.backends import BACKENDS
from etasl_ros_control.solver import SolverConfig, TaskSolver
from etasl_ros_control.task import TaskContext


def build_solver(backend: str) -> TaskSolver:
    ctx = TaskContext(KR6_JOINTS, robot_description=kr6_urdf(0.105))
    T = ctx.robot().frame("tcp")
    goal = ctx.create_input("goal", "Frame")
    moving = Frame(rotation(goal), origin(goal) + vector(0.05 * ctx.time * 0 + 0.0, 0, 0))
    ctx.constraint(name="tool_frame", expr=T, target=Frame(rotation(moving) * rot_x(0.0),
                                                           origin(moving) + vector(0, 0.02 * ctx.time, 0)), K=10.0)
    ctx.constraint(name="posture_a4", expr=ctx.robot_variable("joint_a4"), target=0.0, weight=1e-3)
    ctx.constraint(name="above_table", expr=coord_z(origin(T)), target_lower=0.05, priority=1, K=10.0)
    return TaskSolver(ctx, kr6_limits(), 0.004, SolverConfig(backend=backend))


def run(backend: str, cycles: int) -> dict:
    s = build_solver(backend)
    q = KR6_HOME.copy()
    s.start(q, 0.0)
    goal = np.eye(4)
    goal[:3, :3] = np.diag([1.0, -1.0, -1.0])
    dt = 0.004
    total = np.empty(cycles)
    phases = np.empty((cycles, 4))
    failed = 0
    realtime_setup()
    perf = time.perf_counter
    for k in range(cycles):
        t = k * dt
        # a slowly moving target: circles of 10 cm in front of the robot
        goal[0, 3] = 0.55 + 0.1 * np.cos(0.3 * t)
        goal[1, 3] = 0.1 * np.sin(0.3 * t)
        goal[2, 3] = 0.35
        t0 = perf()
        s.set_input("goal", goal)
        t1 = perf()
        failed += s.update(q, t) != 0
        np.add(q, s.qdot * dt, out=q)
        t2 = perf()
        total[k] = t2 - t0
        phases[k, 0] = t1 - t0
        phases[k, 1:] = s.phase_times
    import gc
    gc.enable()
    res = {"backend": backend, "cycles": cycles, **pct(total), "failed": failed,
           "phases": {name: pct(phases[:, i]) for i, name in enumerate(("input", "evaluation", "qp", "command"))}}
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=100_000)
    ap.add_argument("--backend", default="daqp", choices=BACKENDS)
    ap.add_argument("--all", action="store_true", help="also a table over every backend (fewer cycles each)")
    a = ap.parse_args()
    res = run(a.backend, a.cycles)
    print(f"KR6 task, 8 rows, {a.cycles} cycles, backend {a.backend} (times in ms)")
    print(f"{'phase':<12}{'p50':>10}{'p99':>10}{'p99.9':>10}{'max':>10}")
    for name, p in list(res["phases"].items()) + [("total", res)]:
        print(f"{name:<12}{p['p50_ms']:>10.4f}{p['p99_ms']:>10.4f}{p['p999_ms']:>10.4f}{p['max_ms']:>10.4f}")
    print(f"failed solves: {res['failed']}   goal: p99 <= 0.05 ms, p99.9 <= 0.2 ms")
    if a.all:
        n = min(a.cycles, 10_000)
        print(f"\nall backends, {n} cycles each")
        print(f"{'backend':<10}{'p50':>10}{'p99':>10}{'p99.9':>10}{'max':>10}{'failed':>8}")
        for b in BACKENDS:
            try:
                r = run(b, n)
            except Exception as e:  # a backend may be missing on this machine
                print(f"{b:<10} unavailable: {e}")
                continue
            print(f"{b:<10}{r['p50_ms']:>10.4f}{r['p99_ms']:>10.4f}{r['p999_ms']:>10.4f}{r['max_ms']:>10.4f}"
                  f"{r['failed']:>8}")
    emit({k: res[k] for k in ("backend", "cycles", "p50_ms", "p99_ms", "p999_ms", "max_ms")})


if __name__ == "__main__":
    main()
