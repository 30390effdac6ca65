"""STEP assemblies (AP203/AP214/AP242) read with Open CASCADE (cadquery-ocp): tree, placements, B-rep features.

:func:`read_step` returns a :class:`StepAssembly`: the XCAF assembly tree
flattened into components (instance name, part, placement ``T_asm_comp``,
colour) and, per part, its B-rep faces and edges classified into the mate
model's entities (:class:`Feature`), in the *part frame*:

* planar face: point (centroid) and unit normal out of the material;
* cylindrical / conical face: a point on the axis (mid extent), axis
  direction, radius (cone: radius at both ends, ``radius1`` at the start of
  the axis extent), ``hole`` True when the material is outside the surface
  (a bore) and False for a shaft (from the face orientation);
* spherical face: centre, radius, ``hole`` (a socket) or not (a ball);
* circular edge: centre, axis, radius; straight edge: midpoint, direction;
* vertex: point.

Units: Open CASCADE converts the file's length unit (mm, m, inch ...) to its
session unit, set to mm here; everything returned is in metres (converted
at this boundary, once). Numbers beyond :data:`MAX_COORDINATE_MM` or not
finite are rejected with the file line, as is anything the syntax check
(:func:`check_step_syntax`) finds wrong: every error is a
:class:`CadImportError` with file and line; nothing is half-read.
"""
from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ...exceptions import CadImportError
from .occ_child import read_in_child

__all__ = ["Feature", "StepPart", "StepComponent", "StepAssembly", "read_step", "check_step_syntax",
           "MAX_COORDINATE_MM", "MM", "feature_in_assembly"]

MM = 1e-3                      #: [m] per mm (Open CASCADE's session unit)
MAX_COORDINATE_MM = 1e6        #: a coordinate beyond this [mm] (1 km) is taken as a broken file
_LENGTH_UNITS_MM = {"MILLI": 1.0, "CENTI": 10.0, "DECI": 100.0, "": 1000.0, "KILO": 1e6, "MICRO": 1e-3}
_CONVERSION_MM = {"INCH": 25.4, "FOOT": 304.8, "YARD": 914.4, "MILE": 1609344.0}


@dataclasses.dataclass
class Feature:
    """One classified B-rep entity of a part, in the part frame [m].

    Attributes:
        kind: plane, cylinder, cone, sphere, circle, line, point (or other: not a mate entity).
        index: index of the face / edge / vertex in the part (exploration order, from 0).
        topo: "face", "edge" or "vertex".
        label: the face's name in the STEP file, if it has one.
        point: plane centroid, axis point, sphere / circle centre, edge midpoint, vertex [m].
        direction: unit plane normal (out of the material), axis, edge direction; zeros for points.
        radius1, radius2: radii [m] (cylinder: radius1; cone: at the start / end of the axis extent).
        hole: True for a bore / socket (material outside), False for a shaft / ball, None otherwise.
        extent: (t0, t1) [m] of the face along the axis measured from ``point`` (cylinders, cones).
        area: face area [m^2] (edges: length [m]).
        shape: the Open CASCADE face / edge / vertex (mm, part frame).
    """

    kind: str
    index: int
    topo: str
    label: str | None
    point: np.ndarray
    direction: np.ndarray
    radius1: float = 0.0
    radius2: float = 0.0
    hole: bool | None = None
    extent: tuple[float, float] = (0.0, 0.0)
    area: float = 0.0
    shape: Any = None

    def describe(self) -> str:
        """A short name for reports: ``face 3 'hole1_wall' (cylinder r 10 mm, hole)``."""
        lab = f" '{self.label}'" if self.label else ""
        extra = ""
        if self.kind in ("cylinder", "sphere", "circle"):
            extra = f" r {self.radius1 / MM:.6g} mm"
        if self.hole is not None:
            extra += ", hole" if self.hole else ", shaft" if self.kind != "sphere" else ", ball"
        return f"{self.topo} {self.index}{lab} ({self.kind}{extra})"


