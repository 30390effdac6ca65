"""Assembly (insertion) directions and standoffs per component.

Heuristic when a component has no given insertion direction (docs/cad_import.md):

1. Removal candidates from its mates with the reference part: the axis of a
   concentric/coaxial mate (both signs), and the normal of every plane the
   part rests on, oriented from the reference towards the part (plane
   normals point out of the material, so a reference plane's normal as is,
   a plane of the moving part negated).
2. With an axis: removal = the axis sign that does not push into any of those
   planes (r . n >= 0 for all); if that leaves both signs, the exporter's
   ``dir`` flags when they name the part, else the side on which the part's
   geometry (or origin) sits along the axis.
3. Without an axis: removal = the normalised sum of the distinct plane
   normals (the box into a corner leaves along the corner's diagonal); it
   must satisfy r . n > 0 for every normal.
4. Nothing usable: +z of the assembly (stated as an assumption).

Insertion = -removal. Checked against part geometry when present: sweeping
the part along the removal direction in 5 mm steps (the exporter's drag
step), once it is clear of the other parts it must stay clear up to the
approach distance (no crossing). The standoff (line-up distance) is the
first clear step (for an axial fit also the full depth along the axis) plus a
margin; without geometry it is :data:`DEFAULT_STANDOFF`.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ...exceptions import CadImportError
from ..model.assembly import Assembly, Component, kind_in_mate

__all__ = ["Direction", "assembly_directions", "DEFAULT_STANDOFF", "STEP", "MARGIN", "aabb", "overlaps"]

DEFAULT_STANDOFF = 0.05   #: [m] line-up distance without geometry
STEP = 0.005              #: [m] sweep step (the exporter's 5 mm drag)
MARGIN = 0.02             #: [m] added to the first clear step
APPROACH_FACTOR = 2.0     #: approach point at this multiple of the standoff
_AXES = {"x+": (1, 0, 0), "x-": (-1, 0, 0), "y+": (0, 1, 0), "y-": (0, -1, 0), "z+": (0, 0, 1), "z-": (0, 0, -1)}
_AXIS_ORDER = ("x+", "x-", "y+", "y-", "z+", "z-")


@dataclasses.dataclass
class Direction:
    """Insertion data of one component, in the assembly frame.

    Attributes:
        insertion: unit direction of motion while inserting.
        standoff: line-up distance from the assembled pose along -insertion [m].
        source: how it was found (given / exporter dir line / heuristic ...).
        checked: True when part geometry confirmed a free path.
    """

    component: str
    insertion: np.ndarray
    standoff: float
    source: str
    checked: bool

    @property
    def removal(self) -> np.ndarray:
        return -self.insertion


def aabb(comp: Component, T_asm_comp: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Axis-aligned boxes (min, max) [m] of the component's primitives in the assembly frame."""
    T = comp.T_asm_comp if T_asm_comp is None else T_asm_comp
    out = []
    for p in comp.geometry:
        if p.shape == "box":
            h = np.asarray(p.size) / 2
        else:
            h = np.array([p.size[0], p.size[0], p.size[1] / 2])
        corners = np.array([[sx * h[0], sy * h[1], sz * h[2], 1.0] for sx in (-1, 1) for sy in (-1, 1)
                            for sz in (-1, 1)])
        w = (T @ p.T_comp_prim @ corners.T).T[:, :3]
        out.append((w.min(axis=0), w.max(axis=0)))
    return out


def overlaps(a: list[tuple[np.ndarray, np.ndarray]], b: list[tuple[np.ndarray, np.ndarray]],
             tol: float = 1e-4) -> bool:
    """True when any box of ``a`` overlaps any box of ``b`` by more than ``tol`` on every axis."""
    for lo1, hi1 in a:
        for lo2, hi2 in b:
            if np.all(np.minimum(hi1, hi2) - np.maximum(lo1, lo2) > tol):
                return True
    return False


def _candidates(asm: Assembly, name: str) -> tuple[list[np.ndarray], list[np.ndarray]]:
    axes, normals = [], []
    for m in asm.mates_of(name):
        for i, e in enumerate(m.entities):
            k = kind_in_mate(m, i)
            other = m.entities[1 - i]
            if m.type in ("concentric", "coincident") and k == "line" and kind_in_mate(m, 1 - i) == "line":
                if e.component != name:
                    axes.append(e.direction)
            if k == "plane" and m.type in ("coincident", "distance", "tangent") and other.component != e.component:
                n = e.direction if e.component != name else -e.direction
                if not any(np.allclose(n, x, atol=1e-9) for x in normals):
                    normals.append(n)
    return axes, normals


