"""The QP cycle of a task: :class:`TaskSolver` compiles a TaskContext and solves one QP per control cycle.

Usage::

    solver = TaskSolver(ctx, limits, dt=0.004)
    solver.start(q0, time=0.0)        # latch, feature initialisation
    status = solver.update(q, time)    # -> solver.qdot [rad/s] for the next period

The cycle (compiled evaluation, QP, bound check, command commit; the relaxed and the braking fallback)
is here; the task's inputs and outputs are :class:`~.task_io.TaskIO`, the groups, activate_cmd switches
and monitor events :class:`~.group_switching.GroupSwitching`. Not thread-safe: the controller calls it
from the real-time loop only and stages inputs/commands from other threads itself.
"""
from __future__ import annotations

import enum
import os
import time as _time

import numpy as np

from ..limits import JointLimitsArrays, braking_step
from ..exceptions import TaskDefinitionError
from ..qp.backends import make_backend
from ..qp.codegen import compile_library
from ..qp.kernel import KERNEL_C, STEP_OK, CycleKernel
from ..qp.problem import QP_INF, Evaluator, PostEvaluator, SolverConfig, build_function, build_post_function
from ..task.context import TaskContext
from .group_switching import GroupSwitching
from .task_io import TaskIO

_perf = _time.perf_counter

__all__ = ["StepStatus", "TaskSolver"]


class StepStatus(enum.IntEnum):
    OK = 0        #: solved
    RELAXED = 1   #: hard rows could not be met inside the limits; solved with them as heavy soft rows
    FAILED = 2    #: no valid solution: ``qdot`` is a braking step within the acceleration limits


_OK = StepStatus.OK