@dataclasses.dataclass
class StepPart:
    """A part (shape definition) of the file: its solid in its own frame (mm) and its features [m]."""

    name: str
    shape: Any
    features: list[Feature]
    color: tuple[float, float, float] | None = None

    def faces(self) -> list[Feature]:
        return [f for f in self.features if f.topo == "face"]

    def by_label(self, label: str) -> list[Feature]:
        return [f for f in self.features if f.label == label]


@dataclasses.dataclass
class StepComponent:
    """An instance of a part placed in the assembly (``T_asm_comp``: part frame in the assembly frame, m)."""

    name: str
    part: StepPart
    T_asm_comp: np.ndarray
    color: tuple[float, float, float] | None = None


@dataclasses.dataclass
class StepAssembly:
    """A STEP assembly flattened to its leaf components, in file order."""

    name: str
    components: dict[str, StepComponent]
    source: str
    notes: list[str] = dataclasses.field(default_factory=list)
    #: name -> (line, "#id ENTITY") of the entity naming a component or part (for error messages)
    entities: dict[str, tuple[int, str]] = dataclasses.field(default_factory=dict)

    def line_of(self, name: str) -> int | None:
        return self.entities.get(name, (None, ""))[0]

    def entity_of(self, name: str) -> str:
        """``entity #468 NEXT_ASSEMBLY_USAGE_OCCURRENCE 'door'`` (or the name alone when the file does not say)."""
        e = self.entities.get(name)
        return f"entity {e[1]} '{name}'" if e else f"'{name}'"


