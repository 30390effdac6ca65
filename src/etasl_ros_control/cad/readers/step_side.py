"""The side file of a STEP assembly (``<file>.step.yaml``): base part, grasp frames, tolerances, mates by name.

Geometry alone can leave a mate open (a peg that does not touch the hole
bottom: how deep is it?) or find one that is not meant. The side file, next
to the STEP file as ``<name>.step.yaml`` (``<name>.stp.yaml``) or given with
``--side``, says::

    units: {length: mm, angle: deg}       # of this file (default m, rad)
    base: block                           # reference part (default: the first component)
    tolerances: {distance: 0.01, angle: 0.1, fit: 0.5, interference: 0.01}   # inference, optional
    select_tolerance: 0.1                 # a selector point within this of its entity (default 0.1 mm)
    components:
      peg1: {grasp: {position: [0, 0, -105]}, insertion_direction: [0, 0, -1]}
    ignore: [Coincident3]                 # inferred mates to drop
    mates:                                # mates by name (a name of an inferred mate replaces it)
      - name: Distance1
        type: distance                    # any mate type of the neutral format
        alignment: closest                # default closest
        value: 5                          # default: measured in the assembled state
        flipped: false                    # default: the side measured in the assembled state
        entities:
          - {component: block, face: hole1_bottom}                 # a face label of the STEP file
          - {component: peg1, kind: circle, point: [25, 0, -15]}   # or an entity kind and a point on it

Selector points are in the assembly frame (as the CAD shows them); a circle
may be picked by its centre too. A selector must find exactly one entity:
none or two within ``select_tolerance`` is an error naming them. Every
error is a :class:`CadImportError` with the side file's line.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from ...rotations import rpy_to_matrix
from ...exceptions import CadImportError
from .inference import Tolerances
from ..model.assembly import MATE_TYPES, ALIGNMENTS, MateEntity, quat_to_matrix, unit
from .step_reader import MAX_COORDINATE_MM, MM, Feature, StepAssembly, StepComponent, feature_in_assembly

__all__ = ["StepSide", "NamedMate", "load_step_side", "side_file_for_step", "resolve_selector", "KINDS"]

KINDS = ("plane", "cylinder", "cone", "sphere", "circle", "line", "point")
_KEYS = {"units", "base", "tolerances", "select_tolerance", "components", "ignore", "mates", "assembly"}
_COMP_KEYS = {"grasp", "insertion_direction", "fixed"}
_MATE_KEYS = {"name", "type", "alignment", "value", "flipped", "entities"}
_ENT_KEYS = {"component", "face", "edge", "kind", "point"}
_TOL_KEYS = {"distance", "angle", "fit", "interference", "min_overlap"}


@dataclasses.dataclass
class NamedMate:
    """A mate of the side file, its entities still as selectors (resolved against the B-rep later)."""

    name: str
    type: str
    alignment: str
    value: float | None            #: SI (m / rad), None: measure
    flipped: bool | None           #: None: measure
    selectors: list[dict]          #: per entity: component, face|edge label or kind + point [m]
    line: int | None


@dataclasses.dataclass
class StepSide:
    """The parsed side file (SI units)."""

    path: str
    base: str | None = None
    tolerances: Tolerances = dataclasses.field(default_factory=Tolerances)
    select_tolerance: float = 1e-4
    grasp: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    insertion: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    fixed: dict[str, bool] = dataclasses.field(default_factory=dict)
    ignore: list[str] = dataclasses.field(default_factory=list)
    mates: list[NamedMate] = dataclasses.field(default_factory=list)
    lines: dict[tuple, int] = dataclasses.field(default_factory=dict)

    def line(self, *key: Any) -> int | None:
        k = tuple(key)
        while k not in self.lines and k:
            k = k[:-1]
        return self.lines.get(k)


def side_file_for_step(path: str | Path) -> Path:
    """The default side file of a STEP file: ``<file>.yaml`` next to it (``pegbar.step.yaml``)."""
    p = Path(path)
    return p.with_name(p.name + ".yaml")


def _finite(v: Any, n: int, scale: float, side: StepSide, key: tuple, what: str, length: bool = True) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float).reshape(n)
    except (TypeError, ValueError):
        raise CadImportError(side.path, side.line(*key), f"{what}: expected {n} numbers, got {v!r}") from None
    if not np.all(np.isfinite(a)):
        raise CadImportError(side.path, side.line(*key), f"{what}: non-finite value {v!r}")
    a = a * scale
    if length and np.any(np.abs(a) > MAX_COORDINATE_MM * MM):
        raise CadImportError(side.path, side.line(*key), f"{what}: {v!r} is beyond {MAX_COORDINATE_MM:.0e} mm")
    return a


def _scalar(v: Any, scale: float, side: StepSide, key: tuple, what: str, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CadImportError(side.path, side.line(*key), f"{what}: '{v}' is not a number")
    x = float(v)
    if not math.isfinite(x) or abs(x * scale) > MAX_COORDINATE_MM * MM and scale != 1.0:
        raise CadImportError(side.path, side.line(*key), f"{what}: {v!r} is not finite or absurd")
    if positive and not x > 0:
        raise CadImportError(side.path, side.line(*key), f"{what}: must be > 0, got {v!r}")
    return x * scale


def _pose(d: Any, ls: float, ang: float, side: StepSide, key: tuple, what: str) -> np.ndarray:
    if not isinstance(d, dict) or not set(d) <= {"position", "quaternion", "rpy"} or \
            {"quaternion", "rpy"} <= set(d):
        raise CadImportError(side.path, side.line(*key), f"{what}: expected position and quaternion or rpy")
    T = np.eye(4)
    if "position" in d:
        T[:3, 3] = _finite(d["position"], 3, ls, side, key + ("position",), f"{what} position")
    if "quaternion" in d:
        q = _finite(d["quaternion"], 4, 1.0, side, key + ("quaternion",), f"{what} quaternion", False)
        if np.linalg.norm(q) < 1e-9:
            raise CadImportError(side.path, side.line(*key, "quaternion"), f"{what}: zero quaternion")
        T[:3, :3] = quat_to_matrix(q)
    elif "rpy" in d:
        T[:3, :3] = rpy_to_matrix(_finite(d["rpy"], 3, ang, side, key + ("rpy",), f"{what} rpy", False))
    return T


def _comp_namer(side: StepSide, components: list[str]):
    def comp_name(v: Any, key: tuple) -> str:
        if not isinstance(v, str) or v not in components:
            raise CadImportError(side.path, side.line(*key), f"unknown component {v!r}; components: "
                                                             f"{', '.join(components)}")
        return v
    return comp_name


def _side_components(side: StepSide, comps: Any, ls: float, ang: float, comp_name) -> None:
    """``components:``: grasp frames, insertion directions, fixed flags."""
    path = side.path
    if not isinstance(comps, dict):
        raise CadImportError(path, side.line("components"), "components must be a mapping name -> settings")
    for c, sc in comps.items():
        comp_name(c, ("components", c))
        if not isinstance(sc, dict) or not set(sc) <= _COMP_KEYS:
            raise CadImportError(path, side.line("components", c), f"component '{c}': keys among "
                                                                   f"{sorted(_COMP_KEYS)}")
        if "grasp" in sc:
            side.grasp[c] = _pose(sc["grasp"], ls, ang, side, ("components", c, "grasp"), f"component '{c}' grasp")
        if sc.get("insertion_direction") is not None:
            v = _finite(sc["insertion_direction"], 3, 1.0, side, ("components", c, "insertion_direction"),
                        f"component '{c}' insertion_direction", False)
            try:
                side.insertion[c] = unit(v)
            except ValueError as e:
                raise CadImportError(path, side.line("components", c, "insertion_direction"),
                                     f"component '{c}' insertion_direction: {e}") from None
        if "fixed" in sc:
            if not isinstance(sc["fixed"], bool):
                raise CadImportError(path, side.line("components", c, "fixed"), f"component '{c}': fixed must be "
                                                                               "true or false")
            side.fixed[c] = sc["fixed"]


def _side_selector(side: StepSide, name: str, j: int, e: Any, ek: tuple, ls: float, comp_name) -> dict[str, Any]:
    """One mate entity of the side file: a face / edge label, or a kind and a point."""
    path = side.path
    if not isinstance(e, dict) or not set(e) <= _ENT_KEYS or "component" not in e:
        raise CadImportError(path, side.line(*ek), f"mate '{name}' entity {j}: needs component and face, "
                                                   "edge or kind + point")
    sel: dict[str, Any] = {"component": comp_name(e["component"], ek + ("component",)), "line": side.line(*ek)}
    given = [k for k in ("face", "edge") if k in e] + (["kind"] if "kind" in e or "point" in e else [])
    if len(given) != 1:
        raise CadImportError(path, side.line(*ek), f"mate '{name}' entity {j}: give exactly one of face, "
                                                   "edge, kind + point")
    if "face" in e or "edge" in e:
        k = "face" if "face" in e else "edge"
        if not isinstance(e[k], str):
            raise CadImportError(path, side.line(*ek, k), f"mate '{name}' entity {j}: {k} label must be a "
                                                          "string")
        sel[k] = e[k]
    else:
        if e.get("kind") not in KINDS or "point" not in e:
            raise CadImportError(path, side.line(*ek), f"mate '{name}' entity {j}: kind must be one of "
                                                       f"{', '.join(KINDS)}, with a point")
        sel["kind"] = e["kind"]
        sel["point"] = _finite(e["point"], 3, ls, side, ek + ("point",), f"mate '{name}' entity {j} point")
    return sel


def _side_mate(side: StepSide, i: int, m: Any, ls: float, ang: float, comp_name, seen: dict) -> NamedMate:
    """One entry of ``mates:`` (a name used twice names both lines)."""
    path = side.path
    key = ("mates", i)
    if not isinstance(m, dict) or not set(m) <= _MATE_KEYS or not {"name", "type", "entities"} <= set(m):
        raise CadImportError(path, side.line(*key), f"mate {i}: needs name, type, entities (keys among "
                                                    f"{sorted(_MATE_KEYS)})")
    name = m["name"]
    if not isinstance(name, str) or not name:
        raise CadImportError(path, side.line(*key, "name"), f"mate {i}: name must be a string")
    if name in seen:
        raise CadImportError(path, side.line(*key, "name"), f"mate '{name}' named twice (lines {seen[name]} and "
                                                            f"{side.line(*key, 'name')})")
    seen[name] = side.line(*key, "name")
    if m["type"] not in MATE_TYPES.values():
        raise CadImportError(path, side.line(*key, "type"), f"mate '{name}': unknown type {m['type']!r}; valid: "
                                                            f"{', '.join(MATE_TYPES.values())}")
    align = m.get("alignment", "closest")
    if align not in ALIGNMENTS.values():
        raise CadImportError(path, side.line(*key, "alignment"), f"mate '{name}': unknown alignment {align!r}")
    val = None
    if m.get("value") is not None:
        val = _scalar(m["value"], ang if m["type"] == "angle" else ls, side, key + ("value",),
                      f"mate '{name}' value")
    flipped = m.get("flipped")
    if flipped is not None and not isinstance(flipped, bool):
        raise CadImportError(path, side.line(*key, "flipped"), f"mate '{name}': flipped must be true or false")
    ents = m["entities"]
    if not isinstance(ents, list) or len(ents) != 2:
        raise CadImportError(path, side.line(*key, "entities"), f"mate '{name}': needs 2 entities")
    sels = [_side_selector(side, name, j, e, key + ("entities", j), ls, comp_name) for j, e in enumerate(ents)]
    return NamedMate(name, m["type"], align, val, flipped, sels, side.line(*key))


def load_step_side(path: str | Path, components: list[str]) -> StepSide:
    """Parse the side file at ``path`` for an assembly with ``components`` (names)."""
    from .neutral import load_yaml
    path = str(path)
    data, lines = load_yaml(path, "side file")
    side = StepSide(path, lines=lines)
    if data is None:
        return side
    if not isinstance(data, dict):
        raise CadImportError(path, 1, "side file must be a mapping")
    bad = sorted(set(map(str, data)) - _KEYS)
    if bad:
        raise CadImportError(path, side.line(bad[0]), f"unknown key(s) {bad}; valid: {sorted(_KEYS)}")
    units = data.get("units") or {}
    if not isinstance(units, dict) or units.get("length", "m") not in ("m", "mm") or \
            units.get("angle", "rad") not in ("rad", "deg") or not set(units) <= {"length", "angle"}:
        raise CadImportError(path, side.line("units"), f"units must be {{length: m|mm, angle: rad|deg}}, got "
                                                       f"{units!r}")
    ls = 1.0 if units.get("length", "m") == "m" else MM
    ang = 1.0 if units.get("angle", "rad") == "rad" else math.pi / 180.0
    comp_name = _comp_namer(side, components)
    if data.get("base") is not None:
        side.base = comp_name(data["base"], ("base",))
    tol = data.get("tolerances") or {}
    if not isinstance(tol, dict) or not set(tol) <= _TOL_KEYS:
        raise CadImportError(path, side.line("tolerances"), f"tolerances: keys among {sorted(_TOL_KEYS)}")
    kw = {k: _scalar(v, ang if k == "angle" else ls, side, ("tolerances", k), f"tolerance {k}", positive=True)
          for k, v in tol.items()}
    side.tolerances = Tolerances(**kw)
    if "select_tolerance" in data:
        side.select_tolerance = _scalar(data["select_tolerance"], ls, side, ("select_tolerance",),
                                        "select_tolerance", positive=True)
    _side_components(side, data.get("components") or {}, ls, ang, comp_name)
    ign = data.get("ignore") or []
    if not isinstance(ign, list) or not all(isinstance(x, str) for x in ign):
        raise CadImportError(path, side.line("ignore"), "ignore must be a list of inferred mate names")
    side.ignore = list(ign)
    mates = data.get("mates") or []
    if not isinstance(mates, list):
        raise CadImportError(path, side.line("mates"), "mates must be a list")
    seen: dict[str, int | None] = {}
    side.mates.extend(_side_mate(side, i, m, ls, ang, comp_name, seen) for i, m in enumerate(mates))
    return side


# ------------------------------------------------------------------ selectors
def _distance_mm(shape_mm: Any, p_mm: np.ndarray) -> float:
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
    from OCP.BRepExtrema import BRepExtrema_DistShapeShape
    from OCP.gp import gp_Pnt
    v = BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p_mm))).Vertex()
    d = BRepExtrema_DistShapeShape(v, shape_mm)
    return float(d.Value()) if d.IsDone() else math.inf


def resolve_selector(side: StepSide, sel: dict, comp: StepComponent, what: str) -> tuple[Feature, MateEntity]:
    """The one feature a selector names, and its mate entity (assembly frame)."""
    feats = comp.part.features
    if "face" in sel or "edge" in sel:
        topo = "face" if "face" in sel else "edge"
        hit = [f for f in feats if f.topo == topo and f.label == sel[topo]]
        if not hit:
            labels = sorted({f.label for f in feats if f.topo == topo and f.label})
            raise CadImportError(side.path, sel["line"], f"{what}: component '{comp.name}' has no {topo} labelled "
                                                         f"'{sel[topo]}'; its {topo} labels: "
                                                         f"{', '.join(labels) or '(none)'}")
        if len(hit) > 1:
            raise CadImportError(side.path, sel["line"], f"{what}: label '{sel[topo]}' names "
                                                         f"{len(hit)} {topo}s of '{comp.name}'")
        f = hit[0]
        if f.kind == "other":
            raise CadImportError(side.path, sel["line"], f"{what}: {f.describe()} is not a plane, cylinder, cone, "
                                                         "sphere, circle, line or point")
    else:
        R, t = comp.T_asm_comp[:3, :3], comp.T_asm_comp[:3, 3]
        p_mm = (R.T @ (sel["point"] - t)) / MM
        tol_mm = side.select_tolerance / MM
        cands = []
        for f in feats:
            if f.kind != sel["kind"]:
                continue
            d = _distance_mm(f.shape, p_mm)
            if f.kind == "circle":
                d = min(d, float(np.linalg.norm(f.point / MM - p_mm)))
            cands.append((d, f))
        cands.sort(key=lambda x: x[0])
        near = [f for d, f in cands if d <= tol_mm]
        if not near:
            best = "; nearest: " + ", ".join(f"{f.describe()} at {d:.3g} mm" for d, f in cands[:2]) if cands else ""
            raise CadImportError(side.path, sel["line"], f"{what}: no {sel['kind']} of '{comp.name}' within "
                                                         f"{tol_mm:.3g} mm of {np.round(sel['point'] / MM, 6).tolist()} "
                                                         f"mm{best}")
        if len(near) > 1:
            raise CadImportError(side.path, sel["line"], f"{what}: ambiguous, {near[0].describe()} and "
                                                         f"{near[1].describe()} are both within {tol_mm:.3g} mm; "
                                                         "use a face label or a point off the shared edge")
        f = near[0]
    p, d = feature_in_assembly(f, comp.T_asm_comp)
    return f, MateEntity(comp.name, f.kind, p, d, f.radius1, f.radius2)
