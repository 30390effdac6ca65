"""Mate -> geometric3 constraint mapping and the DOF analysis per component pair.

Mapping (:func:`mate_call`): each mate becomes one geometric3 function call
with the entities in the function's order (point < line < plane; the curved
entity of a tangent second), the alignment resolved to ALIGNED/ANTI_ALIGNED
(CLOSEST is decided from the assembled state, not at run time), the side of
distance/tangent offsets from the flipped state, and the distance/angle value.

DOF analysis (:func:`analyse`): for every component pair the rows of all
their mates are built in a TaskContext whose 6 feature variables are the pose
of the second (moving) part (translation, then small rotations about the
assembly axes); the Jacobian rank at the assembled pose is the DOF removed,
6 - rank the DOF left. A mate is *redundant* where its rows add less rank
than their own; *conflicting* mates are the ones whose rows cannot all be
zero at once (Gauss-Newton from the assembled pose leaves a residual).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import casadi as ca
import numpy as np

from ... import geometric3 as g3
from ...expressions import Frame, Vector, constant, rot_x, rot_y, rot_z, vector
from ...task.context import TaskContext
from ..model.geometry import ResolvedMate, check_assembly, resolve_mate
from ..model.assembly import Assembly, Mate

__all__ = ["MateCall", "mate_call", "PairReport", "DofReport", "analyse", "format_report"]

#: residual above which a mate is not satisfied [m or rad]
RESIDUAL_TOL = 1e-6


@dataclasses.dataclass
class MateCall:
    """One geometric3 call for a mate.

    Attributes:
        function: geometric3 function name.
        points: geometric3 argument -> entity index (0/1 of the mate) whose point it is.
        dirs: geometric3 argument -> (entity index, sign) whose direction it is.
        values: other keyword arguments (alignment/side codes, r, distance, angle).
        dof: DOF removed according to geometric3's table.
    """

    function: str
    points: dict[str, int]
    dirs: dict[str, tuple[int, float]]
    values: dict[str, Any]
    dof: int


def _code(s: float) -> int:
    return g3.ALIGNED if s > 0 else g3.ANTI_ALIGNED


def _alignment_and_side(fn: str, s: float, side: int) -> dict[str, int]:
    """The ``alignment`` (from the resolved sign ``s``) and ``side`` arguments, those that geometric3's
    ``fn`` takes, in that order."""
    names = [a.name for a in g3.MATES[fn].args]
    out = {}
    if "alignment" in names:
        out["alignment"] = _code(s)
    if "side" in names:
        out["side"] = side
    return out


def mate_call(mate: Mate) -> MateCall:
    """The geometric3 function and arguments of ``mate`` (see module doc)."""
    rm: ResolvedMate = resolve_mate(mate)
    ia, ib, ka, kb, t = rm.ia, rm.ib, rm.kind_a, rm.kind_b, mate.type
    pts: dict[str, int] = {}
    drs: dict[str, tuple[int, float]] = {}
    vals: dict[str, Any] = {}

    def ent(role: str, idx: int, kind: str, sign: float = 1.0) -> None:
        pts[f"point_{role}"] = idx
        if kind in ("line", "plane", "cylinder"):
            drs[f"dir_{role}"] = (idx, sign)

    side = _code(rm.sigma)
    if t in ("coincident", "concentric"):
        if (ka, kb) == ("point", "point"):
            fn = "Coincident_point_point"
        elif t == "concentric" and (ka, kb) == ("line", "line"):
            fn = "Concentric"
            vals["alignment"] = _code(rm.s)
        else:
            fn = f"Coincident_{ka}_{kb}"
            if (ka, kb) in (("line", "line"), ("plane", "plane")):
                vals["alignment"] = _code(rm.s)
        ent("a", ia, ka)
        ent("b", ib, kb)
    elif t in ("parallel", "perpendicular"):
        fn = f"{t.capitalize()}_{ka}_{kb}"
        ent("a", ia, ka)
        ent("b", ib, kb)
        if "alignment" in [a.name for a in g3.MATES[fn].args]:
            vals["alignment"] = _code(rm.s)
    elif t == "distance":
        fn = f"Distance_{ka}_{kb}"
        ent("a", ia, ka)
        ent("b", ib, kb)
        vals["distance"] = rm.value
        vals.update(_alignment_and_side(fn, rm.s, side))
    elif t == "angle":
        fn = f"Angle_{ka}_{kb}"
        ent("a", ia, ka)
        # alignment of an angle mate: measure the angle to s * dir_b
        ent("b", ib, kb, 1.0 if (ka, kb) == ("line", "plane") else rm.s)
        vals["angle"] = rm.value
    else:  # tangent
        fn = f"Tangent_{ka}_{kb}"
        ent("a", ia, ka)
        if kb == "sphere":
            vals["center"] = None
            pts["center"] = ib
        else:
            ent("b", ib, kb)
        vals["r"] = rm.radius
        vals.update(_alignment_and_side(fn, rm.s, side))
    vals.pop("center", None)
    return MateCall(fn, pts, drs, vals, g3.MATES[fn].dof)


def apply_mate_call(ctx: TaskContext, call: MateCall, name: str, points: list[Vector], dirs: list[Vector],
                    **common: Any) -> Any:
    """Call geometric3 for ``call`` with the entities' world expressions ``points[i]``, ``dirs[i]``."""
    kw: dict[str, Any] = dict(context=ctx, name=name, **common)
    for arg, i in call.points.items():
        kw[arg] = points[i]
    for arg, (i, s) in call.dirs.items():
        kw[arg] = dirs[i] if s > 0 else dirs[i] * -1.0
    kw.update(call.values)
    return getattr(g3, call.function)(**kw)


