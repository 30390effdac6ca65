"""An assembly order from the parts' contacts and shapes: liaison graph, removal directions, disassembly planning.

Following the disassembly-planning line of work the thesis cites (Agrawal et al.: interference
matrices; Mathew et al.: liaison graphs from CAD mates), an assembly is planned backwards: a
part can be inserted into the parts already placed when it could be *removed* from them along a
straight line. Per part and candidate direction r (assembly frame, unit):

* **contacts** (its mates with the parts present that are real contacts, ``Mate.contact``): a
  cylindrical (or conical) fit leaves only its axis (r parallel to it), a planar contact blocks the
  half-space behind its plane (r . n >= 0, n the contact normal pointing from the other part into
  this one). A relation without contact (coaxial bores aligned because a pin passes through both)
  fixes the final pose, never the direction: a leaf between two lugs is not held to the pin's axis
  before the pin is there;
* **shapes** (STEP, OCC): the part swept along r against every other part
  (:func:`.sweep_directions.sweep_hits`): the set of parts it would cross. Mate files without shapes
  use their box primitives when they have them, else contacts only.

r is free among a set of parts S when no contact in S excludes it and no part of S is crossed. The
order is searched over the states (parts placed, last part) from the base: a part may follow when it
touches a placed part and has a free direction among the placed parts plus itself; among the feasible
orders the one with the fewest re-orientations (the insertion direction changes from one part to the
next; the first is compared with a top-down insertion, -z) and grasp changes (the next part is of
another part type) is taken, ties by file order. Assemblies of more than :data:`EXACT_PARTS` parts
are planned greedily.

The base (fixed) part: ``--base NAME``, else the one the file names (side file ``base``, neutral
``fixed``), else the part with the most contacts, then the largest volume.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from ...exceptions import CadImportError
from ..model.assembly import Assembly, kind_in_mate

__all__ = ["AssemblyPlan", "plan_assembly", "apply_plan", "liaison_graph", "choose_base", "EXACT_PARTS"]

EXACT_PARTS = 12          #: up to this many parts every order is searched (states: 2^(n-1) n)
ANGLE_TOL = 1e-6          #: [-] |1 - r . a| below this: r along axis a
TOP_DOWN = np.array([0.0, 0.0, 1.0])   #: removal direction the first part is compared with (insertion -z)
_PRINCIPAL = {"x+": (1, 0, 0), "x-": (-1, 0, 0), "y+": (0, 1, 0), "y-": (0, -1, 0), "z+": (0, 0, 1),
              "z-": (0, 0, -1)}


@dataclasses.dataclass
class AssemblyPlan:
    """The order and directions of an assembly (assembly frame; removal = -insertion).

    Attributes:
        base: the fixed part; ``base_reason`` says why it was chosen.
        sequence: every part, the base first, in assembly order.
        removal: {part: unit removal direction used} (not the base); ``why``: {part: how it was found}.
        free: {part: every free removal direction when it is inserted, the used one first}.
        blocked_by: {part: the parts that block its removal direction in the complete assembly}.
        precedence: [(before, after)]: the base before every part, and p before q when q blocks p's direction.
        liaisons: {part: parts it touches}.
        reorientations, grasp_changes: of the sequence (the figures it was chosen by).
        notes: how each direction and the order were found, in words.
    """

    base: str
    base_reason: str
    sequence: list[str]
    removal: dict[str, np.ndarray]
    why: dict[str, str]
    free: dict[str, list[np.ndarray]]
    blocked_by: dict[str, list[str]]
    precedence: list[tuple[str, str]]
    liaisons: dict[str, set[str]]
    reorientations: int
    grasp_changes: int
    notes: list[str]


def _fmt(v: np.ndarray) -> list[float]:
    return [round(float(x), 6) + 0.0 for x in v]


def liaison_graph(asm: Assembly) -> dict[str, set[str]]:
    """{part: the parts it has a contact mate with} (relations without contact are not liaisons)."""
    graph: dict[str, set[str]] = {n: set() for n in asm.components}
    for m in asm.mates:
        a, b = m.components
        if a != b and m.contact:
            graph[a].add(b)
            graph[b].add(a)
    return graph


def _volume(asm: Assembly, name: str) -> float:
    """[m^3] of the part's B-rep, else of its primitives, else 0."""
    c = asm.components[name]
    if c.brep is not None:
        from OCP.BRepGProp import BRepGProp
        from OCP.GProp import GProp_GProps
        g = GProp_GProps()
        BRepGProp.VolumeProperties_s(c.brep.part.shape, g)
        return abs(g.Mass()) * 1e-9
    vol = 0.0
    for p in c.geometry:
        vol += float(np.prod(p.size)) if p.shape == "box" else float(np.pi * p.size[0] ** 2 * p.size[1])
    return vol


