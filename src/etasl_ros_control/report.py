"""Run report of the peg-in-hole application: ``<report_dir>/<time>/report.json`` + PNG plots.

Keys of ``report.json`` (units in the names; ``null`` where unknown):

* ``pegs``: list, per peg ``{peg, inserted (bool), time_s, lateral_error_mm,
  depth_error_mm, max_force_n, retries}`` (+ optional extra fields); errors
  as defined in :mod:`etasl_ros_control.devices.peg_geometry`.
* ``inserted``: number of inserted pegs; ``outcome``: succeeded | aborted |
  preempted; ``reason``: abort reason ('' on success).
* ``makespan_s``, ``lower_bound_s`` (joint-limit lower bound of the same path,
  :mod:`etasl_ros_control.sequence.lower_bound`), ``lb_ratio``.
* ``limit_violations``, ``saturation_events``, ``late_rsi_replies``.
* ``cycle_compute_ms``: ``{p50, p99, max}``; ``switch_latency_ms``: ``{p50, max, n}``.
* Fault keys (added by ``nodes/run_report.py``, see there): ``final_joint_speed_max`` [rad/s],
  ``robot_stopped``, ``faults_injected``, ``input_faults``, ``camera_faults``, ``missing_pegs``,
  ``pose_republisher``, ``rsi_counters``.
* ``plots``: file names of the PNGs written next to the JSON:
  ``joints.png`` (positions, velocities, accelerations against the limits,
  thesis Figs. 6.4-6.6), ``path.png`` (gripper Cartesian path, Fig. 6.7),
  ``forces.png`` (forces during insertion, Fig. 6.13), ``timeline.png``
  (active groups).

Matplotlib runs with the Agg backend (no display needed).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import os
import shutil
from typing import Any, Optional, Sequence

import numpy as np

__all__ = ["REQUIRED_KEYS", "PEG_KEYS", "Samples", "build_report", "validate_report", "write_report"]

REQUIRED_KEYS = ("pegs", "makespan_s", "lower_bound_s", "limit_violations", "saturation_events",
                 "late_rsi_replies", "cycle_compute_ms", "switch_latency_ms")
PEG_KEYS = ("inserted", "time_s", "lateral_error_mm", "depth_error_mm", "max_force_n", "retries")


@dataclasses.dataclass
class Samples:
    """Time series of a run (all optional but ``t``).

    Attributes:
        t: sample times [s] (N).
        q: joint positions [rad] (N x nj); qdot: joint velocities [rad/s] (N x nj).
        joint_names: nj names.
        vmax, amax: joint velocity [rad/s] / acceleration [rad/s^2] limits (nj).
        qmin, qmax: position limits [rad] (nj).
        tip: gripper (peg tip) positions in the base frame [m] (N x 3).
        wrench_t, wrench: wrench sample times [s] and values (M x 6) [N, N m].
        groups: (t [s], space-separated active groups) on each change.
    """

    t: np.ndarray
    q: Optional[np.ndarray] = None
    qdot: Optional[np.ndarray] = None
    joint_names: Sequence[str] = ()
    vmax: Optional[np.ndarray] = None
    amax: Optional[np.ndarray] = None
    qmin: Optional[np.ndarray] = None
    qmax: Optional[np.ndarray] = None
    tip: Optional[np.ndarray] = None
    wrench_t: Optional[np.ndarray] = None
    wrench: Optional[np.ndarray] = None
    groups: Sequence[tuple[float, str]] = ()


def _clean(x: Any) -> Any:
    """JSON-safe copy: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    return x


