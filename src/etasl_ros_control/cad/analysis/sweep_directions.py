"""Assembly directions from the part shapes: the part swept along a direction with OCC collision tests.

The thesis's exporter drags each part along x+, x-, y+, y-, z+, z- and
records whether it collides (its ``dir`` line, *removal* directions). Here
the part's B-rep is moved along a direction in steps of :data:`STEP_MM`
(finer than the exporter's 5 mm drag) from its assembled pose until its
bounding box has left every placed part's; at each step every placed part
near it is tested with Open CASCADE: the minimum distance
(``BRepExtrema_DistShapeShape``), and where they touch the volume of their
intersection (``BRepAlgoAPI_Common``). Sliding along a contact face is free
(no volume); a volume above the start's (an interference fit) plus
:data:`VOLUME_TOL_MM3` is a collision.

Removal direction of a part (consistent with its mates, docs/cad_import.md):
the given one (side file) when its sweep is free; else, in order, the axis of
its concentric mates (the sign whose sweep is free; when both are, the side
the part sits on), the sum of its contact planes' normals, then the principal
axes that do not push into a contact plane (r . n >= 0), the most separating
first. The first free candidate is used and reported as it is; none free is
an error naming the part it collides with.

Standoff (line-up distance): the first swept distance at which the part is
more than :data:`CLEAR_MM` from every placed part (bisection to 0.1 mm),
plus :data:`SWEEP_MARGIN`, rounded up to 5 mm.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...exceptions import CadImportError
from ..model.assembly import Assembly, kind_in_mate

__all__ = ["sweep_hits", "sweep_free", "removal_flags", "sweep_assembly_directions", "STEP_MM", "CLEAR_MM", "AXES"]

STEP_MM = 2.0            #: [mm] sweep step
FLAG_STEP_MM = 5.0       #: [mm] sweep step of the exporter's removal flags (its drag step)
CLEAR_MM = 0.5           #: [mm] a part this far from every other is clear (line-up starts beyond)
VOLUME_TOL_MM3 = 1e-2    #: [mm^3] intersection volume counted as a collision (above the start's)
#: [m] line-up margin beyond the first clear distance: the sweep measures the real shapes, so the
#: margin only covers the grasp's and the camera's errors (the box heuristic keeps directions.MARGIN)
SWEEP_MARGIN = 0.005
AXES = {"x+": (1, 0, 0), "x-": (-1, 0, 0), "y+": (0, 1, 0), "y-": (0, -1, 0), "z+": (0, 0, 1), "z-": (0, 0, -1)}


def _located(shape: Any, T_m: np.ndarray, shift_mm: np.ndarray | None = None) -> Any:
    from ..model.occ_shapes import located
    T = T_m.copy()
    T[:3, 3] = T[:3, 3] * 1e3 + (0 if shift_mm is None else shift_mm)
    return located(shape, T)


def _bbox(shape: Any) -> tuple[np.ndarray, np.ndarray]:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    b = Bnd_Box()
    BRepBndLib.Add_s(shape, b)
    lo, hi = b.CornerMin(), b.CornerMax()
    return np.array([lo.X(), lo.Y(), lo.Z()]), np.array([hi.X(), hi.Y(), hi.Z()])


def _distance(a: Any, b: Any) -> float:
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    d = BRepExtrema_DistShapeShape(a, b)
    return float(d.Value()) if d.IsDone() else 0.0


def _common_volume(a: Any, b: Any) -> float:
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    c = BRepAlgoAPI_Common(a, b)
    if not c.IsDone():
        return math.inf
    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(c.Shape(), g)
    return abs(g.Mass())


class _Sweep:
    """The part (shape, pose) against the placed parts: collision and clearance at a swept distance."""

    def __init__(self, part_shape: Any, T_part: np.ndarray, others: dict[str, tuple[Any, np.ndarray]]):
        self.shape, self.T = part_shape, T_part
        self.others = {n: _located(s, T) for n, (s, T) in others.items()}
        self.boxes = {n: _bbox(s) for n, s in self.others.items()}
        self.v0 = {}
        at0 = _located(part_shape, T_part)
        lo, hi = _bbox(at0)
        for n, s in self.others.items():
            blo, bhi = self.boxes[n]
            near = np.all(np.minimum(hi, bhi) - np.maximum(lo, blo) > -1e-6)
            self.v0[n] = _common_volume(at0, s) if near and _distance(at0, s) < 1e-6 else 0.0

    def at(self, r: np.ndarray, s_mm: float) -> Any:
        return _located(self.shape, self.T, r * s_mm)

    def probe(self, r: np.ndarray, s_mm: float, skip=frozenset(), clear_mm: float | None = CLEAR_MM
              ) -> tuple[str | None, float]:
        """(part penetrated at ``s_mm`` along r or None, distance to the nearest part [mm]).

        Parts whose box is farther than ``clear_mm`` (None: not touching) are not measured: the box gap
        bounds their distance from below, so the distance returned is exact whenever it is within ``clear_mm``."""
        moved = self.at(r, s_mm)
        lo, hi = _bbox(moved)
        reach = 1e-6 if clear_mm is None else clear_mm
        nearest = math.inf
        for n, shape in self.others.items():
            if n in skip:
                continue
            blo, bhi = self.boxes[n]
            if float(np.max(np.maximum(blo - hi, lo - bhi))) > reach:
                continue
            d = _distance(moved, shape)
            nearest = min(nearest, d)
            if d <= 1e-6 and _common_volume(moved, shape) > self.v0[n] + VOLUME_TOL_MM3:
                return n, d
        return None, nearest

    def collides(self, r: np.ndarray, s_mm: float, skip=frozenset()) -> str | None:
        """Name of the part (not in ``skip``) the swept part penetrates at ``s_mm`` along r, or None."""
        return self.probe(r, s_mm, skip, None)[0]

    def clearance(self, r: np.ndarray, s_mm: float) -> float:
        return self.probe(r, s_mm)[1]

    def out_distance(self, r: np.ndarray) -> float:
        """[mm] along r after which the part's box has left every placed part's box."""
        lo, hi = _bbox(self.at(r, 0.0))
        worst = 0.0
        for blo, bhi in self.boxes.values():
            # along r the part box leaves the other box once min(part . r) > max(other . r)
            corners = lambda a, b: np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1])  # noqa: E731
                                             for z in (a[2], b[2])])
            need = float(np.max(corners(blo, bhi) @ r) - np.min(corners(lo, hi) @ r))
            # the box swept over [0, need] must reach the other box at all (pegs side by side do not)
            slo, shi = np.minimum(lo, lo + r * need), np.maximum(hi, hi + r * need)
            if np.any(np.minimum(shi, bhi) - np.maximum(slo, blo) < -1e-6):
                continue
            worst = max(worst, need)
        return worst + STEP_MM


def sweep_free(sw: _Sweep, r: np.ndarray, step_mm: float = STEP_MM, clearance: bool = True
               ) -> tuple[bool, str | None, float | None]:
    """(free, part hit, first clear distance [mm]; None without ``clearance``) of a removal along unit r."""
    s_out = sw.out_distance(r)
    first = None
    s = step_mm
    prev = 0.0
    while s <= s_out + 1e-9:
        hit, nearest = sw.probe(r, s, clear_mm=CLEAR_MM if clearance and first is None else None)
        if hit is not None:
            return False, hit, first
        if clearance and first is None and nearest > CLEAR_MM:
            lo, hi = prev, s
            while hi - lo > 0.1:
                mid = 0.5 * (lo + hi)
                if sw.clearance(r, mid) > CLEAR_MM:
                    hi = mid
                else:
                    lo = mid
            first = hi
        prev = s
        s += step_mm
    return True, None, (first if first is not None else s_out) if clearance else None


_SWEEPS: dict = {}   #: (assembly id, part) -> (assembly, _Sweep against all the other parts), reused per direction


def sweep_hits(asm: Assembly, name: str, r: np.ndarray) -> set[str]:
    """Every part ``name`` crosses when moved along unit r from its assembled pose until it is out of all their
    boxes (the interference test of disassembly planning; the other parts all in place)."""
    key = (id(asm), name)
    sw = _SWEEPS.get(key)
    if sw is None or sw[0] is not asm:
        comp = asm.components[name]
        others = {n: (c.brep.part.shape, c.T_asm_comp) for n, c in asm.components.items() if n != name}
        sw = _SWEEPS[key] = (asm, _Sweep(comp.brep.part.shape, comp.T_asm_comp, others))
    sw = sw[1]
    r = np.asarray(r, float) / np.linalg.norm(r)
    s_out = sw.out_distance(r)
    hit: set[str] = set()
    s = STEP_MM
    while s <= s_out + 1e-9 and len(hit) < len(sw.others):
        n = sw.collides(r, s, skip=hit)
        while n is not None:
            hit.add(n)
            n = sw.collides(r, s, skip=hit)
        s += STEP_MM
    return hit


def removal_flags(sw: _Sweep) -> tuple[int, ...]:
    """The exporter's (x+, x-, y+, y-, z+, z-) flags: 1 where the part can be removed along that axis."""
    # the exporter's 5 mm drag step, collisions only (the clearance is measured along the direction used)
    return tuple(int(sweep_free(sw, np.asarray(v, float), FLAG_STEP_MM, clearance=False)[0]) for v in AXES.values())