def choose_base(asm: Assembly, given: str | None = None) -> tuple[str, str]:
    """(base part, why): ``given`` (--base), else the file's, else the most contacts, then the largest volume.

    Raises:
        CadImportError: ``given`` is not a part of the assembly.
    """
    if given is not None:
        if given not in asm.components:
            raise CadImportError(asm.source, None, f"--base {given}: no such part; parts: {', '.join(asm.components)}")
        return given, "given by --base"
    if asm.base_source != "default":
        return asm.base, "named by the file"
    graph = liaison_graph(asm)
    vols = {n: _volume(asm, n) for n in asm.components}
    order = list(asm.components)
    best = max(order, key=lambda n: (len(graph[n]), vols[n], -order.index(n)))
    return best, (f"the most contacts ({len(graph[best])}: {', '.join(sorted(graph[best]))})"
                  + (f", then the largest volume ({vols[best] * 1e6:.4g} cm^3)"
                     if sum(len(graph[n]) == len(graph[best]) for n in order) > 1 else ""))


def _contacts(asm: Assembly, name: str, present) -> tuple[list[tuple[np.ndarray, str]], list[tuple[np.ndarray, str]]]:
    """(fit axes, contact normals into ``name``), each with the partner, of its contact mates with ``present``."""
    axes, normals = [], []
    for m in asm.mates_of(name):
        if not m.contact:
            continue
        other = [e.component for e in m.entities if e.component != name]
        if not other or other[0] not in present:
            continue
        for i, e in enumerate(m.entities):
            k, k_other = kind_in_mate(m, i), kind_in_mate(m, 1 - i)
            if m.type in ("concentric", "coincident") and k == "line" and k_other == "line" and e.component != name:
                axes.append((np.asarray(e.direction, float), other[0]))
            if k == "plane" and m.type in ("coincident", "tangent") and k_other == "plane":
                n = np.asarray(e.direction if e.component != name else -e.direction, float)
                normals.append((n, other[0]))
    return axes, normals


def _excluded_by(r: np.ndarray, axes, normals) -> set[str]:
    """Parts whose contacts exclude removal along r."""
    out = {p for a, p in axes if abs(abs(float(np.dot(r, a))) - 1.0) > ANGLE_TOL}
    return out | {p for n, p in normals if float(np.dot(r, n)) < -1e-9}


def _candidates(asm: Assembly, name: str) -> list[tuple[np.ndarray, str]]:
    """Every direction worth a sweep, preferred first: fit axes (both signs), the sum of the contact normals,
    each normal, the principal axes."""
    axes, normals = _contacts(asm, name, set(asm.components))
    out: list[tuple[np.ndarray, str]] = []

    def add(v: np.ndarray, why: str) -> None:
        v = np.asarray(v, float)
        if np.linalg.norm(v) < 1e-9:
            return
        v = v / np.linalg.norm(v)
        if not any(np.allclose(v, w, atol=1e-9) for w, _ in out):
            out.append((v + 0.0, why))
    for a, p in axes:
        add(a, f"the axis of its fit with '{p}'")
        add(-a, f"the axis of its fit with '{p}'")
    if normals:
        add(np.sum([n for n, _ in normals], axis=0), "the sum of its contact normals")
    for n, p in normals:
        add(n, f"the normal of its contact with '{p}'")
    for k, v in _PRINCIPAL.items():
        add(np.array(v, float), f"principal axis {k}")
    return out