def _others_boxes(asm: Assembly, name: str, placed: list[str]) -> list:
    boxes = []
    for n in placed:
        if n != name:
            boxes += aabb(asm.components[n])
    return boxes


def _hits(a: list, b: list, tol: float = 1e-4) -> set[tuple[int, int]]:
    return {(i, j) for i, (lo1, hi1) in enumerate(a) for j, (lo2, hi2) in enumerate(b)
            if np.all(np.minimum(hi1, hi2) - np.maximum(lo1, lo2) > tol)}


def box_hits(asm: Assembly, name: str, r: np.ndarray, s_max: float = 0.5) -> set[str]:
    """The parts whose box primitives ``name`` enters (beyond the boxes it starts in) moved along r up to s_max [m]."""
    comp = asm.components[name]
    r = np.asarray(r, float) / np.linalg.norm(r)
    out: set[str] = set()
    for n, c in asm.components.items():
        if n == name or not c.geometry or not comp.geometry:
            continue
        first, clear = _sweep(asm, comp, r, aabb(c), s_max)
        if not clear:
            out.add(n)
    return out


def _sweep(asm: Assembly, comp: Component, r: np.ndarray, others: list, s_max: float) -> tuple[float | None, bool]:
    """(first clear distance [m], no crossing up to s_max) sweeping the part along r.

    The part may start overlapping boxes of the parts it is fitted into (the
    boxes cannot see holes); while it moves out that set may only shrink: a
    box it enters on the way is a crossing.
    """
    first = None
    allowed = None
    s = 0.0
    while s <= s_max + 1e-12:
        T = comp.T_asm_comp.copy()
        T[:3, 3] += s * r
        hit = _hits(aabb(comp, T), others)
        if allowed is None:
            allowed = hit
        elif not hit <= allowed:
            return first, False
        allowed = hit
        if first is None and not hit:
            first = s
        s += STEP
    return first, True


def _heuristic_removal(asm: Assembly, name: str, comp: Component, axes: list, normals: list,
                       notes: list[str]) -> tuple[np.ndarray, str]:
    """(removal direction, source) of a mate-file part: given, concentric axis (sign by the planes, the dir
    line or the side the part sits on), the sum of the resting planes' normals, else +z (see module doc)."""
    if comp.insertion_direction is not None:
        r = -np.asarray(comp.insertion_direction, dtype=float)
        src = "given"
    elif axes:
        a = axes[0]
        sgn = [s for s in (1.0, -1.0) if all(float(np.dot(s * a, n)) >= -1e-9 for n in normals)]
        if len(sgn) == 1:
            r, src = sgn[0] * a, "heuristic: concentric axis, side of the resting plane"
        else:
            r, src = None, ""
            if asm.removal_flags and asm.removal_flags[0] == name:
                free = [np.asarray(_AXES[_AXIS_ORDER[i]], float) for i, f in enumerate(asm.removal_flags[1]) if f]
                for s in (1.0, -1.0):
                    if any(np.allclose(s * a, v, atol=1e-6) for v in free):
                        r, src = s * a, "heuristic: concentric axis, sign from the exporter's dir line"
                        break
            if r is None:
                boxes = aabb(comp)
                c = np.mean([(lo + hi) / 2 for lo, hi in boxes], axis=0) if boxes else comp.T_asm_comp[:3, 3]
                ref_pt = next(e.point for m in asm.mates_of(name) for e in m.entities if e.component != name)
                side = float(np.dot(c - ref_pt, a))
                if abs(side) > 1e-9:
                    r = np.sign(side) * a
                    src = "heuristic: concentric axis, side where the part sits"
                else:
                    r, src = a, "heuristic: concentric axis, + sign (nothing decides the side)"
                    notes.append(f"component '{name}': removal along +axis {np.round(a, 6).tolist()} chosen "
                                 "arbitrarily (no plane, dir flag or geometry decides)")
    elif normals:
        s = np.sum(normals, axis=0)
        if np.linalg.norm(s) < 1e-9 or any(float(np.dot(s, n)) <= 1e-9 for n in normals):
            raise CadImportError(asm.source, None, f"component '{name}': no free removal direction between "
                                                   f"the planes {[np.round(n, 6).tolist() for n in normals]}")
        r = s / np.linalg.norm(s)
        src = "heuristic: sum of the resting planes' normals"
    else:
        r, src = np.array([0.0, 0.0, 1.0]), "default +z"
        notes.append(f"component '{name}': no axis or plane decides its direction; removal along +z of the "
                     "assembly")
    return r, src


