"""``make sim`` fallback demo: the KR6 following a moving frame target at 250 Hz.

Runs the engine against the integrator hardware (IntegratorHW semantics:
q += qdot * dt) in real time, with the joint limits of config/joint_limits.yaml
and the saturation handle, and prints final error, limit violations and the
cycle compute distribution.
"""
from __future__ import annotations

import argparse
import gc
import json
import os
import time

import numpy as np

from ..control.joint_limits import JointLimitsArrays, VelocityJointSaturation, load_joint_limits
from ..control.realtime import make_realtime
from ..expressions import Frame, Rotation, coord_z, cos, origin, sin, vector
from ..solver import SolverConfig, TaskSolver
from ..task import TaskContext

PKG = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
JOINTS = [f"joint_a{i}" for i in range(1, 7)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--free-running", action="store_true", help="do not pace at 250 Hz")
    a = ap.parse_args(argv)
    urdf = open(os.path.join(PKG, "urdf", "kr6r900sixx.urdf")).read()
    lim_list = load_joint_limits(JOINTS, os.path.join(PKG, "config", "joint_limits.yaml"), urdf_xml=urdf)
    limits = JointLimitsArrays.from_limits(lim_list)
    ctx = TaskContext(JOINTS, robot_description=urdf)
    T = ctx.robot().frame("tool0")
    t = ctx.time
    # a 10 cm circle in front of the robot at 0.3 rad/s, tool pointing down
    target = Frame(Rotation(np.diag([-1.0, 1.0, -1.0])),
                   vector(0.55 + 0.1 * cos(0.5 * t), 0.1 * sin(0.5 * t), 0.45))
    ctx.constraint(name="tool_frame", expr=T, target=target, K=8.0)
    ctx.constraint(name="above_table", expr=coord_z(origin(T)), target_lower=0.15, priority=1)
    dt = 0.004
    s = TaskSolver(ctx, limits, dt, SolverConfig())
    sat = VelocityJointSaturation(limits)
    q = np.radians([0.0, -90.0, 90.0, 0.0, 90.0, 0.0])
    s.start(q, 0.0)
    n = int(a.seconds / dt)
    comp = np.empty(n)
    viol = 0
    prev = np.zeros(6)
    make_realtime()
    gc.collect()
    gc.freeze()
    t_next = time.monotonic()
    for k in range(n):
        c0 = time.perf_counter()
        s.update(q, k * dt)
        cmd = s.qdot.copy()
        sat.enforce(cmd, dt)
        comp[k] = time.perf_counter() - c0
        viol += int(np.any(np.abs(cmd) > limits.max_velocity) or np.any(np.abs(cmd - prev) > limits.max_acceleration * dt + 1e-12))
        prev = cmd
        q = q + cmd * dt
        viol += int(np.any(q < limits.min_position) or np.any(q > limits.max_position))
        if not a.free_running:
            t_next += dt
            time.sleep(max(0.0, t_next - time.monotonic()))
    err = s.row_values[:6]
    pos_err = float(np.linalg.norm(err[:3]))
    rot_err = float(np.linalg.norm(err[3:6]))
    res = {"job": "kr6_moving_frame_demo", "seconds": a.seconds, "final_position_error_m": pos_err,
           "final_rotation_error_rad": rot_err, "limit_violations": viol, "saturation_events": sat.events,
           "cycle_p50_ms": float(np.percentile(comp, 50) * 1e3), "cycle_p99_ms": float(np.percentile(comp, 99) * 1e3),
           "cycle_max_ms": float(comp.max() * 1e3)}
    print(f"KR6 following a moving frame target for {a.seconds:.0f} s at 250 Hz (integrator hardware)")
    print(f"  final error {pos_err * 1e3:.4f} mm / {rot_err:.2e} rad, limit violations {viol}, "
          f"saturation events {sat.events}, cycle p50 {res['cycle_p50_ms']:.3f} ms p99 {res['cycle_p99_ms']:.3f} ms")
    print(json.dumps(res))
    return 0 if viol == 0 and pos_err < 1e-3 else 1