# ------------------------------------------------------------------------------ DOF analysis
@dataclasses.dataclass
class MateDof:
    name: str
    type: str
    function: str
    rows: int
    rank: int            #: rank of the mate alone
    unique: int          #: rank lost when only this mate is removed
    table_dof: int       #: geometric3 table value
    residual: float      #: max |row| at the assembled pose


@dataclasses.dataclass
class PairReport:
    """DOF of one component pair (``moving`` relative to ``reference``)."""

    reference: str
    moving: str
    removed: int
    left: int
    free_motions: list[str]
    mates: list[MateDof]
    redundant: int
    conflicting: list[str]
    residual_after_fit: float
    fit_pose: np.ndarray | None = None   #: T_asm_moving of the best fit (differs from the CAD pose on conflicts)

    @property
    def over_constrained(self) -> bool:
        return self.redundant > 0


@dataclasses.dataclass
class DofReport:
    assembly: str
    pairs: list[PairReport]
    unsatisfied: list[str]


def _pose_expr(x: list, T0: np.ndarray) -> Frame:
    """Pose of a part displaced by x = (dx, dy, dz, wx, wy, wz) from T0 (rotation about its origin)."""
    R = rot_x(x[3]) * rot_y(x[4]) * rot_z(x[5])
    R0 = constant(np.asarray(T0[:3, :3]))
    p = vector(x[0] + float(T0[0, 3]), x[1] + float(T0[1, 3]), x[2] + float(T0[2, 3]))
    return Frame(R * R0, p)