def assembly_directions(asm: Assembly, planned: dict[str, tuple[np.ndarray, str]] | None = None
                        ) -> tuple[dict[str, Direction], list[str]]:
    """Insertion direction and standoff of every moving component, plus the assumptions made.

    ``planned`` {part: (removal direction, why)} (:mod:`.assembly_plan`): a STEP assembly's parts are swept
    along these (the mate-file heuristic below derives its own from the mates).

    Raises:
        CadImportError: a given or derived direction collides with the part geometry.
    """
    out: dict[str, Direction] = {}
    notes: list[str] = []
    if asm.components and all(c.brep is not None for c in asm.components.values()):
        # real part shapes (a STEP assembly): OCC sweeps instead of the box heuristic
        from .sweep_directions import SWEEP_MARGIN, sweep_assembly_directions
        found, notes = sweep_assembly_directions(asm, SWEEP_MARGIN, STEP, planned)
        for n, (ins, standoff, src) in found.items():
            out[n] = Direction(n, ins, standoff, src, True)
        return out, notes
    placed = [c.name for c in asm.components.values() if c.fixed]
    for name in asm.moving():
        comp = asm.components[name]
        axes, normals = _candidates(asm, name)
        axial = bool(axes)
        r, src = _heuristic_removal(asm, name, comp, axes, normals, notes)
        r = r / np.linalg.norm(r)
        others = _others_boxes(asm, name, placed)
        checked = False
        if comp.geometry and others:
            depth = 0.0
            partners = {e.component for m in asm.mates_of(name) for e in m.entities} - {name}
            ref_boxes = [b for n in partners if n in placed for b in aabb(asm.components[n])]
            if axial and ref_boxes:
                # an axial fit is out only when the part has left the reference's extent along the axis
                # (the boxes cannot see the bore)
                base_top = max(float(max(lo @ r, hi @ r)) for lo, hi in ref_boxes)
                part_low = min(float(min(lo @ r, hi @ r)) for lo, hi in aabb(comp))
                depth = max(0.0, base_top - part_low)
            first, clear = _sweep(asm, comp, r, others, 0.5)
            if first is None or not clear:
                raise CadImportError(asm.source, None, f"component '{name}': removal direction "
                                                       f"{np.round(r, 6).tolist()} ({src}) crosses another part")
            first = max(first, depth) if axial else first
            standoff = float(np.ceil((first + MARGIN) / STEP - 1e-9) * STEP)
            first2, clear2 = _sweep(asm, comp, r, others, APPROACH_FACTOR * standoff)
            if not clear2:
                raise CadImportError(asm.source, None, f"component '{name}': the approach along "
                                                       f"{np.round(r, 6).tolist()} crosses another part")
            checked = True
        else:
            standoff = DEFAULT_STANDOFF
            notes.append(f"component '{name}': no geometry to check the path; standoff {DEFAULT_STANDOFF} m")
        if src != "given":
            notes.append(f"component '{name}': insertion direction {np.round(-r + 0.0, 6).tolist()} ({src}; "
                         f"removal {np.round(r + 0.0, 6).tolist()})")
        if asm.removal_flags and asm.removal_flags[0] == name:
            free = [_AXIS_ORDER[i] for i, f in enumerate(asm.removal_flags[1]) if f]
            along = [k for k in _AXIS_ORDER if float(np.dot(r, _AXES[k])) > 1e-9]
            blocked = [k for k in along if k not in free]
            if blocked:
                notes.append(f"component '{name}': the removal {np.round(r + 0.0, 6).tolist()} has a component "
                             f"along {', '.join(blocked)}, which the dir line marks as colliding (free: "
                             f"{', '.join(free) or 'none'}); the exporter tests the principal axes only")
            elif len(along) > 1:
                notes.append(f"component '{name}': the removal {np.round(r + 0.0, 6).tolist()} combines the dir "
                             f"line's free directions {', '.join(along)}")
        out[name] = Direction(name, -r + 0.0, standoff, src, checked)
        placed.append(name)
    return out, notes