class _Planner:
    """Feasibility of a part's directions among a set of parts, with the sweeps memoised."""

    def __init__(self, asm: Assembly, base: str, hits: Callable[[str, np.ndarray], set[str]]):
        self.asm, self.base, self._hits = asm, base, hits
        self.cands = {n: _candidates(asm, n) for n in asm.components if n != base}
        self.memo: dict[tuple[str, int], set[str]] = {}
        self.graph = liaison_graph(asm)

    def hits(self, name: str, k: int) -> set[str]:
        key = (name, k)
        if key not in self.memo:
            self.memo[key] = self._hits(name, self.cands[name][k][0])
        return self.memo[key]

    def blockers(self, name: str, k: int, present: set[str]) -> set[str]:
        """Parts of ``present`` that block removal of ``name`` along its candidate k (contacts, then sweep)."""
        axes, normals = _contacts(self.asm, name, present)
        by_contact = _excluded_by(self.cands[name][k][0], axes, normals)
        if by_contact:
            return by_contact
        return self.hits(name, k) & (present - {name})

    def free(self, name: str, present: set[str]) -> list[int]:
        return [k for k in range(len(self.cands[name])) if not self.blockers(name, k, present)]


def _grasp_key(asm: Assembly, name: str) -> str:
    c = asm.components[name]
    return c.brep.part.name if c.brep is not None else name


def _search(pl: _Planner, order: list[str]) -> tuple[list[str], dict[str, int]] | None:
    """The feasible sequence with the fewest (re-orientations + grasp changes); None when none exists."""
    asm, base = pl.asm, pl.base
    rest = [n for n in order if n != base]
    exact = len(rest) <= EXACT_PARTS
    # state: (placed set, last part) -> (cost, sequence, chosen candidate per part, last removal direction)
    start = (frozenset([base]), None)
    states = {start: ((0, 0), [base], {}, TOP_DOWN)}
    for _ in rest:
        nxt: dict = {}
        for (placed, last), (cost, seq, chosen, r_last) in states.items():
            for p in rest:
                if p in placed or not (pl.graph[p] & placed):
                    continue
                ks = pl.free(p, set(placed) | {p})
                if not ks:
                    continue
                same = [k for k in ks if np.allclose(pl.cands[p][k][0], r_last, atol=1e-9)]
                k = (same or ks)[0]
                turn = 0 if same else 1
                grasp = int(last is not None and _grasp_key(asm, p) != _grasp_key(asm, last))
                c = (cost[0] + turn + grasp, cost[1])
                key = (placed | {p}, p if exact else None)
                cand = (c, seq + [p], dict(chosen, **{p: k}), pl.cands[p][k][0])
                old = nxt.get(key)
                if old is None or (c, [order.index(x) for x in cand[1]]) < (old[0], [order.index(x) for x in old[1]]):
                    nxt[key] = cand
        if not nxt:
            return None
        if not exact:          # greedy: keep the best state only
            best = min(nxt.items(), key=lambda kv: (kv[1][0], [order.index(x) for x in kv[1][1]]))
            nxt = dict([best])
        states = nxt
    best = min(states.values(), key=lambda v: (v[0], [order.index(x) for x in v[1]]))
    return best[1], best[2]


def _why_stuck(pl: _Planner) -> str:
    """For every part with no free direction in the complete assembly minus the ones that can leave: who blocks."""
    present = set(pl.asm.components)
    while True:
        gone = [p for p in present - {pl.base} if pl.free(p, present)]
        if not gone:
            break
        present -= set(gone)
    out = []
    for p in sorted(present - {pl.base}):
        per = []
        for k, (r, _) in enumerate(pl.cands[p]):
            per.append(f"{_fmt(r)} by {', '.join(sorted(pl.blockers(p, k, present)))}")
        out.append(f"'{p}' has no straight removal direction among {', '.join(sorted(present))}: " + "; ".join(per))
    return " | ".join(out)


