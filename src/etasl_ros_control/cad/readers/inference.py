"""Mates inferred from the assembled geometry of a STEP assembly.

In the assembled state (every component at its placement) each pair of
components is searched for contacts between their classified faces
(:mod:`.step_reader`); each contact becomes a mate of the model, with the
faces it came from, a confidence in (0, 1] and, for fits, the clearance:

* **coaxial cylinders**, one a bore and one a shaft, radii within the fit
  tolerance (a clearance fit up to ``fit`` on the radius, an interference up
  to ``interference``), overlapping along the axis: *concentric*
  (cylinder-cylinder; e.g. "diameter 20.000 / 19.990: clearance 0.010 mm, ISO 286 H7/g6
  or H7/h6 at 20 mm", :mod:`.iso_fits`);
* **coaxial bores** (both holes of equal radius, e.g. a bolt through two
  stacked plates), adjacent along the axis, no contact: *concentric*,
  confidence 0.5 (aligned by design);
* **coincident planar faces in contact**: opposite normals, coplanar within
  ``distance``, their areas overlapping (sampled): *coincident* plane-plane,
  anti-aligned;
* **spherical seats**: a ball in a socket with the same centre and matching
  radii: *concentric* sphere-sphere (the centres coincide);
* **conical seats**: coaxial cones of equal half angle, bore and shaft,
  surfaces coincident: *concentric* (the axis) and *coincident* apex points;
* **a shaft or ball resting on a plane**: axis parallel to the plane at one
  radius on its outer side, the contact inside the face: *tangent*
  plane-cylinder / plane-sphere.

Two shafts that happen to be coaxial (e.g. the outer surfaces of two hinge
knuckles) are not a contact and give no mate; edges and vertices give none
(they are selectable by name, :mod:`.step_side`).

Entity a of every mate belongs to the component that comes first in the file
(the reference side); points and directions are in the assembly frame [m].
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .iso_fits import iso_fit_text
from ..model.assembly import Mate, MateEntity
from .step_reader import MM, Feature, StepAssembly, StepComponent, feature_in_assembly

__all__ = ["Tolerances", "InferredMate", "infer_mates", "fit_description"]


@dataclasses.dataclass(frozen=True)
class Tolerances:
    """Contact tolerances [m, rad].

    Attributes:
        distance: coplanar faces / coaxial axes / coincident centres within this.
        angle: parallel (anti-parallel) directions within this [rad].
        fit: largest radial clearance of a fit (0.5 mm covers the thesis's loose 19.6 mm pegs in 20 mm holes).
        interference: largest radial interference of a fit.
        min_overlap: smallest axial overlap of a fit, and smallest side of a plane contact (as sqrt of its area).
    """

    distance: float = 1e-5
    angle: float = math.radians(0.1)
    fit: float = 0.5e-3
    interference: float = 1e-5
    min_overlap: float = 1e-3


@dataclasses.dataclass
class InferredMate:
    """A mate found in the geometry: the mate, where it came from, how sure, what fit."""

    mate: Mate
    confidence: float
    sources: tuple[str, str]
    note: str = ""

    def describe(self) -> str:
        return (f"{self.mate.name}: {self.mate.type} {self.mate.components[0]} {self.sources[0]} - "
                f"{self.mate.components[1]} {self.sources[1]}, confidence {self.confidence:.2f}"
                + (f"; {self.note}" if self.note else ""))


def fit_description(r_hole: float, r_shaft: float) -> str:
    """"diameter 20.000 / 19.990 mm: clearance 0.010 mm, ISO 286 H7/g6 or H7/h6 at 20 mm" for radii [m]."""
    d_hole, d_shaft = 2 * r_hole / MM, 2 * r_shaft / MM
    c = d_hole - d_shaft
    kind = "clearance" if c > 1e-6 else ("interference" if c < -1e-6 else "line to line")
    return f"diameter {d_hole:.3f} / {d_shaft:.3f} mm: {kind} {abs(c):.3f} mm, {iso_fit_text(d_hole, d_shaft)}"


# ------------------------------------------------------------------ geometry helpers
def _world(f: Feature, c: StepComponent) -> tuple[np.ndarray, np.ndarray]:
    return feature_in_assembly(f, c.T_asm_comp)


def _located(shape: Any, T: np.ndarray) -> Any:
    """``shape`` (mm, part frame) placed by T (m) in the assembly (mm)."""
    from ..model.occ_shapes import located
    Tm = T.copy()
    Tm[:3, 3] /= MM
    return located(shape, Tm)


def _bbox(c: StepComponent, gap: float) -> tuple[np.ndarray, np.ndarray]:
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib
    b = Bnd_Box()
    BRepBndLib.Add_s(_located(c.part.shape, c.T_asm_comp), b)
    lo, hi = b.CornerMin(), b.CornerMax()
    return (np.array([lo.X(), lo.Y(), lo.Z()]) * MM - gap, np.array([hi.X(), hi.Y(), hi.Z()]) * MM + gap)


def _face_samples(face: Any, n: int = 12) -> list[np.ndarray]:
    """Points [mm, part frame] on a UV grid of ``face``, kept where they are inside the face."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_IN, TopAbs_ON
    from OCP.gp import gp_Pnt2d
    s = BRepAdaptor_Surface(face)
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    out = []
    for i in range(n):
        for j in range(n):
            u = u0 + (u1 - u0) * (i + 0.5) / n
            v = v0 + (v1 - v0) * (j + 0.5) / n
            cl = BRepClass_FaceClassifier(face, gp_Pnt2d(u, v), 1e-7)
            if cl.State() in (TopAbs_IN, TopAbs_ON):
                p = s.Value(u, v)
                out.append(np.array([p.X(), p.Y(), p.Z()]))
    return out


def _inside_face(face: Any, p_mm: np.ndarray, tol_mm: float) -> bool:
    from OCP.BRepClass import BRepClass_FaceClassifier
    from OCP.TopAbs import TopAbs_IN, TopAbs_ON
    from OCP.gp import gp_Pnt
    cl = BRepClass_FaceClassifier(face, gp_Pnt(*map(float, p_mm)), max(tol_mm, 1e-6))
    return cl.State() in (TopAbs_IN, TopAbs_ON)


def _to_part(p_asm: np.ndarray, c: StepComponent) -> np.ndarray:
    """Assembly point [m] -> the component's part frame [mm]."""
    R, t = c.T_asm_comp[:3, :3], c.T_asm_comp[:3, 3]
    return (R.T @ (p_asm - t)) / MM


def _from_part(p_mm: np.ndarray, c: StepComponent) -> np.ndarray:
    return c.T_asm_comp[:3, :3] @ (p_mm * MM) + c.T_asm_comp[:3, 3]


def _plane_overlap(fa: Feature, ca: StepComponent, fb: Feature, cb: StepComponent, tol: Tolerances
                   ) -> tuple[float, np.ndarray | None]:
    """(overlap area [m^2] estimate, overlap centroid [m, assembly]) of two coplanar faces."""
    pts = _face_samples(fb.shape)
    if not pts:
        return 0.0, None
    _, na = _world(fa, ca)
    pa, _ = _world(fa, ca)
    hits = []
    for q in pts:
        w = _from_part(q, cb)
        w = w - na * float(np.dot(w - pa, na))          # onto plane a
        if _inside_face(fa.shape, _to_part(w, ca), tol.distance / MM):
            hits.append(w)
    if not hits:
        return 0.0, None
    return fb.area * len(hits) / len(pts), np.mean(hits, axis=0)


def _axis_overlap(fa: Feature, pa: np.ndarray, da: np.ndarray, fb: Feature, pb: np.ndarray) -> tuple[float, float]:
    """(overlap length [m], its midpoint parameter along da from pa) of two coaxial faces' extents."""
    a0, a1 = fa.extent
    sb = float(np.dot(pb - pa, da))
    b0, b1 = sorted((sb + fb.extent[0] * 1.0, sb + fb.extent[1] * 1.0))
    lo, hi = max(a0, b0), min(a1, b1)
    return hi - lo, 0.5 * (lo + hi)


def _line_dist(p: np.ndarray, q: np.ndarray, d: np.ndarray) -> float:
    v = p - q
    return float(np.linalg.norm(v - d * np.dot(d, v)))


def _parallel(da: np.ndarray, db: np.ndarray, tol: Tolerances) -> bool:
    return abs(float(np.dot(da, db))) >= math.cos(tol.angle)


def _entity(c: StepComponent, ref: str, p: np.ndarray, d: np.ndarray, r1: float = 0.0, r2: float = 0.0) -> MateEntity:
    return MateEntity(c.name, ref, np.asarray(p, float), np.asarray(d, float), float(r1), float(r2))


# ------------------------------------------------------------------ one pair
def _pair(ca: StepComponent, cb: StepComponent, tol: Tolerances) -> list[tuple[str, str, list, float, tuple, str]]:
    """Contacts between two components: (type, alignment, [entity a, entity b], confidence, sources, note)."""
    out = []
    fa_all, fb_all = ca.part.faces(), cb.part.faces()
    for fa in fa_all:
        pa, da = _world(fa, ca)
        for fb in fb_all:
            pb, db = _world(fb, cb)
            src = (fa.describe(), fb.describe())
            if fa.kind == fb.kind == "plane":
                if float(np.dot(da, db)) > -math.cos(tol.angle):
                    continue
                gap = abs(float(np.dot(pb - pa, da)))
                if gap > tol.distance:
                    continue
                area, centre = _plane_overlap(fa, ca, fb, cb, tol)
                if area < tol.min_overlap ** 2 or centre is None:
                    continue
                conf = max(0.05, 1.0 - 0.5 * gap / tol.distance) * (1.0 if area >= 0.05 * min(fa.area, fb.area)
                                                                     else 0.7)
                out.append(("coincident", "anti_aligned",
                            [_entity(ca, "plane", centre, da), _entity(cb, "plane", centre, db)], conf, src,
                            f"contact area {area / MM ** 2:.4g} mm^2"))
            elif fa.kind == fb.kind and fa.kind in ("cylinder", "cone"):
                if not _parallel(da, db, tol) or _line_dist(pb, pa, da) > tol.distance:
                    continue
                overlap, tmid = _axis_overlap(fa, pa, da, fb, pb)
                p_mid = pa + da * tmid
                align = "aligned" if float(np.dot(da, db)) > 0 else "anti_aligned"
                if fa.hole and fb.hole:
                    # stacked bores: adjacent along the axis (a gap up to the fit tolerance), equal radii
                    if fa.kind == "cylinder" and overlap > -tol.fit and abs(fa.radius1 - fb.radius1) <= tol.fit:
                        out.append(("concentric", align, [_entity(ca, "cylinder", p_mid, da, fa.radius1),
                                                          _entity(cb, "cylinder", p_mid, db, fb.radius1)], 0.5, src,
                                    "coaxial bores (aligned, no contact)"))
                    continue
                if fa.hole == fb.hole or overlap < tol.min_overlap:
                    continue      # two shafts: coaxial by chance, no contact; or no common length
                hole, shaft = (fa, fb) if fa.hole else (fb, fa)
                if fa.kind == "cylinder":
                    clr = hole.radius1 - shaft.radius1
                    if clr > tol.fit or clr < -tol.interference:
                        continue
                    conf = 1.0 - 0.5 * max(0.0, clr) / tol.fit
                    out.append(("concentric", align, [_entity(ca, "cylinder", p_mid, da, fa.radius1),
                                                      _entity(cb, "cylinder", p_mid, db, fb.radius1)], conf, src,
                                fit_description(hole.radius1, shaft.radius1)))
                else:
                    cone = _cone_contact(fa, pa, da, fb, pb, db, tol)
                    if cone is None:
                        continue
                    apex, conf = cone
                    ra = 0.5 * (fa.radius1 + fa.radius2)
                    rb = 0.5 * (fb.radius1 + fb.radius2)
                    out.append(("concentric", align, [_entity(ca, "cone", p_mid, da, fa.radius1, fa.radius2),
                                                      _entity(cb, "cone", p_mid, db, fb.radius1, fb.radius2)], conf,
                                src, "conical seat (taper)"))
                    out.append(("coincident", "closest", [_entity(ca, "point", apex, np.zeros(3)),
                                                          _entity(cb, "point", apex, np.zeros(3))], conf, src,
                                f"cone apices coincide (mean radii {ra / MM:.3f} / {rb / MM:.3f} mm)"))
            elif fa.kind == fb.kind == "sphere":
                if float(np.linalg.norm(pb - pa)) > tol.distance or fa.hole == fb.hole:
                    continue
                hole, ball = (fa, fb) if fa.hole else (fb, fa)
                clr = hole.radius1 - ball.radius1
                if clr > tol.fit or clr < -tol.interference:
                    continue
                out.append(("concentric", "closest", [_entity(ca, "sphere", pa, np.zeros(3), fa.radius1),
                                                      _entity(cb, "sphere", pb, np.zeros(3), fb.radius1)],
                            1.0 - 0.5 * max(0.0, clr) / tol.fit, src,
                            f"spherical seat, {fit_description(hole.radius1, ball.radius1)}"))
            elif {fa.kind, fb.kind} in ({"plane", "cylinder"}, {"plane", "sphere"}):
                t = _tangent(fa, ca, pa, da, fb, cb, pb, db, tol)
                if t is not None:
                    ents, note = t
                    out.append(("tangent", "closest", ents, 0.9, src, note))
    return out


def _cone_contact(fa: Feature, pa, da, fb: Feature, pb, db, tol: Tolerances) -> tuple[np.ndarray, float] | None:
    """(apex [m], confidence) when two coaxial cones of one half angle lie on one surface, else None."""
    def apex_half(f: Feature, p, d):
        t0, t1 = f.extent
        r0, r1 = f.radius1, f.radius2
        if abs(r1 - r0) < 1e-12 or t1 - t0 < 1e-12:
            return None
        k = (r1 - r0) / (t1 - t0)                    # radius growth along d
        t_apex = t0 - r0 / k
        return p + d * t_apex, math.atan(abs(k))
    a, b = apex_half(fa, pa, da), apex_half(fb, pb, db)
    if a is None or b is None or fa.hole == fb.hole:
        return None
    if abs(a[1] - b[1]) > tol.angle or float(np.linalg.norm(a[0] - b[0])) > tol.fit / max(math.sin(a[1]), 1e-3):
        return None
    return 0.5 * (a[0] + b[0]), 1.0


def _tangent(fa: Feature, ca: StepComponent, pa, da, fb: Feature, cb: StepComponent, pb, db, tol: Tolerances):
    """A shaft / ball on a plane: ([plane entity, curved entity] in the pair's order, note) or None."""
    if fa.kind == "plane":
        fp, cp, pp, dp, fc, cc, pc, dc, first_plane = fa, ca, pa, da, fb, cb, pb, db, True
    else:
        fp, cp, pp, dp, fc, cc, pc, dc, first_plane = fb, cb, pb, db, fa, ca, pa, da, False
    if fc.hole:
        return None
    r = fc.radius1
    if fc.kind == "cylinder" and abs(float(np.dot(dc, dp))) > math.sin(tol.angle):
        return None
    h = float(np.dot(pc - pp, dp))
    if abs(h - r) > tol.distance:
        return None
    contact = pc - dp * r
    if not _inside_face(fp.shape, _to_part(contact, cp), tol.distance / MM):
        return None
    if fc.kind == "cylinder" and not _inside_face(fc.shape, _to_part(contact, cc), 1e-3):
        return None
    ep = _entity(cp, "plane", contact, dp)
    ec = _entity(cc, fc.kind, pc, dc, r)
    return ([ep, ec] if first_plane else [ec, ep]), f"{fc.kind} r {r / MM:.3f} mm on a plane"


# ------------------------------------------------------------------ all pairs
def infer_mates(asm: StepAssembly, tol: Tolerances | None = None) -> list[InferredMate]:
    """Every contact mate of the assembly (see module doc), in component order, named per type."""
    tol = tol or Tolerances()
    comps = list(asm.components.values())
    boxes = [_bbox(c, 2 * tol.distance) for c in comps]
    counts: dict[str, int] = {}
    out: list[InferredMate] = []
    for i, ca in enumerate(comps):
        for j in range(i + 1, len(comps)):
            cb = comps[j]
            (lo1, hi1), (lo2, hi2) = boxes[i], boxes[j]
            if np.any(np.minimum(hi1, hi2) < np.maximum(lo1, lo2)):
                continue
            found = _pair(ca, cb, tol)
            # concentric first, then coincident, tangent: the order a designer adds them in
            rank = {"concentric": 0, "coincident": 1, "tangent": 2}
            for mtype, align, ents, conf, src, note in sorted(found, key=lambda x: rank[x[0]]):
                counts[mtype] = counts.get(mtype, 0) + 1
                name = f"{mtype.capitalize()}{counts[mtype]}"
                m = Mate(name, mtype, align, False, (ents[0], ents[1]), None, None,
                         contact=not note.startswith("coaxial bores"))
                out.append(InferredMate(m, float(min(1.0, max(0.0, conf))), src, note))
    return out