def build_report(pegs: Sequence[dict], makespan_s: float, lower_bound_s: float | None = None,
                 limit_violations: int = 0, saturation_events: int = 0, late_rsi_replies: int = 0,
                 cycle_compute_ms: dict | None = None, switch_latency_ms: dict | None = None,
                 outcome: str = "succeeded", reason: str = "", **extra: Any) -> dict:
    """Assemble the report dict (see the module docstring); extra keys are kept."""
    out_pegs = []
    for i, p in enumerate(pegs, start=1):
        d = {"peg": p.get("peg", i)}
        for k in PEG_KEYS:
            d[k] = p.get(k)
        d["inserted"] = bool(d["inserted"])
        d["retries"] = int(d["retries"] or 0)
        d.update({k: v for k, v in p.items() if k not in d})
        out_pegs.append(d)
    rep = {
        "outcome": outcome, "reason": reason,
        "pegs": out_pegs, "inserted": sum(1 for p in out_pegs if p["inserted"]),
        "makespan_s": makespan_s, "lower_bound_s": lower_bound_s,
        "lb_ratio": (makespan_s / lower_bound_s) if lower_bound_s else None,
        "limit_violations": int(limit_violations), "saturation_events": int(saturation_events),
        "late_rsi_replies": int(late_rsi_replies),
        "cycle_compute_ms": dict(cycle_compute_ms or {"p50": None, "p99": None, "max": None}),
        "switch_latency_ms": dict(switch_latency_ms or {"p50": None, "max": None, "n": 0}),
    }
    rep.update(extra)
    return _clean(rep)


def validate_report(rep: dict) -> list[str]:
    """Problems of a report dict ([] when it has every key with the right types)."""
    errs = [f"missing key '{k}'" for k in REQUIRED_KEYS if k not in rep]
    for i, p in enumerate(rep.get("pegs", []) or []):
        for k in PEG_KEYS:
            if k not in p:
                errs.append(f"pegs[{i}]: missing '{k}'")
        if not isinstance(p.get("inserted"), bool):
            errs.append(f"pegs[{i}].inserted must be a JSON boolean")
    for k in ("limit_violations", "saturation_events", "late_rsi_replies"):
        if k in rep and not isinstance(rep[k], int):
            errs.append(f"'{k}' must be an integer")
    return errs


# --------------------------------------------------------------------------- plots
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _insert_spans(groups: Sequence[tuple[float, str]], t_end: float) -> list[tuple[float, float]]:
    spans, t0 = [], None
    for t, active in list(groups) + [(t_end, "")]:
        ins = any(g.startswith("insert_") or g.startswith("global.insert_") for g in active.split())
        if ins and t0 is None:
            t0 = t
        elif not ins and t0 is not None:
            spans.append((t0, t))
            t0 = None
    return spans


