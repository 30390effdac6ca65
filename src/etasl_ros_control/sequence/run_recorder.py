"""Records one peg run and builds its report (ROS-free; ``nodes/run_report.py`` feeds it messages).

Every ``on_*`` method takes plain values (times in ROS time [s], lists of floats,
JSON strings as published) and is thread-safe: rospy calls them from its
subscriber threads. :meth:`RunRecorder.build` turns what was recorded plus the
control node's loop report, the robot's counters and the real-time policies into
the report dict and the plot samples (:mod:`etasl_ros_control.report`).
"""
from __future__ import annotations

import dataclasses
import json
import threading
from typing import Any, Optional, Sequence

import numpy as np

from ..exceptions import EtaslError
from ..limits import JointLimitsArrays
from ..report import Samples, SwitchLatencies, build_report, count_limit_violations, headline_figures
from ..report.plots import insert_spans
from .cycle_time import blended_bound_of_run, stage_times, time_breakdown
from .lower_bound import ASSUMPTIONS, path_lower_bound
from .lower_bound_topp import ASSUMPTIONS as LB_BLENDED_ASSUMPTIONS

__all__ = ["MOTION", "RecorderConfig", "RunRecorder", "gripper_strokes", "insert_spans", "motion_segments",
           "peg_diameters", "peg_table", "judged_outcome", "progress_line"]

MOTION = ("pickup_lineup", "pickup_closein", "lift", "insertion_lineup", "insert", "retract")


def _group_name(g: str) -> str:
    return g[7:] if g.startswith("global.") else g