def _displaced(T0: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Numeric counterpart of :func:`_pose_expr`."""
    def r(axis: int, a: float) -> np.ndarray:
        c, s = np.cos(a), np.sin(a)
        i, j = [k for k in range(3) if k != axis]
        R = np.eye(3)
        R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
        if axis == 1:
            R = R.T
        return R
    T = np.eye(4)
    T[:3, :3] = r(0, x[3]) @ r(1, x[4]) @ r(2, x[5]) @ T0[:3, :3]
    T[:3, 3] = T0[:3, 3] + x[:3]
    return T


def _rank(J: np.ndarray) -> int:
    if J.size == 0:
        return 0
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > 1e-8 * max(1.0, s[0])))


_MOTIONS = ("translation x", "translation y", "translation z", "rotation x", "rotation y", "rotation z")


def _free_motions(J: np.ndarray) -> list[str]:
    """Names of the free motions (null space of J), as the dominant axis of each null vector."""
    if J.size == 0:
        return list(_MOTIONS)
    _, s, vt = np.linalg.svd(J)
    r = int(np.sum(s > 1e-8 * max(1.0, s[0]))) if s.size else 0
    out = []
    for v in vt[r:]:
        v = v / np.max(np.abs(v))
        parts = [f"{_MOTIONS[i]}" for i in np.nonzero(np.abs(v) > 0.2)[0]]
        out.append(" + ".join(parts))
    return out


def _pair_rows(asm: Assembly, ref: str, mov: str, mates: list[Mate]) -> tuple[TaskContext, list[range], list[str]]:
    ctx = TaskContext([], name=f"dof_{ref}_{mov}")
    displacement = [ctx.feature_variable(f"x{i}") for i in range(6)]
    T_mov = _pose_expr(displacement, asm.components[mov].T_asm_comp)
    ranges, fns = [], []
    for mate in mates:
        call = mate_call(mate)
        pts, drs = [], []
        for ent in mate.entities:
            if ent.component == mov:
                pc, dc = ent.in_component(asm.components[mov].T_asm_comp)
                pts.append(T_mov * vector(*pc))
                drs.append(T_mov.rot * vector(*dc))
            else:
                pts.append(vector(*ent.point))
                drs.append(vector(*ent.direction))
        res = apply_mate_call(ctx, call, mate.name, pts, drs, priority=2)
        ranges.append(res.rows)
        fns.append(call.function)
    return ctx, ranges, fns


def rows_latched_at_zero(ctx: TaskContext) -> tuple[ca.SX, ca.SX]:
    """(feature symbols x, row values) of a feature-only context, its latches fixed at x = 0.

    geometric3 latches some parameters when a group starts; in an analysis about the
    assembled (or CAD) pose, x = 0, their values there are substituted.
    """
    xs = ca.vertcat(*[f.sym for f in ctx.features])
    vals = ca.vertcat(*[r.value for r in ctx.rows])
    if ctx.latches:
        lsym = ca.vertcat(*[l.sym for l in ctx.latches])
        lexp = ca.vertcat(*[l.expr for l in ctx.latches])
        lval = np.array(ca.Function("l", [xs], [lexp])(np.zeros(xs.numel())), dtype=float).ravel()
        lval = np.array([(1.0 if v >= 0 else -1.0) if l.mode == "sign" else v for v, l in zip(lval, ctx.latches)])
        vals = ca.substitute(vals, lsym, ca.DM(lval))
    return xs, vals


def analyse(asm: Assembly) -> DofReport:
    """DOF report of every component pair of ``asm`` (see module doc)."""
    pairs = []
    for ref, mov in asm.pairs():
        if asm.components[mov].fixed and not asm.components[ref].fixed:
            ref, mov = mov, ref
        mates = asm.mates_between(ref, mov)
        ctx, ranges, fns = _pair_rows(asm, ref, mov, mates)
        xs, vals = rows_latched_at_zero(ctx)
        jac = ca.jacobian(vals, xs)
        fun = ca.Function("f", [xs], [vals, jac])
        rows0, J0 = (np.array(a, dtype=float) for a in fun(np.zeros(6)))
        rows0 = rows0.ravel()
        rank = _rank(J0)
        mds = []
        for mate, rg, fn in zip(mates, ranges, fns):
            idx = list(rg)
            others = [i for i in range(J0.shape[0]) if i not in idx]
            own = _rank(J0[idx])
            uniq = rank - _rank(J0[others])
            mds.append(MateDof(mate.name, mate.type, fn, len(idx), own, uniq, g3.MATES[fn].dof,
                               float(np.max(np.abs(rows0[idx]))) if idx else 0.0))
        # joint satisfiability: Gauss-Newton on all rows from the assembled pose
        displacement = np.zeros(6)
        for _ in range(30):
            rows, J = (np.array(a, dtype=float) for a in fun(displacement))
            rows = rows.ravel()
            if np.max(np.abs(rows)) < 1e-12:
                break
            step = np.linalg.lstsq(J, -rows, rcond=1e-10)[0]
            displacement += step
            if np.linalg.norm(step) < 1e-14:
                break
        rows, _ = (np.array(a, dtype=float) for a in fun(displacement))
        rows = rows.ravel()
        fit = float(np.max(np.abs(rows))) if rows.size else 0.0
        conflicting = []
        if fit > RESIDUAL_TOL:
            for mate, rg in zip(mates, ranges):
                if rg and float(np.max(np.abs(rows[list(rg)]))) > RESIDUAL_TOL:
                    conflicting.append(mate.name)
        redundant = sum(md.rank for md in mds) - rank
        pairs.append(PairReport(ref, mov, rank, 6 - rank, _free_motions(J0), mds, redundant, conflicting, fit,
                                _displaced(asm.components[mov].T_asm_comp, displacement)))
    errs = check_assembly(asm, {name: comp.T_asm_comp for name, comp in asm.components.items()})
    unsat = [k for k, (lin, ang) in errs.items() if lin > 1e-6 or ang > 1e-6]
    return DofReport(asm.name, pairs, unsat)


def format_report(rep: DofReport) -> str:
    """The human-readable DOF report (one block per component pair)."""
    out = [f"DOF report of assembly '{rep.assembly}'"]
    for pair in rep.pairs:
        out.append(f"  {pair.reference} -> {pair.moving}: DOF removed {pair.removed}, DOF left {pair.left}"
                   + (f" ({'; '.join(pair.free_motions)})" if pair.left else ""))
        for md in pair.mates:
            out.append(f"    {md.name}: {md.type} -> {md.function}, removes {md.rank} (table {md.table_dof})"
                       + (f", {md.rank - md.unique} of them shared with other mates" if md.unique < md.rank else ""))
        if pair.redundant:
            out.append(f"    over-constrained: {pair.redundant} redundant constraint(s) "
                       f"(sum of the mates' DOF {sum(md.rank for md in pair.mates)} > {pair.removed}); all mates are soft "
                       "(priority 2), so tolerance conflicts are solved in least squares")
        if pair.conflicting:
            out.append(f"    conflicting: {', '.join(pair.conflicting)} cannot hold together "
                       f"(best fit leaves {pair.residual_after_fit:.3g}); soft priorities keep the task solvable")
    if rep.unsatisfied:
        out.append(f"  not satisfied by the CAD poses: {', '.join(rep.unsatisfied)}")
    return "\n".join(out)