def _constraints(asm: Assembly, name: str, placed: list[str]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """(axes of concentric mates, contact normals oriented from the placed part towards this one)."""
    axes, normals = [], []
    for m in asm.mates_of(name):
        other = [e.component for e in m.entities if e.component != name]
        if not other or other[0] not in placed:
            continue
        for i, e in enumerate(m.entities):
            k = kind_in_mate(m, i)
            if m.type in ("concentric", "coincident") and k == "line" and kind_in_mate(m, 1 - i) == "line" \
                    and e.component != name:
                if not any(abs(abs(float(np.dot(e.direction, a))) - 1) < 1e-9 for a in axes):
                    axes.append(np.asarray(e.direction, float))
            if k == "plane" and m.type in ("coincident", "tangent"):
                n = e.direction if e.component != name else -e.direction
                if not any(np.allclose(n, x, atol=1e-9) for x in normals):
                    normals.append(np.asarray(n, float))
    return axes, normals


def _fmt(v: np.ndarray) -> list[float]:
    return [round(float(x), 6) + 0.0 for x in v]


def _mate_candidates(asm: Assembly, name: str, placed: list[str], sw: _Sweep) -> list[tuple[np.ndarray, str]]:
    """Removal candidates of a part without a planned direction: its concentric axis (the side its body is on
    first), the sum of its contact normals, the principal axes not pushing into a contact (most separating first)."""
    axes, normals = _constraints(asm, name, placed)
    cands: list[tuple[np.ndarray, str]] = []
    if axes:
        a = axes[0]
        signs = [s for s in (1.0, -1.0) if all(float(np.dot(s * a, n)) >= -1e-9 for n in normals)]
        if len(signs) == 2:
            lo, hi = _bbox(sw.at(a, 0.0))           # the side of the reference the part's body is on
            c = 0.5 * (lo + hi) * 1e-3
            ref = next(e.point for m in asm.mates_of(name) for e in m.entities if e.component != name)
            side = float(np.dot(c - ref, a))
            if side < -1e-12:
                signs = [-1.0, 1.0]
        cands += [(s * a, "the concentric axis") for s in signs]
    if normals:
        s = np.sum(normals, axis=0)
        if np.linalg.norm(s) > 1e-9 and all(float(np.dot(s, n)) > 1e-9 for n in normals):
            cands.append((s / np.linalg.norm(s), "the sum of the contact planes' normals"))
    ok_axes = []
    for k, v in AXES.items():
        v = np.asarray(v, float)
        if all(abs(abs(float(np.dot(v, a))) - 1) < 1e-9 for a in axes) and \
                all(float(np.dot(v, n)) >= -1e-9 for n in normals):
            ok_axes.append((min([float(np.dot(v, n)) for n in normals], default=0.0), k, v))
    for _, k, v in sorted(ok_axes, key=lambda x: -x[0]):
        cands.append((v, f"principal axis {k}"))
    return cands


def sweep_assembly_directions(asm: Assembly, margin: float, round_to: float,
                              planned: dict[str, tuple[np.ndarray, str]] | None = None):
    """Removal direction, standoff and the flags of every moving part (all components carry a B-rep).

    ``planned`` {part: (removal direction, why)}: the assembly plan's directions (:mod:`.assembly_plan`),
    checked here against the parts placed before the part and used for its standoff.

    Returns:
        ({name: (insertion, standoff [m], source)}, notes)

    Raises:
        CadImportError: a given direction collides, or no candidate direction is free.
    """
    out: dict[str, tuple[np.ndarray, float, str]] = {}
    notes: list[str] = []
    placed = [c.name for c in asm.components.values() if c.fixed]
    for name in asm.moving():
        comp = asm.components[name]
        others = {n: (asm.components[n].brep.part.shape, asm.components[n].T_asm_comp) for n in placed}
        sw = _Sweep(comp.brep.part.shape, comp.T_asm_comp, others)
        flags = removal_flags(sw)
        free_axes = [k for k, f in zip(AXES, flags) if f]
        notes.append(f"component '{name}': removal flags (x+, x-, y+, y-, z+, z-) = {flags} (OCC sweep against "
                     f"{', '.join(placed)}; free: {', '.join(free_axes) or 'none'})")
        if comp.insertion_direction is not None:
            cands = [(-np.asarray(comp.insertion_direction, float), "given")]
        elif planned and name in planned:
            cands = [(np.asarray(planned[name][0], float), f"the assembly plan: {planned[name][1]}")]
        else:
            cands = _mate_candidates(asm, name, placed, sw)
        chosen = None
        tried = []
        for r, src in cands:
            r = r / np.linalg.norm(r)
            free, hit, first = sweep_free(sw, r)
            if free:
                chosen = (r, src, first)
                break
            tried.append(f"{_fmt(r)} ({src}) hits '{hit}'")
            if src == "given":
                raise CadImportError(asm.source, None, f"component '{name}': the given removal direction "
                                                       f"{_fmt(r)} crosses another part ('{hit}', OCC sweep)")
        if chosen is None:
            raise CadImportError(asm.source, None, f"component '{name}': no free removal direction (OCC sweep): "
                                                   + ("; ".join(tried) or "no candidate consistent with its mates"))
        r, src, first_mm = chosen
        standoff = float(math.ceil((first_mm * 1e-3 + margin) / round_to - 1e-9) * round_to)
        src_full = f"OCC sweep: removal along {src}" + (f" (after {'; '.join(tried)})" if tried else "")
        notes.append(f"component '{name}': removal direction {_fmt(r)} = {src}, free in the sweep; insertion "
                     f"direction {_fmt(-r)}; clear after {first_mm:.1f} mm, standoff {standoff:.3f} m")
        out[name] = (-r + 0.0, standoff, src_full)
        placed.append(name)
    return out, notes