def feature_in_assembly(f: Feature, T_asm_comp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(point, direction) of a part-frame feature in the assembly frame."""
    R, p = T_asm_comp[:3, :3], T_asm_comp[:3, 3]
    return R @ f.point + p, R @ f.direction


# ------------------------------------------------------------------ syntax pre-check (file:line)
_ENTITY = re.compile(r"^#\d+\s*=\s*(\(|[A-Z_][A-Z0-9_]*\s*\()", re.S)
_NUMBER = re.compile(r"(?<![#A-Za-z0-9_.'])[-+]?(?:\d+\.\d*|\d*\.\d+|\d+)(?:[eE][-+]?\d+)?(?![A-Za-z0-9_'])")


_HEAD = re.compile(r"#(\d+)\s*=\s*([A-Z_][A-Z0-9_]*)?", re.S)
_NAMED = re.compile(r"^#(\d+)\s*=\s*(PRODUCT|NEXT_ASSEMBLY_USAGE_OCCURRENCE)\s*\(\s*'((?:[^']|'')*)'\s*,"
                    r"\s*'((?:[^']|'')*)'", re.S)


def entity_name(stmt: str) -> str:
    """``#12 CARTESIAN_POINT`` of a data statement (``#12`` for a complex entity, '' when it has no id)."""
    m = _HEAD.search(stmt)
    if not m:
        return ""
    return f"#{m.group(1)}" + (f" {m.group(2)}" if m.group(2) else "")


def _in_entity(stmt: str, reason: str) -> str:
    e = entity_name(stmt)
    return f"entity {e}: {reason}" if e else reason


_SPLIT = re.compile(r"'(?:[^']|'')*'|/\*.*?\*/|;|'|/\*", re.S)


def _statements(text: str, path: str) -> list[tuple[int, str]]:
    """Split ``text`` into (first line, statement) at the ';' outside strings and comments (regex scan)."""
    out: list[tuple[int, str]] = []
    parts: list[str] = []
    pos = 0                  # start of the text not yet in a statement
    line = 1                 # line number at ``pos``
    start_line = None        # line of the current statement's first character

    def take(a: int, b: int) -> None:
        nonlocal start_line
        chunk = text[a:b]
        if start_line is None and chunk.strip():
            lead = len(chunk) - len(chunk.lstrip())
            start_line = line + text.count("\n", pos, a + lead)
        parts.append(chunk)
    for m in _SPLIT.finditer(text):
        tok = m.group()
        if tok in ("'", "/*"):
            what = "string" if tok == "'" else "comment"
            raise CadImportError(path, line + text.count("\n", pos, m.start()), f"unterminated {what}")
        if tok.startswith("/*"):
            take(pos, m.start())
            parts.append("\n" * tok.count("\n"))
        elif tok == ";":
            take(pos, m.start())
            stmt = "".join(parts).strip()
            body = re.sub(r"'(?:[^']|'')*'", "''", stmt)
            opened = body.count("(") - body.count(")")
            if opened:
                # more '(' than ')': this ';' came too early (a stray line); more ')': the statement is wrong
                at = line + text.count("\n", pos, m.start()) if opened > 0 else start_line
                raise CadImportError(path, at, _in_entity(stmt, "unbalanced parentheses" + (
                    " (a ';' inside an entity?)" if opened > 0 else "")))
            out.append((start_line or line, stmt))
            parts, start_line = [], None
        else:
            continue                                  # a string: part of the statement, taken later
        line += text.count("\n", pos, m.end())
        pos = m.end()
    take(pos, len(text))
    if "".join(parts).strip():
        raise CadImportError(path, start_line, _in_entity("".join(parts), "statement without ';' (file truncated?)"))
    return out


_TOKEN = re.compile(r"""(?P<ws>\s+)|(?P<str>'(?:[^']|'')*')|(?P<bin>"[0-9A-Fa-f]*")|(?P<ref>\#\d+)|"""
                    r"(?P<enum>\.[A-Za-z_][A-Za-z0-9_]*\.)|(?P<num>[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)|"
                    r"(?P<kw>[A-Za-z_][A-Za-z0-9_\-]*)|(?P<p>[(),=$*])")
_VALUE = {"str", "bin", "ref", "enum", "num", "$", "*"}


_VAL = r"""(?:'(?:[^']|'')*'|"[0-9A-Fa-f]*"|\#\d+|\.[A-Za-z_][A-Za-z0-9_]*\.|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|\$|\*)"""
_FAST = re.compile(r"\#\d+\s*=\s*(?:(?:" + _VAL + r"(?=\s*[,)])|[A-Za-z_][A-Za-z0-9_\-]*(?=\s*\()|\((?!\s*,)"
                   r"|\)(?!\s*(?:['\"#.\d$*+-]))|,(?!\s*[,)]))\s*)*", re.S)


def _check_tokens(path: str, line0: int, stmt: str) -> None:
    """Token-level check of one data statement: every token known, values separated by commas, keywords
    followed by '(' (so a stray line inside a multi-line entity is found at its own line)."""
    if _FAST.fullmatch(stmt):
        return                                   # one regex pass; the token walk below finds where it fails
    pos = 0
    prev = None
    prev_line = line0
    n = len(stmt)
    while pos < n:
        m = _TOKEN.match(stmt, pos)
        line = line0 + stmt.count("\n", 0, pos)
        if not m:
            raise CadImportError(path, line, f"unexpected characters '{stmt[pos:pos + 20].strip()}'")
        kind = m.lastgroup
        pos = m.end()
        if kind == "ws":
            continue
        if kind == "p":
            kind = m.group()
        if prev == "kw" and kind != "(":
            raise CadImportError(path, prev_line, "a keyword not followed by '(' (a stray word?)")
        bad = (prev in _VALUE and (kind in _VALUE or kind in ("(", "kw"))) or \
              (prev == ")" and kind in _VALUE) or (prev in ("(", ",") and kind in (",", ")") and
                                                   not (prev == "(" and kind == ")"))
        if bad:
            raise CadImportError(path, line, f"'{m.group()[:20]}' where a ',' or ')' belongs")
        prev, prev_line = kind, line
    if prev == "kw":
        raise CadImportError(path, prev_line, "a keyword not followed by '('")


def _check_magic(path: str, text: str) -> None:
    """A STEP file (ISO 10303-21) starts with ``ISO-10303-21;`` (after comments); anything else is not one."""
    head = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group().count("\n"), text[:65536], flags=re.S)
    body = head.lstrip()
    if body.startswith("ISO-10303-21"):
        return
    line = head[:len(head) - len(body)].count("\n") + 1
    first = body.splitlines()[0][:40] if body else ""
    raise CadImportError(path, line, "not a STEP file: an ISO 10303-21 file starts with 'ISO-10303-21;'"
                                     + (f", this one with '{first}'" if first else ", this one is empty"))