class TaskSolver(TaskIO, GroupSwitching):
    """Compiles a TaskContext and solves its QP each cycle.

    Args:
        ctx: the task specification.
        limits: joint limits in the context's joint order (the hardware uses the same data).
        dt: control period [s].
        config: solver parameters.
    """

    def __init__(self, ctx: TaskContext, limits: JointLimitsArrays, dt: float = 0.004,
                 config: SolverConfig | None = None):
        self.ctx = ctx
        self.config = cfg = config or SolverConfig()
        if cfg.controller not in ("proportional", "proportional_saturated", "time_optimal"):
            raise TaskDefinitionError(f"unknown controller '{cfg.controller}'; valid: proportional, "
                                      "proportional_saturated, time_optimal")
        if not dt > 0:
            raise TaskDefinitionError(f"dt must be > 0, got {dt}")
        self.dt = float(dt)
        self.limits = limits
        fn, layout = build_function(ctx, limits, self.dt, cfg)
        self.layout = layout
        nq = layout.nq
        self.nq, self.nf = nq, layout.nf
        self.qdot = np.zeros(nq)
        self.fdot = np.zeros(layout.nf)
        self.features = np.array([fv.initial for fv in ctx.features], dtype=float)
        self.backend = make_backend(cfg.backend, layout.n, layout.m)
        self._compile(fn, cfg, ctx)
        self._setup_inputs(ctx, layout)
        self._setup_groups(ctx, layout)
        self.events: list[str] = []
        self.last_error = ""
        self.time = 0.0
        self._t0 = 0.0
        self._started = False
        self.stats = {"cycles": 0, "failed_solves": 0, "relaxed_solves": 0, "consecutive_failures": 0,
                      "monitor_events": 0, "group_switches": 0, "init_iterations": 0}
        self._xf = self.backend.x[nq:nq + layout.nf]
        self._vmax_qp = np.where(np.isfinite(limits.max_velocity), limits.max_velocity, 1e9) * (1 - cfg.velocity_margin)
        self._amax_qp = np.where(np.isfinite(limits.max_acceleration), limits.max_acceleration, 1e9) * \
            (1 - cfg.acceleration_margin)
        self.last_group_switch_cycle = -1
        # per-cycle refreshers of library-computed inputs (collision distances: etasl_ros_control.collision)
        self._pre_cycle = [r.bind(self) for r in getattr(ctx, "pre_cycle", ())]

    def _compile(self, fn, cfg: SolverConfig, ctx: TaskContext) -> None:
        """The cycle's evaluator and post-evaluator: the compiled kernel, or CasADi's VM without a C compiler."""
        layout = self.layout
        # the cycle function reads the previous command and the features from the solver's own arrays
        self.ev = Evaluator(fn, layout, qprev=self.qdot, f=self.features)
        self._qdot_new = np.zeros(self.nq)
        self.post = PostEvaluator(self.backend.x, self.ev, self._qdot_new, self.features)
        post_fn = build_post_function(layout, self.dt)
        label = ", ".join(os.path.basename(f) for f in getattr(ctx, "source_files", [])) or ctx.name
        lib = compile_library([fn, post_fn], KERNEL_C, cfg.cache_dir, label=label) if cfg.codegen else None
        #: the compiled cycle (None: CasADi's VM, no C compiler or codegen off)
        self.kernel: CycleKernel | None = None
        #: durations [s] of the last cycle's phases: evaluation, QP (solve, check, commit; the failure
        #: and relaxation paths), the rest of ``update`` (inputs to the buffers, monitors, braking)
        self.phase_times = np.zeros(3)
        if lib is not None:
            self.kernel = CycleKernel(lib, self.ev.args, self.ev.results, self.post.args, self.post.results,
                                      self.qdot, self.features, cfg.feasibility_tol, phase=self.phase_times)
            self.ev.use(self.kernel.eval)
            self.kernel.attach(self.backend.kernel_hooks())
        else:
            self.ev.use_vm(fn)
            self.post.use_vm(post_fn)
        self.fn = fn
        #: the kernel solves the QP itself (C backend hooks attached)
        self._fused = self.kernel is not None and self.kernel.hooks is not None
        if self._fused:
            self._kstep, self._kaddr = self.kernel._step, self.kernel._kaddr
        # memoryviews: element and slice assignment through them costs a fraction of numpy's
        self._q_mv = memoryview(self.ev.q)
        self._t_mv = memoryview(self.ev.t)
        self._pt_mv = memoryview(self.phase_times)

    # lifecycle ----------------------------------------------------------------
    def reset(self, prev_qdot: np.ndarray | None = None) -> None:
        """Forget the warm start and the previous command (e.g. RSI reconnect)."""
        self.backend.reset()
        self.qdot[:] = 0.0 if prev_qdot is None else prev_qdot

    def start(self, q: np.ndarray, time: float = 0.0, init_horizon: float = 10.0,
              init_tol: float = 1e-4) -> None:
        """Start at joint positions ``q`` [rad]: task time 0, latches, feature initialisation.

        The initialisation converges the feature variables with the robot held
        still (eTaSL: 10 s horizon, dt, until |feature velocity| < 1e-4).
        """
        self._t0 = float(time)
        self.time = 0.0
        self.reset()                  # qdot (the function's qprev) = 0
        self.ev.q[:] = q
        self.ev.t[0] = 0.0
        for refresh in self._pre_cycle:
            refresh(np.asarray(q, dtype=float), 0.0)
        if self._act_dirty:
            self._write_activity()
        self.ev()
        for i, active in enumerate(self._group_active):
            if active:
                self._latch(i)
        if self.nf:
            self._initialize_features(q, init_horizon, init_tol)
        self._mon_armed[:] = 0.0
        self._started = True

    def _initialize_features(self, q: np.ndarray, horizon: float, tol: float) -> None:
        nq = self.nq
        it = 0
        for it in range(int(horizon / self.dt)):
            self.ev()                 # reads self.features
            self.ev.lb[:nq] = 0.0
            self.ev.ub[:nq] = 0.0
            if not self.backend.solve(self.ev.H, self.ev.g, self.ev.A, self.ev.lb, self.ev.ub):
                self.last_error = "feature initialisation: QP failed"
                break
            fd = self.backend.x[nq:nq + self.nf]
            self.features += fd * self.dt
            if np.max(np.abs(fd)) < tol:
                break
        self.stats["init_iterations"] = it + 1
        self.backend.reset()

    # the cycle ----------------------------------------------------------------
    def update(self, q: np.ndarray, time: float) -> StepStatus:
        """Solve one cycle at joint positions ``q`` [rad] and ROS time ``time`` [s].

        Fills ``qdot`` (command for the next period), ``events`` (e_event
        payloads of monitors that fired; monitor-triggered switches are applied
        before returning), ``outputs``. Never raises on numeric failure.
        """
        t_start = _perf()
        self.time = t = float(time) - self._t0
        try:
            self._q_mv[:] = q             # memoryview copy: a fifth of numpy's slice assignment
        except (TypeError, ValueError):
            self.ev.q[:] = q              # lists, other dtypes (numpy converts; a wrong size raises)
        self._t_mv[0] = t
        for refresh in self._pre_cycle:
            refresh(self.ev.q, t)
        if self._act_dirty:
            self._write_activity()
        stats = self.stats
        stats["cycles"] += 1
        pt = self._pt_mv
        if self._fused and self.backend.ready:
            # evaluation, QP, check and commit in one C call (it writes phase_times[0:2])
            if self._kstep(self._kaddr) == STEP_OK:
                if self.nf:
                    self.fdot[:] = self._xf
                stats["consecutive_failures"] = 0
                self._monitors()
                pt[2] = _perf() - t_start - pt[0] - pt[1]
                return _OK
            self.backend.reset()          # a failed workspace is not reused as a warm start
            t1 = _perf()
            qp_time = pt[1]
            status = self._after_failed_solve()
        else:
            t0 = _perf()
            self.ev()
            t1 = _perf()
            pt[0] = t1 - t0
            qp_time = 0.0
            status = StepStatus.OK if self._solve_checked() else self._after_failed_solve()
        self._commit(status)
        t2 = _perf()
        pt[1] = qp_time + t2 - t1
        self._monitors()
        pt[2] = _perf() - t2
        return status

    def _after_failed_solve(self) -> StepStatus:
        if self.layout.n_hard and self._solve_relaxed():
            self.stats["relaxed_solves"] += 1
            return StepStatus.RELAXED
        return StepStatus.FAILED

    def _commit(self, status: StepStatus) -> None:
        if status == StepStatus.FAILED:
            self.stats["failed_solves"] += 1
            self.stats["consecutive_failures"] += 1
            self.last_error = self._failure_reason()
            self.brake_step()
            self.fdot[:] = 0.0
        else:
            self.stats["consecutive_failures"] = 0
            # answers within tolerance are clipped onto the bounds the hardware also knows
            self.qdot[:] = self._qdot_new
            if self.nf:
                self.fdot[:] = self._xf
                self.features[:] = self.post.fnext

    def _check(self) -> bool:
        """The backend's x within every bound (NaN fails); fills the clipped command and next features."""
        if self.kernel is not None:
            return self.kernel.post() == STEP_OK
        return self.post() <= self.config.feasibility_tol

    def _solve_checked(self) -> bool:
        """Solve (from Python) and check the answer against every bound."""
        ev = self.ev
        if not self.backend.solve(ev.H, ev.g, ev.A, ev.lb, ev.ub):
            return False
        if self._check():
            return True
        self.backend.reset()
        return False

    def _solve_relaxed(self) -> bool:
        """Hard rows as heavy soft rows (slack per hard row); limits stay hard."""
        ev, layout = self.ev, self.layout
        n, m, nH = layout.n, layout.m, layout.n_hard
        # a NaN in the task's evaluation is a failure, not something to relax
        if np.isnan(ev.lb).any() or np.isnan(ev.ub).any() or not np.isfinite(ev.A).all() \
                or not np.isfinite(ev.H).all() or not np.isfinite(ev.g).all():
            return False
        H2 = np.zeros((n + nH, n + nH))
        H2[:n, :n] = ev.H
        H2[n:, n:] = np.eye(nH) * self.config.relax_weight
        g2 = np.concatenate([ev.g, np.zeros(nH)])
        A2 = np.zeros((m, n + nH))
        A2[:, :n] = ev.A
        A2[:nH, n:] = -np.eye(nH)
        lb2 = np.concatenate([ev.lb[:n], -QP_INF * np.ones(nH), ev.lb[n:]])
        ub2 = np.concatenate([ev.ub[:n], QP_INF * np.ones(nH), ev.ub[n:]])
        x_relaxed = self.backend.solve_once(H2, g2, A2, lb2, ub2)
        if x_relaxed is None:
            return False
        tol = self.config.feasibility_tol
        if np.any(x_relaxed[:n] < ev.lb[:n] - tol) or np.any(x_relaxed[:n] > ev.ub[:n] + tol):
            return False
        self.backend.x[:] = x_relaxed[:n]
        self.backend.reset()
        self._check()  # clipped command and features for the relaxed answer (rows may be violated: no verdict)
        return True

    def _failure_reason(self) -> str:
        names = [self.ctx.rows[self._row_order[j]].name for j in
                 range(self.layout.n_soft_eq, self.layout.n_soft_eq + self.layout.n_hard)
                 if self._group_active[self._row_group[j]]]
        what = f"; active hard constraints: {', '.join(names[:8])}" if names else ""
        return f"QP failed (backend {self.backend.name}, status {self.backend.status}){what}"

    def brake_step(self, q: np.ndarray | None = None) -> None:
        """Next braking step from the previous command within the acceleration limits, along the path."""
        braking_step(self.qdot, self._amax_qp, self.dt, out=self.qdot)