def motion_segments(groups: list[tuple[float, str]], t: np.ndarray, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(q_start, q_end) per period with a motion group active (groups: (t, active) on change)."""
    segs = []
    for k, (t0, active) in enumerate(groups):
        names = [_group_name(g) for g in active.split()]
        if not any(n == "home" or n.rsplit("_", 1)[0] in MOTION for n in names):
            continue
        t1 = groups[k + 1][0] if k + 1 < len(groups) else (t[-1] if len(t) else t0)
        i0, i1 = np.searchsorted(t, [t0, t1])
        if len(t) == 0 or i0 >= len(t):
            continue
        segs.append((q[min(i0, len(t) - 1)], q[min(max(i1 - 1, i0), len(t) - 1)]))
    return segs


def gripper_strokes(states: list[tuple[float, str]], diameters_m: dict[int, float]) -> list[tuple[float, float]]:
    """The finger strokes [counts] of the gripper actions the sequence entered: ``CLOSE_i`` from open
    to the contact with peg i, ``RELEASE_i`` back (``OPEN_i`` finds the gripper open: no stroke)."""
    from ..devices.robotiq_sim import contact_counts
    out = []
    for _, name in states:
        kind, _, idx = name.partition("_")
        if kind in ("CLOSE", "RELEASE") and idx.isdigit() and int(idx) in diameters_m:
            c = contact_counts(diameters_m[int(idx)])
            out.append((0.0, c) if kind == "CLOSE" else (c, 0.0))
    return out


def peg_diameters(scene: dict, n: int = 5) -> tuple[dict[int, float], str]:
    """Peg diameters [m] for the gripper strokes: the scene's when it reports them, else the
    largest of the peg set's band (the shortest stroke: the bound stays a bound). Returns (map, source)."""
    pegs = scene.get("pegs") or {}
    d = {i: float(pegs[f"peg_{i}"]["diameter_m"]) for i in range(1, n + 1)
         if isinstance(pegs.get(f"peg_{i}"), dict) and pegs[f"peg_{i}"].get("diameter_m")}
    if len(d) == n:
        return d, "scene_simulator state"
    from ..devices.peg_geometry import load_layout
    layout = load_layout(None, {"peg_set": scene["peg_set"]} if scene.get("peg_set") else {})
    band = layout.bands[layout.peg_set]
    return {i: d.get(i, band.max_m) for i in range(1, n + 1)}, f"layout band '{layout.peg_set}' (largest diameter)"


def progress_line(data: str) -> Optional[str]:
    """The console line of a ``<sequence>/progress`` message (None when it is not readable)."""
    try:
        p = json.loads(data)["progress"]
        return f"[peg {p['peg']}] placed in {p.get('time_s', 0.0):.2f} s, retries {p['retries']}"
    except (ValueError, KeyError, TypeError):
        return None


def _json_dict(data: str) -> Optional[dict]:
    try:
        v = json.loads(data)
    except ValueError:
        return None
    return v if isinstance(v, dict) else None


@dataclasses.dataclass
class RecorderConfig:
    """What a recorder needs besides the messages.

    Attributes:
        joints: the arm's joint names, in the limits' order.
        limits: joint limits of those joints (the host-side limit check).
        harness: ``rsi_sim`` | ``rsi_robot`` | ``integrator`` (:data:`etasl_ros_control.report.HARNESSES`).
        limit_tolerance: relative slack of the host's velocity/acceleration check.
        period_s: the robot cycle [s] the sample pairs are counted in.
        final_window_s: ROS time [s] before the last joint sample over which the final speed is taken.
        final_max_gap_s: joint samples that ended longer than this [s, ROS time] before the report's
            ``t_end``: the final speed is not measured (null, with the reason), never judged on motion that
            the samples stopped in (the host publishes no /joint_states while the robot is lost).
        stopped_speed: |qdot| [rad/s] at or below which the robot counts as stopped.
        gripper_speed: the sequence's gripper speed [0-255 register value] (lower bound).
        task_file: the Python peg task whose insertion law the blended bound reads ('' = the package's
            config/tasks/peg_in_hole.py; the Lua twin has the same values).
        urdf_file: the robot URDF for the tip pose ('' = the KR6's).
    """

    joints: Sequence[str]
    limits: JointLimitsArrays
    harness: str = "rsi_sim"
    limit_tolerance: float = 0.02
    period_s: float = 0.004
    final_window_s: float = 0.2
    final_max_gap_s: float = 0.5
    stopped_speed: float = 1e-3
    gripper_speed: int = 255
    task_file: str = ""
    urdf_file: str = ""


def _blended(cfg: RecorderConfig, t: np.ndarray, q: np.ndarray, g, ev, diam: dict, makespan, window) -> dict:
    """The blended bound's report keys (:func:`~.cycle_time.blended_bound_of_run`)."""
    from ..devices.scene_sim import ToolKinematics
    from ..kr6 import KR6_URDF_FILE
    from ..paths import package_path
    if len(t) < 3:
        return {"lb_blended_s": None, "lb_blended_unmeasured": "fewer than 3 /joint_states samples"}
    try:
        kin = ToolKinematics(cfg.urdf_file or KR6_URDF_FILE)
        res = blended_bound_of_run(t, q, g, ev, cfg.limits.max_velocity, cfg.limits.max_acceleration, kin, diam,
                                   cfg.task_file or package_path("config", "tasks", "peg_in_hole.py"),
                                   gripper_speed=cfg.gripper_speed, t0=window[0], t1=window[1],
                                   period_s=cfg.period_s)
    except (EtaslError, ValueError, OSError) as e:
        return {"lb_blended_s": None, "lb_blended_unmeasured": f"{type(e).__name__}: {e}"}
    lb = res.get("lb_blended_s")
    out = {"lb_blended_s": lb, "lb_blended_ratio": (makespan / lb if lb and makespan is not None else None),
           "lb_blended_assumptions": list(LB_BLENDED_ASSUMPTIONS),
           "lb_blended_pieces": {k: res[k] for k in ("motion_s", "spans", "lb_blended_contact_caps", "topp_sd_max",
                                                     "topp_grid_stride", "topp_sd_ends", "topp_end_allowance_s") if k in res}}
    if lb is None:
        out["lb_blended_unmeasured"] = res.get("lb_blended_unmeasured", "not computed")
    return out


def _cycle_figures(cfg: RecorderConfig, t, q, g, ev, st, diam: dict, makespan, unmeasured: dict) -> dict:
    """The cycle-time keys (blended bound, time breakdown) over the makespan; a missing bound's reason goes
    into ``unmeasured``. The makespan ends with the outcome on the sequence's state topic (its last state)."""
    t_stop = st[-1][0] if st else (float(t[-1]) if len(t) else 0.0)
    window = (t_stop - makespan, t_stop) if makespan is not None else (None, None)
    out = _blended(cfg, t, q, g, ev, diam, makespan, window)
    if out.get("lb_blended_s") is None:
        unmeasured["lb_blended_s"] = out.get("lb_blended_unmeasured", "not computed")
    out.pop("lb_blended_unmeasured", None)
    timed = makespan is not None and bool(g)
    out["time_breakdown_s"] = time_breakdown(g, t_stop - makespan, t_stop, st) if timed else None
    out["time_by_stage_s"] = stage_times(g, t_stop - makespan, t_stop) if timed else None
    return out


class RunRecorder:
    """Samples of one run, fed by the report node's subscribers (see the module docstring)."""

    def __init__(self, cfg: RecorderConfig):
        self.cfg = cfg
        self._lock = threading.Lock()
        self._idx: dict[str, int] = {}
        self.js_t: list[float] = []
        self.js_q: list[list[float]] = []
        self.js_v: list[list[float]] = []
        self.ee_t: list[float] = []
        self.ee_p: list[list[float]] = []
        self.w_t: list[float] = []
        self.w: list[list[float]] = []
        self.groups: list[tuple[float, str]] = []
        self.events: list[tuple[float, str]] = []
        self.states: list[tuple[float, str]] = []
        self.switches = SwitchLatencies()
        self.scene: dict = {}
        self.injected: list = []
        self.pose_status: dict = {}
        self.result: dict = {}
        self.done = threading.Event()

    # -- messages -------------------------------------------------------------------------------
    def on_joint_state(self, t: float, names: Sequence[str], position: Sequence[float],
                       velocity: Sequence[float]) -> None:
        """A ``/joint_states`` sample at ROS time ``t`` [s]; samples without every arm joint are ignored."""
        joints = self.cfg.joints
        if not self._idx:
            if not all(j in names for j in joints):
                return
            self._idx.update({j: list(names).index(j) for j in joints})
        idx = self._idx
        if len(names) <= max(idx.values()) or names[idx[joints[0]]] != joints[0]:
            return
        q = [position[idx[j]] for j in joints]
        v = [velocity[idx[j]] for j in joints] if len(velocity) == len(names) else [np.nan] * len(joints)
        with self._lock:
            self.js_t.append(t)
            self.js_q.append(q)
            self.js_v.append(v)

    def on_active_groups(self, t: float, data: str) -> None:
        cur = " ".join(_group_name(g) for g in data.split() if g != "global")
        with self._lock:
            self.groups.append((t, cur))
            self.switches.groups(t, cur)

    def on_event(self, t: float, data: str) -> None:
        with self._lock:
            self.events.append((t, data))
            self.switches.event(t, data)

    def on_ee_position(self, t: float, xyz: Sequence[float]) -> None:
        with self._lock:
            self.ee_t.append(t)
            self.ee_p.append(list(xyz))

    def on_wrench(self, t: float, wrench: Sequence[float]) -> None:
        """A wrench (fx, fy, fz [N], tx, ty, tz [N m]) at time ``t`` [s]."""
        with self._lock:
            self.w_t.append(t)
            self.w.append(list(wrench))

    def on_scene_state(self, data: str) -> None:
        d = _json_dict(data)
        if d is not None:
            with self._lock:
                self.scene.update(d)

    def on_sequence_state(self, t: float, data: str) -> None:
        with self._lock:
            self.states.append((t, data))
            self.switches.state(t, data)

    def on_injected(self, data: str) -> None:
        try:
            v = json.loads(data)
        except ValueError:
            v = [data]
        with self._lock:
            self.injected[:] = v if isinstance(v, list) else [v]

    def on_pose_status(self, data: str) -> None:
        d = _json_dict(data)
        if d is not None:
            with self._lock:
                self.pose_status.update(d)

    def on_result(self, data: str) -> None:
        d = _json_dict(data)
        with self._lock:
            self.result.update(d if d is not None else {"outcome": "aborted", "reason": "unreadable sequence result"})
        self.done.set()

    # -- figures ----------------------------------------------------------------------------------
    def final_speed(self) -> float:
        """max |qdot| [rad/s] over the last final window of joint samples (nan: none)."""
        with self._lock:
            if not self.js_t:
                return float("nan")
            t_last, k = self.js_t[-1], len(self.js_t) - 1
            while k > 0 and self.js_t[k - 1] >= t_last - self.cfg.final_window_s:
                k -= 1
            v = np.abs(np.array(self.js_v[k:], float))
            if np.all(np.isnan(v)) and len(self.js_t) - k >= 2:
                q = np.array(self.js_q[max(k - 1, 0):], float)
                tt = np.array(self.js_t[max(k - 1, 0):], float)
                dt = np.maximum(np.diff(tt), 1e-6)
                v = np.abs(np.diff(q, axis=0) / dt[:, None])
        return float(np.nanmax(v)) if v.size and not np.all(np.isnan(v)) else float("nan")

    def stopped(self) -> bool:
        return self.final_speed() <= self.cfg.stopped_speed

    def _snapshot(self) -> dict:
        """Copies of what was recorded (under the lock)."""
        nj = len(self.cfg.joints)
        with self._lock:
            return dict(
                t=np.array(self.js_t), q=np.array(self.js_q) if self.js_q else np.zeros((0, nj)),
                v=np.array(self.js_v) if self.js_v else np.zeros((0, nj)),
                g=list(self.groups), st=list(self.states), ev=list(self.events),
                wt=np.array(self.w_t), wa=np.array(self.w) if self.w else np.zeros((0, 6)),
                et=np.array(self.ee_t), ep=np.array(self.ee_p) if self.ee_p else np.zeros((0, 3)),
                sw=self.switches.summary(), scene=dict(self.scene), result=dict(self.result),
                inj=list(self.injected), pose_status=dict(self.pose_status))

    @staticmethod
    def _peg_rows(result: dict, scene: dict, g: list, wt: np.ndarray, wa: np.ndarray, t_end: float) -> list[dict]:
        """One row per peg: the scene's judgement (inserted, errors), the sequence's time/retries, max force."""
        spegs = scene.get("pegs") or {}
        pegs = []
        for p in result.get("pegs", []):
            i = p["peg"]
            sp = spegs.get(f"peg_{i}", {})
            fmax = 0.0
            for a, b in insert_spans(g, t_end, peg=i):
                sel = (wt >= a) & (wt <= b)
                if np.any(sel):
                    fmax = max(fmax, float(np.linalg.norm(wa[sel, :3], axis=1).max()))
            lat_e, de = sp.get("lateral_error_at_entry_m"), sp.get("depth_error_m")
            inserted = bool(sp.get("passed")) if sp else p.get("state") == "placed"
            pegs.append({"peg": i, "inserted": inserted, "time_s": p.get("time_s"),
                         "lateral_error_mm": None if lat_e is None else lat_e * 1e3,
                         "depth_error_mm": None if de is None else de * 1e3, "max_force_n": fmax,
                         "retries": p.get("retries"), "scene_state": sp.get("state")})
        return pegs

    def build(self, ctl: Optional[dict], ctl_err: str, robot: Optional[dict], robot_err: str,
              rt_policies: dict, outcome_default: str = "incomplete", t_end: Optional[float] = None,
              **extra: Any) -> tuple[dict, Samples]:
        """The report dict and the plot samples of what was recorded.

        ``t_end``: ROS time [s] of the report (the run's end); joint samples that stopped more than
        ``final_max_gap_s`` before it leave ``final_joint_speed_max`` and ``robot_stopped`` null (unmeasured,
        with the reason). None: the last sample is the end.

        The outcome is cross-checked against the scene's per-peg judgement (:func:`judged_outcome`).

        Args:
            ctl: the control node's loop report (None: not available, ``ctl_err`` says why).
            robot: the robot side's counters (None: not available, ``robot_err`` says why).
            rt_policies: real-time policies read back (``{name: {policy, priority, ...}}``).
            outcome_default: the outcome when the sequence published no result.
            extra: more report keys (e.g. ``netft_counters``), kept as given.
        """
        cfg, lim = self.cfg, self.cfg.limits
        d = self._snapshot()
        t, q, v, g, st, ev = d["t"], d["q"], d["v"], d["g"], d["st"], d["ev"]
        wt, wa, et, ep, scene, result = d["wt"], d["wa"], d["et"], d["ep"], d["scene"], d["result"]
        if len(v) and np.all(np.isnan(v)) and len(t) > 1:
            v = np.gradient(q, t, axis=0)
        segs = motion_segments(g, t, q)
        diam, diam_src = peg_diameters(scene)
        strokes = gripper_strokes(st, diam)
        lb = path_lower_bound(segs, lim.max_velocity, lim.max_acceleration, strokes, cfg.gripper_speed) \
            if segs else None
        spegs = scene.get("pegs") or {}
        pegs = self._peg_rows(result, scene, g, wt, wa, float(t[-1]) if len(t) else 0.0)
        t0 = g[0][0] if g else (t[0] if len(t) else 0.0)
        hw = (ctl or {}).get("hw_counters")
        v_final = self.final_speed()
        stopped: Optional[bool] = bool(v_final <= cfg.stopped_speed)
        host = count_limit_violations(t, q, v, lim.min_position, lim.max_position, lim.max_velocity,
                                      lim.max_acceleration, cfg.limit_tolerance, cfg.period_s)
        head = headline_figures(cfg.harness, ctl, ctl_err, robot, robot_err, host, "no /joint_states received",
                                rt_policies=rt_policies)
        unmeasured = dict(head["unmeasured"])
        gap = float(t_end) - float(t[-1]) if t_end is not None and len(t) else None
        if gap is not None and gap > cfg.final_max_gap_s:
            v_final, stopped = None, None
            unmeasured["final_joint_speed_max"] = (
                f"no /joint_states for the last {gap:.1f} s of the run (the host publishes none while the robot is "
                f"lost): the robot's final speed is not measured here; the robot side judges "
                f"(robot_limit_violations)")
        makespan = _makespan(result, t, unmeasured)
        if lb is None:
            unmeasured["lower_bound_s"] = "no motion segment recorded (no active_groups with a motion group)"
        cycle = _cycle_figures(cfg, t, q, g, ev, st, diam, makespan, unmeasured)
        comp = {"p50": (ctl or {}).get("compute_p50_ms"), "p99": (ctl or {}).get("compute_p99_ms"),
                "max": (ctl or {}).get("compute_max_ms")}
        if ctl is None:
            unmeasured["cycle_compute_ms"] = f"control report unavailable: {ctl_err}"
        verdict = judged_outcome(result, pegs, bool(spegs), outcome_default)
        rep = build_report(
            pegs, makespan_s=makespan, lower_bound_s=lb, **head["figures"],
            cycle_compute_ms=comp, switch_latency_ms=d["sw"], **verdict,
            unmeasured=unmeasured, not_applicable=head["not_applicable"], sources=head["sources"],
            harness=f"ROS launch ({cfg.harness})", peg_set=scene.get("peg_set"), control_loop=ctl,
            lb_segments=len(segs), lb_assumptions=list(ASSUMPTIONS), **cycle,
            lb_gripper_strokes={"strokes_counts": strokes, "speed_rsp": cfg.gripper_speed, "diameters": diam_src},
            events=[[a - (g[0][0] if g else 0.0), b] for a, b in ev],
            final_joint_speed_max=v_final, robot_stopped=stopped,
            faults_injected=d["inj"], input_faults=list(result.get("input_faults", []) or []),
            camera_faults=list(scene.get("camera_faults", []) or []),
            # who judged contact (the scene's world) and, for the engine, its real-time figures
            world=scene.get("world", "rules"), engine_version=scene.get("engine_version"),
            physics=scene.get("physics"),
            physics_late_steps=(scene.get("physics") or {}).get("physics_late_steps"),
            missing_pegs=sorted(int(k[4:]) for k, p in spegs.items() if (p or {}).get("state") == "missing"),
            pose_republisher=d["pose_status"], rsi_counters=dict(hw) if isinstance(hw, dict) else None,
            rsi_robot_counters=robot,
            # wall time of each late/missed RSI reply relative to the first motion (ROS time is
            # wall time when paced; free-running runs have no RSI)
            rsi_late_events=[[float(e[0]) - t0, e[1]] + [None if x is None else float(x) * 1e3 for x in e[2:]]
                             for e in (ctl or {}).get("hw_late_log", [])], **extra)
        return rep, self._samples(d, t, q, v, t0)

    def _samples(self, d: dict, t: np.ndarray, q: np.ndarray, v: np.ndarray, t0: float) -> Samples:
        lim, g, wt, wa, et, ep = self.cfg.limits, d["g"], d["wt"], d["wa"], d["et"], d["ep"]
        samples = Samples(t=t - t0 if len(t) else t, q=q if len(q) else None, qdot=v if len(v) else None,
                          joint_names=list(self.cfg.joints), vmax=lim.max_velocity, amax=lim.max_acceleration,
                          tip=ep if len(ep) else None, wrench_t=wt - t0 if len(wt) else None,
                          wrench=wa if len(wa) else None, groups=[(a - t0, b) for a, b in g],
                          period_s=self.cfg.period_s)
        if samples.tip is not None and len(et) and len(t):
            samples.tip = np.column_stack([np.interp(t, et, ep[:, k]) for k in range(3)])
        return samples


def _makespan(result: dict, t: np.ndarray, unmeasured: dict) -> Optional[float]:
    """The sequence's makespan (null with the reason in ``unmeasured`` when nothing was timed)."""
    if "makespan_s" in result:
        makespan = result["makespan_s"]
        if makespan is None:       # the sequence ended before it started: nothing was timed
            unmeasured["makespan_s"] = f"the sequence did not start: {result.get('reason') or 'no reason given'}"
        return makespan
    makespan = float(t[-1] - t[0]) if len(t) > 1 else None
    if makespan is None:
        unmeasured["makespan_s"] = "no sequence result and fewer than two /joint_states samples"
    return makespan


def judged_outcome(result: dict, pegs: list[dict], scene_seen: bool, outcome_default: str = "incomplete") -> dict:
    """The report's ``outcome``/``reason`` cross-checked against the world's per-peg judgement.

    A ``succeeded`` with fewer pegs inserted (the scene's count) than the sequence was asked for is
    refused: ``aborted``, the reason naming the count and each peg's scene state; without any scene
    state nobody judged the pegs, so it is not a success either when the sequence had a judge
    (``judged``). Keys: ``outcome``, ``reason``, ``sequence_outcome`` (what the sequence said),
    ``pegs_asked``, ``judge``.
    """
    said = result.get("outcome", outcome_default)
    reason = result.get("reason", "")
    # pegs asked: the sequence's own figure; older results: its pegs list; no result at all: nobody knows
    asked = result.get("pegs_asked", len(result["pegs"]) if isinstance(result.get("pegs"), list) else None)
    n_in = sum(1 for p in pegs if p["inserted"])
    judge = "scene_simulator state" if scene_seen else "none (no scene state: the sequence's own steps)"
    outcome = said
    if said == "succeeded" and scene_seen and (asked is None or n_in < asked):
        states = ", ".join(f"peg_{p['peg']}: {p.get('scene_state')}" for p in pegs if not p["inserted"])
        outcome, reason = "aborted", (f"run_report: the sequence said succeeded but the scene counts {n_in} of "
                                      f"{asked} pegs inserted ({states or 'pegs missing from the result'})")
    elif said == "succeeded" and not scene_seen and result.get("judged"):
        outcome, reason = "aborted", "run_report: the sequence said succeeded but no scene state was received"
    return {"outcome": outcome, "reason": reason, "sequence_outcome": said, "pegs_asked": asked, "judge": judge}


def peg_table(rep: dict) -> list[str]:
    """The console table of the report's pegs: inserted, time, lateral/depth error, max force, retries."""
    def f(v, spec):
        return "-" if v is None else format(v, spec)
    lines = [f"{'peg':>3} {'inserted':>8} {'time s':>7} {'lateral mm':>10} {'depth mm':>9} {'max N':>7} "
             f"{'retries':>7}  scene"]
    for p in rep.get("pegs", []):
        lines.append(f"{p.get('peg'):>3} {'yes' if p.get('inserted') else 'NO':>8} {f(p.get('time_s'), '.2f'):>7} "
                     f"{f(p.get('lateral_error_mm'), '.4f'):>10} {f(p.get('depth_error_mm'), '.4f'):>9} "
                     f"{f(p.get('max_force_n'), '.1f'):>7} {f(p.get('retries'), 'd'):>7}  "
                     f"{p.get('scene_state') or '-'}")
    lines.append(f"{rep.get('outcome')}: {rep.get('inserted')} of {rep.get('pegs_asked')} pegs inserted"
                 + (f" ({rep['reason']})" if rep.get("reason") else ""))
    return lines


def summary_line(rep: dict) -> dict[str, Any]:
    """The JSON line the report node prints after writing."""
    return {k: rep.get(k) for k in ("outcome", "inserted", "pegs_asked", "robot_limit_violations", "limit_violations",
                                     "makespan_s", "lower_bound_s", "lb_ratio", "unmeasured")}