@dataclasses.dataclass
class _DataScan:
    """What the DATA section's statements say: ids (line), points, length units, named entities."""

    ids: dict[str, int] = dataclasses.field(default_factory=dict)
    points: list[tuple[int, str]] = dataclasses.field(default_factory=list)
    length_units: dict[str, float] = dataclasses.field(default_factory=dict)   #: entity id -> mm per unit
    context_units: list[str] = dataclasses.field(default_factory=list)         #: ids the contexts use
    names: dict[str, tuple[int, str]] = dataclasses.field(default_factory=dict)  #: product / instance name

    def unit_mm(self) -> float:
        used = [self.length_units[r] for r in self.context_units if r in self.length_units] \
            or list(self.length_units.values()) or [1.0]
        return max(used)


def _check_data_statement(path: str, ln: int, s: str, scan: _DataScan) -> None:
    """One ``#id = ENTITY(...)`` statement: its form, tokens, unique id, finite numbers; records units, names."""
    if not _ENTITY.match(s):
        raise CadImportError(path, ln, f"not an entity instance '#id = NAME(...)': '{s[:60]}'")
    if not s.endswith(")"):
        raise CadImportError(path, ln, f"entity does not end with ')': '{s[-40:]}'")
    _check_tokens(path, ln, s)
    eid = s.split("=", 1)[0].strip()
    if eid in scan.ids:
        raise CadImportError(path, ln, f"entity {eid} defined twice (first on line {scan.ids[eid]})")
    scan.ids[eid] = ln
    body = re.sub(r"'(?:[^']|'')*'", "''", s)
    for tok in _NUMBER.findall(body):
        if not math.isfinite(float(tok)):
            raise CadImportError(path, ln, f"non-finite number {tok}")
    if "CARTESIAN_POINT" in body:
        scan.points.append((ln, body))
    if "LENGTH_UNIT" in body:
        m = re.search(r"SI_UNIT\s*\(\s*(?:\.(\w+)\.|\$)\s*,\s*\.METRE\.\s*\)", body)
        conv = re.search(r"CONVERSION_BASED_UNIT\s*\(\s*'([^']*)'", s)
        if conv:
            scan.length_units[eid] = _CONVERSION_MM.get(conv.group(1).strip().upper(), 1.0)
        elif m:
            scan.length_units[eid] = _LENGTH_UNITS_MM.get((m.group(1) or "").upper(), 1.0)
    g = re.search(r"GLOBAL_UNIT_ASSIGNED_CONTEXT\s*\(\s*\(([^)]*)\)", body)
    if g:
        scan.context_units += [r.strip() for r in g.group(1).split(",")]
    n = _NAMED.match(s)
    if n:
        # NEXT_ASSEMBLY_USAGE_OCCURRENCE(id, name, ...) names an instance, PRODUCT(id, name, ...) a part
        name = n.group(4) if n.group(2) == "NEXT_ASSEMBLY_USAGE_OCCURRENCE" else n.group(3)
        for key in {name, re.sub(r"[^A-Za-z0-9_]", "_", name)}:
            scan.names.setdefault(key, (ln, f"#{n.group(1)} {n.group(2)}"))


def _check_points(path: str, scan: _DataScan, unit_mm: float) -> None:
    for ln, body in scan.points:
        m = re.search(r"CARTESIAN_POINT\s*\(\s*''\s*,\s*\(([^)]*)\)", body)
        if not m:
            continue
        for tok in m.group(1).split(","):
            try:
                v = float(tok)
            except ValueError:
                raise CadImportError(path, ln, _in_entity(body, f"CARTESIAN_POINT coordinate '{tok.strip()}' is "
                                                                "not a number")) from None
            if abs(v) * unit_mm > MAX_COORDINATE_MM:
                raise CadImportError(path, ln, _in_entity(body, f"coordinate {tok.strip()} ({abs(v) * unit_mm:.3g} "
                                                                f"mm) is beyond {MAX_COORDINATE_MM:.0e} mm: not a "
                                                                "part of a robot cell"))


