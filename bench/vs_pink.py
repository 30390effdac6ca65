#!/usr/bin/env python3
"""The same differential-IK problem, step by step, by this engine and by pink (daqp).

KR6 R900 sixx, TCP 0.105 m beyond tool0; target = start pose + (0.10, 0.05,
-0.10) m and 10 deg about x; dt 4 ms; the same joint limits on both sides:
URDF position limits, Listing 7.1 velocities, 10 rad/s^2 (pink:
ConfigurationLimit, VelocityLimit, AccelerationLimit). pink's gain g per step
equals K*dt of the engine's frame constraint, so both follow the same
first-order law. Times per step = solve + integrate, p50 over the run.

Last line, JSON: pink_p50_us, ours_p50_us, speedup (= pink / ours), pose_err_m
(distance between the two final TCP positions, plus 0.1 m per rad of rotation difference).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from _common import KR6_AMAX, KR6_HOME, KR6_JOINTS, KR6_VMAX, emit, kr6_limits, kr6_urdf, realtime_setup

from etasl_ros_control.expressions import Frame, Rotation, Vector
from etasl_ros_control.solver import SolverConfig, TaskSolver
from etasl_ros_control.task import TaskContext

DT = 0.004
K = 10.0


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def pink_run(urdf: str, steps: int):
    import pinocchio as pin
    import pink
    from pink.limits import AccelerationLimit, ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    model.velocityLimit[:] = KR6_VMAX
    q = KR6_HOME.copy()
    conf = pink.Configuration(model, data, q)
    T0 = conf.get_transform_frame_to_world("tcp")
    target = pin.SE3(T0.rotation @ rot_x(np.radians(10)), T0.translation + np.array([0.10, 0.05, -0.10]))
    # the engine rotates about the world x through the target's rotation R_t = R0 Rx: same target
    task = FrameTask("tcp", position_cost=1.0, orientation_cost=1.0, gain=K * DT)
    task.set_target(target)
    acc = AccelerationLimit(model, KR6_AMAX.copy())
    limits = [ConfigurationLimit(model), VelocityLimit(model, KR6_VMAX.copy()), acc]
    times = np.empty(steps)
    perf = time.perf_counter
    for k in range(steps):
        t0 = perf()
        v = pink.solve_ik(conf, [task], DT, solver="daqp", limits=limits)
        acc.set_last_integration(v, DT)
        conf.integrate_inplace(v, DT)
        times[k] = perf() - t0
    T = conf.get_transform_frame_to_world("tcp")
    return times, np.array(T.translation), np.array(T.rotation), target


def ours_run(urdf: str, steps: int, target):
    ctx = TaskContext(KR6_JOINTS, robot_description=urdf)
    T = ctx.robot().frame("tcp")
    ctx.constraint(name="tcp", expr=T, target=Frame(Rotation(np.array(target.rotation)),
                                                     Vector(np.array(target.translation))), K=K)
    s = TaskSolver(ctx, kr6_limits(), DT, SolverConfig(backend="daqp"))
    q = KR6_HOME.copy()
    s.start(q, 0.0)
    times = np.empty(steps)
    perf = time.perf_counter
    for k in range(steps):
        t0 = perf()
        s.update(q, k * DT)
        np.add(q, s.qdot * DT, out=q)
        times[k] = perf() - t0
    import casadi as ca
    f = ca.Function("fk", [ca.vertcat(*[v.sx for v in ctx.robot_variables])], [T.pos.sx, T.rot.sx])
    p, R = (np.array(a) for a in f(q))
    return times, p.ravel(), R


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2500)
    a = ap.parse_args()
    urdf = kr6_urdf(0.105)
    realtime_setup()
    pt, pp, pR, target = pink_run(urdf, a.steps)
    ot, op, oR = ours_run(urdf, a.steps, target)
    pink_us, ours_us = float(np.median(pt) * 1e6), float(np.median(ot) * 1e6)
    dR = oR @ pR.T
    ang = float(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1)))
    err = float(np.linalg.norm(op - pp) + 0.1 * ang)
    tgt_err = float(np.linalg.norm(op - np.array(target.translation)))
    print(f"differential IK, KR6, {a.steps} steps of {DT * 1e3:.0f} ms (per step: solve + integrate)")
    print(f"{'':<22}{'p50 [us]':>10}{'p99 [us]':>10}")
    print(f"{'pink 4.4 + daqp':<22}{pink_us:>10.1f}{np.percentile(pt, 99) * 1e6:>10.1f}")
    print(f"{'etasl_ros_control':<22}{ours_us:>10.1f}{np.percentile(ot, 99) * 1e6:>10.1f}")
    print(f"speedup {pink_us / ours_us:.1f}x; final poses differ by {err:.2e} m (ours to target {tgt_err:.2e} m)")
    emit({"pink_p50_us": pink_us, "ours_p50_us": ours_us, "speedup": pink_us / ours_us, "pose_err_m": err})


if __name__ == "__main__":
    main()