def plan_assembly(asm: Assembly, base: str | None = None,
                  hits: Callable[[str, np.ndarray], set[str]] | None = None) -> AssemblyPlan:
    """The assembly order, removal directions and precedences of ``asm`` (see module doc).

    ``hits(part, r)``: the parts the part crosses when moved along r (default: OCC sweeps for a STEP
    assembly, box primitives for a mate file with geometry, none otherwise).

    Raises:
        CadImportError: no order exists (a part is locked in): names the parts that block each direction.
    """
    base_name, why = choose_base(asm, base)
    if hits is None:
        hits = default_hits(asm)
    pl = _Planner(asm, base_name, hits)
    order = list(asm.components)
    found = _search(pl, order)
    if found is None:
        raise CadImportError(asm.source, None, "no assembly order with straight insertions: " + _why_stuck(pl))
    seq, chosen = found
    removal = {p: pl.cands[p][k][0] for p, k in chosen.items()}
    free: dict[str, list[np.ndarray]] = {}
    notes = [f"base part: '{base_name}' ({why})"]
    precedence: list[tuple[str, str]] = [(base_name, p) for p in seq[1:]]
    blocked_by: dict[str, list[str]] = {}
    everything = set(order)
    for i, p in enumerate(seq[1:], start=1):
        present = set(seq[:i + 1])
        ks = pl.free(p, present)
        free[p] = [pl.cands[p][chosen[p]][0]] + [pl.cands[p][k][0] for k in ks if k != chosen[p]]
        blocked_by[p] = sorted(pl.blockers(p, chosen[p], everything))
        for q in blocked_by[p]:
            precedence.append((p, q))
        r, src = pl.cands[p][chosen[p]]
        notes.append(f"component '{p}': step {i}, removal {_fmt(r)} ({src}), free among "
                     f"{', '.join(seq[:i + 1])}" + (f"; in the complete assembly blocked by {', '.join(blocked_by[p])}"
                                                   if blocked_by[p] else ""))
    turns = sum(1 for a, b in zip([TOP_DOWN] + [removal[p] for p in seq[1:]], [removal[p] for p in seq[1:]])
                if not np.allclose(a, b, atol=1e-9))
    grasps = sum(1 for a, b in zip(seq[1:], seq[2:]) if _grasp_key(asm, a) != _grasp_key(asm, b))
    notes.append(f"assembly order {' -> '.join(seq)}: {turns} re-orientation(s) (top-down first), {grasps} grasp "
                 f"change(s); precedences {', '.join(f'{a}<{b}' for a, b in precedence)}")
    sources = {p: f"{pl.cands[p][k][1]}, free among the parts placed before it" for p, k in chosen.items()}
    return AssemblyPlan(base_name, why, seq, removal, sources, free, blocked_by, precedence, pl.graph, turns, grasps, notes)


def default_hits(asm: Assembly) -> Callable[[str, np.ndarray], set[str]]:
    """The crossing test of ``asm``: OCC sweeps (STEP), box primitives (mate file with geometry), none."""
    if asm.components and all(c.brep is not None for c in asm.components.values()):
        from .sweep_directions import sweep_hits
        return lambda name, r: sweep_hits(asm, name, r)
    if any(c.geometry for c in asm.components.values()):
        from .directions import box_hits
        return lambda name, r: box_hits(asm, name, r)
    return lambda name, r: set()


def apply_plan(asm: Assembly, plan: AssemblyPlan) -> None:
    """Make ``asm`` follow the plan: the base the only fixed part, components in assembly order, the
    default base's assumption replaced by the plan's notes."""
    if asm.base_source == "default":
        asm.assumptions[:] = [a for a in asm.assumptions if not a.startswith("reference part:")]
    asm.base_source = "user" if plan.base_reason.startswith("given") else (
        "file" if plan.base_reason.startswith("named") else "planner")
    for n, c in asm.components.items():
        c.fixed = n == plan.base
    asm.components = {n: asm.components[n] for n in plan.sequence}
    asm.assumptions += [x for x in plan.notes if x not in asm.assumptions]