def check_step_syntax(path: str, text: str, names: dict[str, tuple[int, str]] | None = None) -> float:
    """Check the ISO 10303-21 structure of ``text``; returns the file's length unit in mm.

    Checks that it starts as a STEP file, the header and DATA sections, that every data statement
    is ``#id = ENTITY(...)`` with unique ids and balanced parentheses, that every number is finite
    and every CARTESIAN_POINT coordinate within :data:`MAX_COORDINATE_MM` (in the file's unit).
    ``names`` (filled when given): product and instance names -> (line, ``#id ENTITY``).

    Raises:
        CadImportError: with the line of the first wrong statement and its entity (``entity #12 ...:``).
    """
    if "\x00" in text:
        raise CadImportError(path, text[:text.index("\x00")].count("\n") + 1, "binary data (NUL byte) in a "
                                                                          "STEP file")
    _check_magic(path, text)
    stmts = _statements(text, path)
    if not stmts or stmts[0][1] != "ISO-10303-21":
        raise CadImportError(path, stmts[0][0] if stmts else 1, "not a STEP file (no 'ISO-10303-21;' first)")
    section = None
    seen_data = False
    scan = _DataScan()
    ended = False
    for ln, s in stmts[1:]:
        if ended:
            raise CadImportError(path, ln, _in_entity(s, "statement after END-ISO-10303-21"))
        if s in ("HEADER", "DATA"):
            if section is not None:
                raise CadImportError(path, ln, f"{s} inside section {section} (missing ENDSEC)")
            section = s
            seen_data |= s == "DATA"
        elif s == "ENDSEC":
            if section is None:
                raise CadImportError(path, ln, "ENDSEC outside a section")
            section = None
        elif s == "END-ISO-10303-21":
            ended = True
        elif section is None:
            raise CadImportError(path, ln, _in_entity(s, f"'{s[:40]}' outside HEADER / DATA"))
        elif section == "DATA":
            try:
                _check_data_statement(path, ln, s, scan)
            except CadImportError as e:
                raise CadImportError(path, e.line, _in_entity(s, e.reason)) from None
    if not seen_data:
        raise CadImportError(path, stmts[-1][0], "no DATA section")
    if section is not None or not ended:
        raise CadImportError(path, stmts[-1][0], _in_entity(stmts[-1][1], "file ends without ENDSEC / "
                                                                          "END-ISO-10303-21 (truncated?)"))
    unit_mm = scan.unit_mm()
    _check_points(path, scan, unit_mm)
    if names is not None:
        names.update(scan.names)
    return unit_mm


# ------------------------------------------------------------------ OCC helpers
def _vec(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()], dtype=float)


def _label_name(label) -> str | None:
    from OCP.TDataStd import TDataStd_Name
    n = TDataStd_Name()
    if label.FindAttribute(TDataStd_Name.GetID_s(), n):
        s = n.Get().ToExtString().strip()
        return s or None
    return None


def _matrix(trsf) -> np.ndarray:
    T = np.eye(4)
    for i in range(3):
        for j in range(3):
            T[i, j] = trsf.Value(i + 1, j + 1)
        T[i, 3] = trsf.Value(i + 1, 4)
    return T


def _color(ct, label, shape) -> tuple[float, float, float] | None:
    from OCP.Quantity import Quantity_Color
    from OCP.XCAFDoc import XCAFDoc_ColorGen, XCAFDoc_ColorSurf, XCAFDoc_ColorTool
    c = Quantity_Color()
    for kind in (XCAFDoc_ColorGen, XCAFDoc_ColorSurf):
        if XCAFDoc_ColorTool.GetColor_s(label, kind, c) or ct.GetColor(shape, kind, c):
            return (c.Red(), c.Green(), c.Blue())
    return None


def _normal_at(face, u: float, v: float) -> np.ndarray:
    """Unit normal of ``face`` at (u, v), out of the material (the face orientation applied)."""
    from OCP.BRepGProp import BRepGProp_Face
    from OCP.gp import gp_Pnt, gp_Vec
    P, N = gp_Pnt(), gp_Vec()
    BRepGProp_Face(face).Normal(u, v, P, N)
    n = _vec(N)
    return n / (np.linalg.norm(n) or 1.0)


