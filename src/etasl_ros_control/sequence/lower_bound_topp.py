"""Blended lower bound of a run's makespan (the report's ``lb_blended_s``; ``lb_blended_ratio`` = makespan / it).

Where :mod:`.lower_bound` (``lower_bound_s``) assumes a stop-and-go cell (every segment
from rest to rest, every gripper action at rest in between), this bound lets the
motion blend through the way points and the gripper overlap the motion; it keeps only
what no sequencing can hide:

* **Motion**: the time-optimal traversal (TOPP-RA, :mod:`toppra`) of the *geometric
  path the run took* in joint space, from rest at its first sample to rest at its last,
  under the joint velocity and acceleration limits. The path is parameterised by the
  run's own time ``s = t`` (``q(s)``: :class:`SampledPath` through the recorded samples), so
  the run itself is the feasible profile ``ds/dt = 1``; TOPP-RA's profile is the
  pointwise largest feasible ``ds/dt``, hence its time over *any* piece of the path is
  at most the run's time over that piece. Where the robot stands still (gripper holds)
  ``q' = 0`` and nothing limits ``ds/dt``: a cap ``sd_max`` (the traversal is at most
  ``sd_max`` times faster than the run anywhere) keeps the problem bounded; it adds
  ``hold time / sd_max`` (2.5 ms per 50 ms held at the default 20; TOPP-RA's seidel solver is badly
  conditioned with a larger cap near the rests).
* **Grasp** (``span``: from the moment the fingers are around the peg to the start of
  the lift): at least the finger stroke from open to the peg (the gripper model's
  nominal stroke time): the fingers may start closing only once the peg is between
  them, and the lift starts only on contact.
* **Contact** (``span``: an insertion): at least the time the task's axial law
  ``min(v_cap, sqrt(2 a_cap e))`` needs over the axial distance the tip moved.

Pieces add: bound = TOPP time of the whole path + sum over the spans of
``max(0, span minimum - TOPP time of that span)``. The spans are disjoint time intervals.
The limits are widened by ``limit_slack`` (5 %): TOPP-RA's discretisation of the sampled path
costs up to ~1 % on short moves, and the bound must stay below the time-optimal traversal
(``test/test_cycle_time.py`` checks it against the analytic bang-bang profile).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Optional, Sequence

import numpy as np

__all__ = ["ASSUMPTIONS", "Span", "axial_law_time", "end_speed_allowance_s", "path_time_profile",
           "blended_lower_bound", "run_spans", "task_contact_caps"]

#: what the bound assumes (copied into the report as ``lb_blended_assumptions``)
ASSUMPTIONS = (
    "geometric path fixed to the run's own joint path (TOPP-RA time-optimal traversal of it, from rest at the "
    "first sample to rest at the last, joint velocity and acceleration limits widened by 5 % for TOPP-RA's "
    "discretisation); a blended stack that cuts corners differently takes another path, so the bound is of this "
    "run's path, which is the path every way point of the run was reached along",
    "the traversal is at most sd_max times faster than the run at any point (bounds the standstills)",
    "a makespan window that starts or ends while the robot still moves is traversed rest to rest and the time "
    "to shed the end speeds at the acceleration limits is taken off (topp_sd_ends 0, topp_end_allowance_s)",
    "gripper: the fingers start to close once the peg is between them (the task's fingers_around_i event) and "
    "the lift starts on contact: that span takes at least the nominal stroke from open to the peg; opening "
    "overlaps the retract entirely (no time)",
    "insertion: at least the task's axial law min(insert_vmax, K e, sqrt(2 insert_amax e)) over the axial "
    "distance the tip moved, down to depth_tol (distance / insert_vmax after a force cap); scans, activation and "
    "communication take no time",
)


@dataclasses.dataclass
class Span:
    """A time interval [t0_s, t1_s] of the run that takes at least ``min_time_s`` [s] (``kind`` names why)."""

    t0_s: float
    t1_s: float
    min_time_s: float
    kind: str = ""


def axial_law_time(distance_m: float, vmax: float, amax: float, K: float = math.inf, e_end_m: float = 0.0) -> float:
    """Least time [s] to close an error ``e`` [m] from ``e_end_m + distance_m`` to ``e_end_m`` when ``|e'|`` never
    exceeds the time-optimal law ``min(vmax, K e, sqrt(2 amax e))`` (no ramp-up limit: a lower bound).

    Closed form without the K tail; with it, a lower Riemann sum on a geometric grid (the law's speed grows with
    ``e``, so each cell's time is at least its width over the speed at its upper end).
    """
    d = abs(float(distance_m))
    if d == 0.0 or not (vmax > 0 and amax > 0):
        return 0.0
    if not math.isfinite(K) and e_end_m == 0.0:
        e_knee = vmax * vmax / (2.0 * amax)        # below it the deceleration branch binds
        if d <= e_knee:
            return math.sqrt(2.0 * d / amax)
        return (d - e_knee) / vmax + vmax / amax
    lo = max(float(e_end_m), 1e-9)
    e = np.geomspace(lo, lo + d, 4001)
    v = np.minimum(np.minimum(vmax, K * e[1:]), np.sqrt(2.0 * amax * e[1:]))
    return float(np.sum(np.diff(e) / v))


def _dedup(t: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = np.concatenate(([True], np.diff(t) > 1e-9))
    return t[keep], q[keep]


class SampledPath:
    """The C1 piecewise-quadratic joint path of sampled positions (a toppra geometric path, s = time [s]).

    The velocity is piecewise linear through the samples' finite-difference velocities at the middle of each
    sample interval (zero half an interval before the first and after the last sample: at rest), so the
    path's acceleration is exactly the samples' second differences: a run that kept its limits sample by
    sample keeps them on this path too (a cubic spline through the same samples rings at every
    acceleration step, far beyond the limits).
    """

    def __init__(self, t: np.ndarray, q: np.ndarray, with_s: bool = False):
        from scipy.interpolate import make_interp_spline
        t, q = np.asarray(t, float), np.asarray(q, float)
        mid = 0.5 * (t[1:] + t[:-1])
        v = np.diff(q, axis=0) / np.diff(t)[:, None]
        h0, h1 = (t[1] - t[0]) / 2, (t[-1] - t[-2]) / 2
        knots = np.concatenate([[t[0] - h0], mid, [t[-1] + h1]])
        vel = np.vstack([np.zeros(q.shape[1]), v, np.zeros(q.shape[1])])
        self._v = make_interp_spline(knots, vel, k=1)
        anti = self._v.antiderivative()
        self._q0 = q[0] - anti(t[0])
        self._p = anti
        self._interval = np.array([knots[0], knots[-1]])
        self._with_s = bool(with_s)
        self._dof = q.shape[1] + self._with_s

    def __call__(self, s, order: int = 0) -> np.ndarray:
        s = np.clip(s, *self._interval)
        if order == 0:
            out = self._p(s) + self._q0
        else:
            out = self._v(s) if order == 1 else self._v.derivative()(s)
        if not self._with_s:
            return out
        # the extra coordinate is s itself (s' = 1, s'' = 0): a velocity limit on it caps ds/dt
        col = np.asarray(s, float) if order == 0 else np.full(np.shape(s), 1.0 if order == 1 else 0.0)
        return np.concatenate([out, col[..., None]], axis=-1)

    dof = property(lambda self: self._dof)
    path_interval = property(lambda self: self._interval)
    duration = property(lambda self: float(self._interval[1] - self._interval[0]))
    waypoints = None

    def eval(self, s):
        return self(s, 0)

    def evald(self, s):
        return self(s, 1)

    def evaldd(self, s):
        return self(s, 2)


def regular_times(t: np.ndarray, period_s: float) -> np.ndarray:
    """Sample times [s] with every interval rounded to a whole number (>= 1) of robot periods.

    Host stamps of a robot that samples on its own clock (RSI: every 4 ms) jitter by the host's
    scheduling; the path is parameterised by the robot's clock instead (a dropped sample is two periods).
    """
    t = np.asarray(t, float)
    n = np.maximum(np.rint(np.diff(t) / period_s), 1.0)
    return t[0] + np.concatenate([[0.0], np.cumsum(n) * period_s])


#: rounds of dropping the grid points where TOPP-RA's seidel solver returned NaN (see path_time_profile)
_NAN_GRID_RETRIES = 8


def path_time_profile(t: Sequence[float], q: np.ndarray, vmax: Sequence[float], amax: Sequence[float],
                      sd_max: float = 20.0, limit_slack: float = 0.05, stride: int = 1,
                      period_s: Optional[float] = None, sd_ends: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Time-optimal traversal of the run's joint path ``q(t)`` [rad] (TOPP-RA, rest to rest).

    Args:
        t: sample times [s], increasing.
        q: (n, dof) joint positions [rad].
        vmax, amax: joint limits [rad/s], [rad/s^2] (widened by ``limit_slack``).
        sd_max: cap on ds/dt (s = run time), see the module docstring.
        stride: use every stride-th sample as a grid point (the path keeps all samples).
        period_s: the robot's sample period [s]: the stamps are first regularised (:func:`regular_times`);
            None = take them as they are (exact simulated times).
        sd_ends: ds/dt at both ends. 1 (the run's own) keeps the run a feasible profile when it starts and
            ends at rest; 0 is feasible for any path, also one cut while the robot still moved (the path's
            velocity drops to 0 half a sample past its last sample: the run's ds/dt = 1 would brake harder
            than the limits there).

    Returns:
        (s_grid [s of run time], tau [s]: the optimal traversal's time at each grid point, tau[0] = 0).

    Raises:
        RuntimeError: TOPP-RA found no feasible profile.
    """
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    t, q = _dedup(np.asarray(t, float), np.asarray(q, float))
    if period_s and len(t) > 1:
        t = regular_times(t, float(period_s))
    if len(t) < 3:
        return t, np.zeros(len(t))
    # the last coordinate is s itself: its "velocity" ds/dt is capped at sd_max
    path = SampledPath(t - t[0], q, with_s=True)
    k = 1.0 + float(limit_slack)
    vlim = np.concatenate([np.asarray(vmax, float) * k, [sd_max]])
    alim = np.concatenate([np.asarray(amax, float) * k, [1e9]])
    cons = [constraint.JointVelocityConstraint(np.column_stack([-vlim, vlim])),
            constraint.JointAccelerationConstraint(np.column_stack([-alim, alim]))]
    idx = np.unique(np.concatenate([np.arange(0, len(t), max(1, int(stride))), [len(t) - 1]]))
    grid = np.concatenate([[path.path_interval[0]], (t - t[0])[idx], [path.path_interval[1]]])
    # the run starts and ends at rest in joint space (q'(s) = 0 there), whatever ds/dt: the run's own
    # ds/dt = 1 at both ends keeps it a feasible profile of the discretised problem
    sd_ends = float(sd_ends)
    for _ in range(_NAN_GRID_RETRIES + 1):
        inst = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
        _, sd, _ = inst.compute_parameterization(sd_ends, sd_ends, return_data=False)
        if sd is not None and np.all(np.isfinite(sd)):
            break
        # seidel's 2-D LP returns NaN at a grid point where the robot creeps at rest (q', q'' ~ 1e-6) just
        # before a hard start (seen in CI: one NaN there empties every controllable set before it). Drop
        # such points: fewer grid points only loosen the discretised constraints, so it stays a bound
        K = inst.compute_controllable_sets(sd_ends, sd_ends)
        bad = np.where(~np.all(np.isfinite(K), axis=1))[0]
        bad = bad[(bad > 0) & (bad < len(grid) - 1)]
        if not len(bad):
            break
        grid = np.delete(grid, bad)
    if sd is None or not np.all(np.isfinite(sd)):
        raise RuntimeError("TOPP-RA: no feasible traversal of the run's path")
    sd = np.maximum(np.asarray(sd, float), 0.0)
    ds = np.diff(grid)
    denom = sd[:-1] + sd[1:]
    # constant path acceleration per interval: dt = 2 ds / (sd_i + sd_i+1)
    dtau = np.where(denom > 0, 2.0 * ds / np.where(denom > 0, denom, 1.0), np.inf)
    if not np.all(np.isfinite(dtau)):
        raise RuntimeError("TOPP-RA: zero velocity inside the path")
    return grid + t[0], np.concatenate([[0.0], np.cumsum(dtau)])


def end_speed_allowance_s(t: np.ndarray, q: np.ndarray, amax: Sequence[float], limit_slack: float = 0.05) -> float:
    """Time [s] to shed the run's joint speeds at its first and last sample at the (widened) acceleration
    limits: the most a rest-to-rest traversal can lose against one that keeps those speeds at its ends.
    ``t`` [s] increasing, without repeats (the path's own times, regularised where the stamps were)."""
    if len(t) < 2:
        return 0.0
    a = np.asarray(amax, float) * (1.0 + float(limit_slack))
    v0 = np.abs(q[1] - q[0]) / (t[1] - t[0])
    v1 = np.abs(q[-1] - q[-2]) / (t[-1] - t[-2])
    return float(np.max(v0 / a) + np.max(v1 / a))


def blended_lower_bound(t: Sequence[float], q: np.ndarray, vmax: Sequence[float], amax: Sequence[float],
                        spans: Sequence[Span] = (), sd_max: float = 20.0, limit_slack: float = 0.05,
                        stride: int = 1, period_s: Optional[float] = None) -> dict:
    """The bound [s] and its pieces (see the module docstring).

    Returns:
        ``{"lb_blended_s", "motion_s" (TOPP time of the whole path), "spans": [{kind, t0_s, t1_s,
        min_time_s, topp_s, added_s}], "assumptions"}``.
    """
    # TOPP-RA's seidel LP can return NaN where a controllable set is degenerate (a joint exactly at its
    # acceleration limit between two grid points): then a coarser grid, then a smaller cap. Last, ds/dt = 0 at
    # the ends: a makespan window that starts or ends while the robot still moves (the sequence's last state
    # ended on a tolerance, not at rest) has no feasible profile with the run's own ds/dt = 1 there
    tries = [(sd_max, stride, 1.0), (sd_max, 2 * stride, 1.0), (sd_max / 2, 2 * stride, 1.0),
             (sd_max / 4, 3 * stride, 1.0), (sd_max, stride, 0.0), (sd_max / 4, 3 * stride, 0.0)]
    for k, (cap, st, sd_ends) in enumerate(tries):
        try:
            s, tau = path_time_profile(t, q, vmax, amax, cap, limit_slack, st, period_s, sd_ends)
            break
        except RuntimeError:
            if k == len(tries) - 1:
                raise
    t_raw, q_path = _dedup(np.asarray(t, float), np.asarray(q, float))
    t_path = regular_times(t_raw, float(period_s)) if period_s and len(t_raw) > 1 else t_raw
    if t_path is not t_raw:     # the spans are in the stamps' time: map them onto the regular one
        spans = [dataclasses.replace(sp, t0_s=float(np.interp(sp.t0_s, t_raw, t_path)),
                                     t1_s=float(np.interp(sp.t1_s, t_raw, t_path))) for sp in spans]
    motion = float(tau[-1]) if len(tau) else 0.0
    allowance = 0.0
    if sd_ends == 0.0:
        # the traversal was made to start and end at rest where the run still moved: take off the longest
        # joint's time to shed (gain) the run's end speed at its limit, so the bound stays below any traversal
        # of the path that keeps the run's speeds at its ends (~0.1 ms at the sequence's 1e-3 rad/s tolerance)
        allowance = end_speed_allowance_s(t_path, q_path, amax, limit_slack)
        motion = max(0.0, motion - allowance)
    pieces, added = [], 0.0
    for sp in spans:
        topp = float(np.interp(sp.t1_s, s, tau) - np.interp(sp.t0_s, s, tau)) if len(s) else 0.0
        extra = max(0.0, float(sp.min_time_s) - topp)
        added += extra
        pieces.append({"kind": sp.kind, "t0_s": sp.t0_s, "t1_s": sp.t1_s, "min_time_s": sp.min_time_s,
                       "topp_s": topp, "added_s": extra})
    return {"lb_blended_s": motion + added, "motion_s": motion, "spans": pieces, "assumptions": list(ASSUMPTIONS),
            "topp_sd_max": cap, "topp_grid_stride": st, "topp_sd_ends": sd_ends,
            "topp_end_allowance_s": allowance}


#: the insertion law's parameters the bound reads from the task (task file DEFAULTS keys)
CONTACT_KEYS = ("insert_vmax", "insert_amax", "K", "depth_tol")


def task_contact_caps(task_file: str, task_params: Optional[dict] = None) -> dict[str, float]:
    """``insert_vmax`` [m/s], ``insert_amax`` [m/s^2], ``K`` [1/s], ``depth_tol`` [m] of a peg task file.

    Read from the Python task file's ``DEFAULTS`` literal (parsed, never executed), then ``task_params``.

    Raises:
        ConfigError: the file has no literal DEFAULTS with these keys.
    """
    import ast
    from ..exceptions import ConfigError
    try:
        tree = ast.parse(open(task_file).read(), task_file)
        node = next(n.value for n in tree.body if isinstance(n, ast.Assign)
                    and any(isinstance(t, ast.Name) and t.id == "DEFAULTS" for t in n.targets))
        d = ast.literal_eval(node)
    except (OSError, SyntaxError, StopIteration, ValueError) as e:
        raise ConfigError("task_file", task_file, f"a Python peg task with a literal DEFAULTS dict ({e})") from e
    d.update(task_params or {})
    missing = [k for k in CONTACT_KEYS if not isinstance(d.get(k), (int, float))]
    if missing:
        raise ConfigError("task_file", task_file, "DEFAULTS with numbers for " + ", ".join(missing))
    return {k: float(d[k]) for k in CONTACT_KEYS}


def run_spans(groups: Sequence[tuple[float, str]], events: Sequence[tuple[float, str]],
              tip_pose: Callable[[float], np.ndarray], close_stroke_s: dict[int, float],
              caps: dict[str, float], t_end: float, speed: float = 1.0) -> list[Span]:
    """The grasp and insertion spans of a run (see the module docstring).

    Args:
        groups: (t [s], active group names without ``global.``, space separated) on change.
        events: (t [s], e_event payload).
        tip_pose: T_base_tip (4x4) of the robot at time t (FK of the recorded joints).
        close_stroke_s: nominal finger stroke time [s] from open to peg i, by peg number.
        caps: :func:`task_contact_caps`; ``speed``: the task's speed input (scales K).
        t_end: end of the recording [s] (closes the last group period).
    """
    spans: list[Span] = []
    periods = [(t0, (groups[k + 1][0] if k + 1 < len(groups) else t_end), act.split())
               for k, (t0, act) in enumerate(groups)]
    for ta, payload in events:
        if not payload.startswith("fingers_around_") or not payload[15:].isdigit():
            continue
        i = int(payload[15:])
        lift = next((t0 for t0, _, names in periods if t0 >= ta and f"lift_{i}" in names), None)
        if lift is not None and i in close_stroke_s:
            spans.append(Span(ta, lift, close_stroke_s[i], f"grasp {i}"))
    for k, (t0, t1, names) in enumerate(periods):
        ins = [n for n in names if n.startswith("insert_")]
        if not ins or t1 <= t0:
            continue
        T0, T1 = tip_pose(t0), tip_pose(t1)
        d = abs(float(np.dot(T1[:3, 3] - T0[:3, 3], T0[:3, 2])))
        nxt = periods[k + 1][2] if k + 1 < len(periods) else []
        if ins[0] not in nxt and "hold" in nxt:
            # ended by the depth monitor: the error went from d + e_end to e_end <= depth_tol
            tmin = axial_law_time(d, caps["insert_vmax"], caps["insert_amax"], caps["K"] * speed, caps["depth_tol"])
        else:      # force cap or stop: only the speed cap is known
            tmin = d / caps["insert_vmax"]
        spans.append(Span(t0, t1, tmin, f"contact {ins[0]}"))
    spans.sort(key=lambda s: s.t0_s)
    return spans