def plot_joints(s: Samples, path: str) -> None:
    """Positions, velocities, accelerations per joint against the limits (thesis Figs. 6.4-6.6)."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    nj = s.q.shape[1]
    names = list(s.joint_names) or [f"j{j + 1}" for j in range(nj)]
    qd = s.qdot if s.qdot is not None else np.gradient(s.q, s.t, axis=0)
    qdd = np.gradient(qd, s.t, axis=0) if len(s.t) > 2 else np.zeros_like(qd)
    for j in range(nj):
        c = f"C{j}"
        ax[0].plot(s.t, s.q[:, j], c, label=names[j])
        ax[1].plot(s.t, qd[:, j], c)
        ax[2].plot(s.t, qdd[:, j], c)
        if s.vmax is not None:
            ax[1].axhline(s.vmax[j], color=c, ls="--", lw=0.7)
            ax[1].axhline(-s.vmax[j], color=c, ls="--", lw=0.7)
        if s.amax is not None:
            ax[2].axhline(s.amax[j], color=c, ls="--", lw=0.7)
            ax[2].axhline(-s.amax[j], color=c, ls="--", lw=0.7)
    ax[0].set_ylabel("position [rad]")
    ax[1].set_ylabel("velocity [rad/s]")
    ax[2].set_ylabel("acceleration [rad/s$^2$]")
    ax[2].set_xlabel("time [s]")
    ax[0].legend(loc="upper right", ncol=nj, fontsize=7)
    ax[0].set_title("joints against their limits (dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_path(s: Samples, path: str) -> None:
    """Gripper (peg tip) path in the base frame: top view and side view (thesis Fig. 6.7)."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
    p = s.tip * 1e3
    ax[0].plot(p[:, 1], p[:, 0], lw=0.8)
    ax[0].set_xlabel("y [mm]")
    ax[0].set_ylabel("x [mm]")
    ax[0].set_title("top view")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[1].plot(s.t, p[:, 2], lw=0.8)
    ax[1].set_xlabel("time [s]")
    ax[1].set_ylabel("z [mm]")
    ax[1].set_title("height of the peg tip")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_forces(s: Samples, path: str) -> None:
    """Force components during the run, insertion periods shaded (thesis Fig. 6.13)."""
    plt = _plt()
    fig, ax = plt.subplots(1, 1, figsize=(10, 4))
    t_end = float(s.t[-1]) if len(s.t) else 0.0
    for a, b in _insert_spans(s.groups, t_end):
        ax.axvspan(a, b, color="0.9")
    w = s.wrench
    for k, lbl in enumerate(("Fx", "Fy", "Fz")):
        ax.plot(s.wrench_t, w[:, k], lw=0.8, label=lbl)
    ax.plot(s.wrench_t, np.linalg.norm(w[:, :3], axis=1), "k", lw=0.8, label="|F|")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force on the tool, sensor frame [N]")
    ax.set_title("forces (insertions shaded)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plot_timeline(s: Samples, path: str) -> None:
    """Which group is active when (one row per group)."""
    plt = _plt()
    t_end = float(s.t[-1]) if len(s.t) else (s.groups[-1][0] if s.groups else 0.0)
    spans: dict[str, list[tuple[float, float]]] = {}
    changes = list(s.groups)
    for k, (t, active) in enumerate(changes):
        t1 = changes[k + 1][0] if k + 1 < len(changes) else t_end
        for g in active.split():
            g = g[7:] if g.startswith("global.") else g
            spans.setdefault(g, []).append((t, max(t1 - t, 1e-3)))
    names = list(spans)
    fig, ax = plt.subplots(1, 1, figsize=(10, max(2.5, 0.22 * len(names) + 1)))
    for k, g in enumerate(names):
        ax.broken_barh(spans[g], (k - 0.4, 0.8), color=f"C{k % 10}")
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=6)
    ax.set_xlabel("time [s]")
    ax.set_title("active groups")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_report(report: dict, report_dir: str, samples: Samples | None = None,
                 stamp: str | None = None, latest: str | None = None) -> str:
    """Write ``<report_dir>/<stamp>/report.json`` and the plots the samples allow.

    Args:
        report: from :func:`build_report`.
        report_dir: parent folder (created).
        samples: time series for the plots (None: JSON only).
        stamp: folder name (default UTC time ``YYYYmmdd-HHMMSS``).
        latest: also copy the folder to ``<report_dir>/<latest>`` (e.g. ``sim-latest``).

    Returns:
        Path of the written report.json.
    """
    stamp = stamp or _dt.datetime.utcnow().strftime("%Y%m%d-%H%M%S-%f")[:-3]
    out = os.path.join(report_dir, stamp)
    os.makedirs(out, exist_ok=True)
    rep = dict(report)
    plots = []
    if samples is not None and len(samples.t) > 1:
        jobs = []
        if samples.q is not None:
            jobs.append(("joints.png", plot_joints))
        if samples.tip is not None:
            jobs.append(("path.png", plot_path))
        if samples.wrench is not None and samples.wrench_t is not None and len(samples.wrench_t):
            jobs.append(("forces.png", plot_forces))
        if samples.groups:
            jobs.append(("timeline.png", plot_timeline))
        for name, fn in jobs:
            try:
                fn(samples, os.path.join(out, name))
                plots.append(name)
            except Exception as e:  # a plot must never lose the report
                rep.setdefault("plot_errors", []).append(f"{name}: {type(e).__name__}: {e}")
    rep["plots"] = plots
    path = os.path.join(out, "report.json")
    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(_clean(rep), fh, indent=1)
    os.replace(tmp, path)
    if latest:
        dst = os.path.join(report_dir, latest)
        if os.path.isdir(dst):
            shutil.rmtree(dst)
        shutil.copytree(out, dst)
    return path