def _classify_face(face, index: int, label: str | None) -> Feature:
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepGProp import BRepGProp
    from OCP.BRepTools import BRepTools
    from OCP.GeomAbs import GeomAbs_Cone, GeomAbs_Cylinder, GeomAbs_Plane, GeomAbs_Sphere
    from OCP.GProp import GProp_GProps
    s = BRepAdaptor_Surface(face)
    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, g)
    area = g.Mass() * MM * MM
    c = _vec(g.CentreOfMass())
    u0, u1, v0, v1 = BRepTools.UVBounds_s(face)
    um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    t = s.GetType()
    zero = np.zeros(3)
    if t == GeomAbs_Plane:
        n = _normal_at(face, um, vm)
        return Feature("plane", index, "face", label, c * MM, n, area=area, shape=face)
    if t in (GeomAbs_Cylinder, GeomAbs_Cone):
        geo = s.Cylinder() if t == GeomAbs_Cylinder else s.Cone()
        ax = geo.Axis()
        o, d = _vec(ax.Location()), _vec(ax.Direction())
        # the extent along the axis from the face's own points (the v range of a cone is along its side)
        pts = [_vec(s.Value(u, v)) for u in (u0, um, u1) for v in (v0, v1)]
        ts = [float(np.dot(p - o, d)) for p in pts]
        t0, t1 = min(ts), max(ts)
        mid = o + d * 0.5 * (t0 + t1)
        p_mid = _vec(s.Value(um, vm))
        radial = p_mid - (o + d * np.dot(p_mid - o, d))
        n = _normal_at(face, um, vm)
        hole = bool(np.dot(n, radial) < 0)
        if t == GeomAbs_Cylinder:
            r = geo.Radius()
            return Feature("cylinder", index, "face", label, mid * MM, d, r * MM, 0.0, hole,
                           ((t0 - 0.5 * (t0 + t1)) * MM, (t1 - 0.5 * (t0 + t1)) * MM), area, face)
        ref_r, half = geo.RefRadius(), geo.SemiAngle()
        r0, r1 = ref_r + t0 * math.tan(half), ref_r + t1 * math.tan(half)
        return Feature("cone", index, "face", label, mid * MM, d, abs(r0) * MM, abs(r1) * MM, hole,
                       ((t0 - 0.5 * (t0 + t1)) * MM, (t1 - 0.5 * (t0 + t1)) * MM), area, face)
    if t == GeomAbs_Sphere:
        sp = s.Sphere()
        ctr = _vec(sp.Location())
        p_mid = _vec(s.Value(um, vm))
        n = _normal_at(face, um, vm)
        hole = bool(np.dot(n, p_mid - ctr) < 0)
        return Feature("sphere", index, "face", label, ctr * MM, zero, sp.Radius() * MM, 0.0, hole, area=area,
                       shape=face)
    return Feature("other", index, "face", label, c * MM, zero, area=area, shape=face)


def _classify_edge(edge, index: int, label: str | None) -> Feature:
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_AbscissaPoint
    from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Line
    c = BRepAdaptor_Curve(edge)
    t = c.GetType()
    a, b = c.FirstParameter(), c.LastParameter()
    try:
        length = GCPnts_AbscissaPoint.Length_s(c) * MM
    except Exception:  # noqa: BLE001 (degenerate edge: no length)
        length = 0.0
    if t == GeomAbs_Line:
        p = _vec(c.Value(0.5 * (a + b)))
        d = _vec(c.Line().Direction())
        return Feature("line", index, "edge", label, p * MM, d, area=length, shape=edge)
    if t == GeomAbs_Circle:
        ci = c.Circle()
        return Feature("circle", index, "edge", label, _vec(ci.Location()) * MM, _vec(ci.Axis().Direction()),
                       ci.Radius() * MM, area=length, shape=edge)
    return Feature("other", index, "edge", label, _vec(c.Value(0.5 * (a + b))) * MM, np.zeros(3), area=length,
                   shape=edge)


def _features(shape, sub_names: dict[Any, str]) -> list[Feature]:
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX
    from OCP.TopExp import TopExp
    from OCP.collections import IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as TopTools_IndexedMapOfShape
    from OCP.TopoDS import TopoDS
    out: list[Feature] = []
    for topo, kind in (("face", TopAbs_FACE), ("edge", TopAbs_EDGE), ("vertex", TopAbs_VERTEX)):
        m = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(shape, kind, m)
        for i in range(1, m.Extent() + 1):
            s = m.FindKey(i)
            label = next((n for k, n in sub_names.items() if k.IsSame(s)), None)
            if topo == "face":
                out.append(_classify_face(TopoDS.Face(s), i - 1, label))
            elif topo == "edge":
                if BRep_Tool.Degenerated_s(TopoDS.Edge(s)):
                    continue
                out.append(_classify_edge(TopoDS.Edge(s), i - 1, label))
            else:
                p = _vec(BRep_Tool.Pnt_s(TopoDS.Vertex(s))) * MM
                out.append(Feature("point", i - 1, "vertex", label, p, np.zeros(3), shape=s))
    for f in out:
        vals = np.concatenate([f.point, f.direction, [f.radius1, f.radius2, f.area]])
        if not np.all(np.isfinite(vals)) or np.any(np.abs(f.point) > MAX_COORDINATE_MM * MM):
            raise ValueError(f"{f.topo} {f.index}: non-finite or absurd geometry {f.point.tolist()}")
    return out


# ------------------------------------------------------------------ reading
def read_step(path: str | Path) -> StepAssembly:
    """Read a STEP file's assembly: components (flattened), placements [m], parts' features [m].

    The syntax is checked here; Open CASCADE reads the file in a throw-away child (occ_child: a native crash or a
    spin ends the child, not the caller, and no read inherits state from an earlier one).

    Raises:
        CadImportError: unreadable, malformed (with the line), no shapes, a part without a solid, Open CASCADE
            crashed or overran its time on it.
    """
    path = str(path)
    _checked_names(path)
    return read_in_child(path)


def _checked_names(path: str) -> dict[str, tuple[int, str]]:
    """The syntax check of ``path``: product / instance names -> (line, entity), or a CadImportError."""
    try:
        raw = Path(path).read_bytes()
    except OSError as e:
        raise CadImportError(path, None, f"cannot read: {e}") from e
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[:e.start].count(b"\n") + 1
        raise CadImportError(path, line, "not a text STEP file (invalid UTF-8: binary data?)") from None
    names: dict[str, tuple[int, str]] = {}
    check_step_syntax(path, text, names)
    return names


def _read_checked(path: str) -> StepAssembly:
    """The whole read in this process (occ_child's child calls it)."""
    return _read_occ(path, _checked_names(path))


def _read_occ(path: str, names: dict[str, tuple[int, str]]) -> StepAssembly:
    """Open CASCADE's read of ``path`` (``names``: product / instance names -> (line, entity) from the syntax
    check, to name the entity an error is about)."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.Interface import Interface_Static
    from OCP.STEPCAFControl import STEPCAFControl_Controller, STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_DocumentTool
    from ..model.occ_shapes import quiet_occ
    quiet_occ()
    STEPCAFControl_Controller.Init_s()
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")
    Interface_Static.SetIVal_s("read.stepcaf.subshapes.name", 1)
    app = XCAFApp_Application.GetApplication_s()
    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    app.InitDocument(doc)
    rd = STEPCAFControl_Reader()
    rd.SetNameMode(True)
    rd.SetColorMode(True)
    try:
        ok = rd.ReadFile(path) == IFSelect_RetDone and rd.Transfer(doc)
    except Exception as e:  # noqa: BLE001 (OCC raises Standard_Failure subclasses)
        raise CadImportError(path, None, f"Open CASCADE cannot read it: {e} (every statement passed the syntax "
                                         "check; Open CASCADE names no entity)") from None
    if not ok:
        first = min(names.values(), default=None)
        raise CadImportError(path, first[0] if first else None,
                             (f"entity {first[1]}: " if first else "") + "Open CASCADE transfers no shape from "
                             "this file (no product with a shape representation?)")
    st = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    ct = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    try:
        sa = _flatten(path, st, ct)
    except _NamedError as e:
        where = names.get(e.name)
        raise CadImportError(path, where[0] if where else None,
                             (f"entity {where[1]} '{e.name}': " if where else "") + str(e)) from None
    except Exception as e:  # noqa: BLE001 (an OCC Standard_Failure on broken geometry)
        raise CadImportError(path, None, f"Open CASCADE failed on the geometry: {type(e).__name__}: {e} (Open "
                                         "CASCADE names no entity)") from None
    sa.entities = names
    return sa


class _NamedError(ValueError):
    """A problem of one named part or instance (its entity and line are looked up by the name)."""

    def __init__(self, name: str, reason: str):
        super().__init__(reason)
        self.name = name


def _flatten(path: str, st, ct) -> StepAssembly:
    from OCP.TDF import TDF_Label
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.collections import Sequence_TDF_Label
    free = Sequence_TDF_Label()
    st.GetFreeShapes(free)
    if free.Length() == 0:
        raise _NamedError("", "no shapes in the file")
    roots = [free.Value(i) for i in range(1, free.Length() + 1)]
    asm_name = (_label_name(roots[0]) if len(roots) == 1 else None) or re.sub(r"\.(step|stp)$", "", Path(path).name,
                                                                             flags=re.I)
    parts: dict[int, StepPart] = {}
    comps: dict[str, StepComponent] = {}
    notes: list[str] = []

    def part_of(label) -> StepPart:
        key = label.Tag()
        if key in parts:
            return parts[key]
        shape = st.GetShape_s(label)
        ex = TopExp_Explorer(shape, TopAbs_SOLID)
        if not ex.More():
            raise _NamedError(_label_name(label) or "", f"part '{_label_name(label)}' has no solid (surfaces only "
                                                        "are not supported)")
        subs = Sequence_TDF_Label()
        st.GetSubShapes_s(label, subs)
        sub_names = {}
        for i in range(1, subs.Length() + 1):
            n = _label_name(subs.Value(i))
            if n:
                sub_names[st.GetShape_s(subs.Value(i))] = n
        from OCP.TopLoc import TopLoc_Location
        bare = shape.Located(TopLoc_Location())
        pname = _label_name(label) or f"part{len(parts) + 1}"
        try:
            feats = _features(bare, sub_names)
        except ValueError as e:
            raise _NamedError(pname, f"part '{pname}': {e}") from None
        p = StepPart(pname, bare, feats, _color(ct, label, shape))
        parts[key] = p
        return p

    def walk(label, T: np.ndarray, inst_name: str | None) -> None:
        if st.IsAssembly_s(label):
            kids = Sequence_TDF_Label()
            st.GetComponents_s(label, kids)
            for i in range(1, kids.Length() + 1):
                c = kids.Value(i)
                ref = TDF_Label()
                st.GetReferredShape_s(c, ref)
                Tc = T @ _matrix(st.GetLocation_s(c).Transformation())
                walk(ref, Tc, _label_name(c) or _label_name(ref))
            return
        p = part_of(label)
        Tl = T @ _matrix(st.GetShape_s(label).Location().Transformation())
        name = re.sub(r"[^A-Za-z0-9_]", "_", inst_name or p.name) or "part"
        if not re.match(r"^[A-Za-z_]", name):
            name = "p_" + name
        if name in comps:
            k = 2
            while f"{name}_{k}" in comps:
                k += 1
            notes.append(f"component name '{name}' repeats in the file; this instance is '{name}_{k}'")
            name = f"{name}_{k}"
        Tm = Tl.copy()
        Tm[:3, 3] *= MM
        R = Tm[:3, :3]
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise _NamedError(inst_name or name, f"component '{name}': placement is not a rotation (scaled or "
                                                 "mirrored)")
        comps[name] = StepComponent(name, p, Tm, p.color)

    for r in roots:
        walk(r, np.eye(4), _label_name(r))
    if len(comps) < 2:
        raise _NamedError(next(iter(comps), ""), f"{len(comps)} component(s): an assembly needs at least 2 parts")
    return StepAssembly(asm_name, comps, path, notes)
