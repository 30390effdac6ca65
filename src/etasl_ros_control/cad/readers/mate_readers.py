"""Readers for mate files: the thesis exporter's ``<asm>_calc.txt`` / ``<asm>_read.txt`` and the neutral format.

The thesis exporter (CADtoETASL, thesis 5.1) writes millimetres, may write C#
"E" notation, and does NOT carry: distance/angle values, component rotations
(only the origin translation), the flipped state (its flip column is
CanBeFlipped), grasp frames, per-part assembly directions (one ``dir`` line
for the second component of the last mate; its flags are *removal*
directions). A side file (``<asm>_side.yaml`` next to the file, or given
explicitly) fills these gaps; whatever it does not give is taken from the
defaults below, and every such default is recorded in
``Assembly.assumptions``:

* reference (fixed) part: the first component of the first mate (SolidWorks
  fixes the first part placed);
* component rotation: identity (the origin translation is used as written);
* grasp frame: identity at the component origin;
* distance/angle value and flipped state: measured in the assembled state;
* insertion direction of the ``dir`` line's component: minus the removal
  direction (when exactly one axis is free; otherwise left to the heuristic);
  every other part: derived later by ``cad.analysis.directions``.

Bad files (unknown mate or entity code, wrong field count, non-numeric value,
zero direction, unknown component, inconsistent units) raise
:class:`CadImportError` with file, line and reason; nothing is half-loaded.
"""
from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ...rotations import rpy_to_matrix
from ...exceptions import CadImportError
from ..model.geometry import measure_value
from ..model.assembly import (ALIGNMENTS, MATE_TYPES, REF_TYPES, Assembly, Component, Mate, MateEntity, Primitive,
                    mate_problem, quat_to_matrix, unit)
from .neutral import load_neutral, load_yaml, save_neutral

__all__ = ["read_calc", "read_read", "read_mates", "convert", "side_file_for", "MM"]

MM = 1e-3
AXES = ("x+", "x-", "y+", "y-", "z+", "z-")
_AXIS_VEC = {"x+": (1, 0, 0), "x-": (-1, 0, 0), "y+": (0, 1, 0), "y-": (0, -1, 0), "z+": (0, 0, 1), "z-": (0, 0, -1)}
_NUM = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


#: a number beyond this [mm] in an exporter file (1 km) is rejected: no robot cell is that large
MAX_VALUE_MM = 1e6


def _num(tok: str, path: str, line: int, what: str) -> float:
    t = tok.strip()
    if not _NUM.match(t):
        raise CadImportError(path, line, f"{what}: '{tok}' is not a number")
    v = float(t)
    if not math.isfinite(v) or abs(v) > MAX_VALUE_MM:
        raise CadImportError(path, line, f"{what}: {t} is {'not finite' if not math.isfinite(v) else 'absurd'} "
                                         f"(the limit is {MAX_VALUE_MM:.0e} mm)")
    return v


def _text_lines(path: str) -> list[str]:
    """The file's lines (split at \n only, so line numbers are the editor's); binary data is an error at its line."""
    with open(path, "rb") as fh:
        data = fh.read()
    out = []
    for ln, raw in enumerate(data.split(b"\n"), start=1):
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise CadImportError(path, ln, "binary data (not UTF-8 text)") from None
        if ln == 1:
            text = text.lstrip("\ufeff")
        text = text.rstrip("\r")
        bad = next((c for c in text if (ord(c) < 32 and c != "\t") or 0x7f <= ord(c) < 0xa0 or c in "\u2028\u2029"),
                   None)
        if bad is not None:
            raise CadImportError(path, ln, f"control character {ord(bad):#04x} (binary data?)")
        out.append(text)
    if out and out[-1] == "":
        out.pop()
    return out


def _int_code(tok: str, table: dict[int, str], path: str, line: int, what: str) -> int:
    t = tok.strip()
    if not re.match(r"^[+-]?\d+$", t):
        raise CadImportError(path, line, f"{what}: '{tok}' is not an integer code")
    v = int(t)
    if v not in table:
        valid = ", ".join(f"{k} ({n})" for k, n in table.items())
        raise CadImportError(path, line, f"unknown {what} {v}; valid: {valid}")
    return v


def _vec3(tok: str, path: str, line: int, what: str) -> np.ndarray:
    parts = [p for p in re.split(r"[,;]", tok.strip().strip("()")) if p.strip() != ""]
    if len(parts) != 3:
        raise CadImportError(path, line, f"{what}: expected 3 comma-separated numbers, got '{tok}'")
    return np.array([_num(p, path, line, what) for p in parts])


def _bool(tok: str, path: str, line: int, what: str) -> bool:
    t = tok.strip().lower()
    if t in ("true", "1"):
        return True
    if t in ("false", "0"):
        return False
    raise CadImportError(path, line, f"{what}: '{tok}' is not True/False")


class _Raw:
    """One exporter line (or labelled block) of one mate entity, in file units (mm)."""

    def __init__(self, line: int, name: str, mtype: int, align: int, can_flip: bool, comp: str,
                 origin: np.ndarray, reftype: int, point: np.ndarray, direction: np.ndarray, r1: float, r2: float):
        self.line, self.name, self.mtype, self.align, self.can_flip = line, name, mtype, align, can_flip
        self.comp, self.origin, self.reftype = comp, origin, reftype
        self.point, self.direction, self.r1, self.r2 = point, direction, r1, r2


# ----------------------------------------------------------------------------- calc.txt
def _parse_calc(path: str) -> tuple[list[_Raw], tuple[float, ...] | None, tuple[int, ...] | None, int | None]:
    raws: list[_Raw] = []
    dims = flags = None
    dir_line = dims_line = None
    lines = _text_lines(path)
    for ln, text in enumerate(lines, start=1):
        s = text.strip()
        if not s or s.startswith("#"):
            continue
        f = s.split()
        key = f[0].lower()
        if key.startswith("dims"):
            if dims_line is not None:
                raise CadImportError(path, ln, f"a second dims line (the first is line {dims_line})")
            dims_line = ln
            if len(f) != 4:
                raise CadImportError(path, ln, f"dims line needs 'dims(hwd) H W D' (4 fields), got {len(f)}")
            dims = tuple(_num(v, path, ln, "dims") for v in f[1:])
            if not all(d > 0 for d in dims):
                raise CadImportError(path, ln, f"dims must be > 0, got {dims}")
            continue
        if key == "dir":
            if dir_line is not None:
                raise CadImportError(path, ln, f"a second dir line (the first is line {dir_line})")
            if len(f) != 7:
                raise CadImportError(path, ln, f"dir line needs 'dir x+ x- y+ y- z+ z-' (7 fields), got {len(f)}")
            flags = tuple(int(_int_code(v, {0: "collides", 1: "possible"}, path, ln, "dir flag")) for v in f[1:])
            dir_line = ln
            continue
        if len(f) != 11:
            raise CadImportError(path, ln, "mate entity line needs 11 fields 'name type align flip comp ox,oy,oz "
                                           f"reftype px,py,pz i,j,k r1 r2', got {len(f)}")
        raws.append(_Raw(ln, f[0], _int_code(f[1], MATE_TYPES, path, ln, "mate type"),
                         _int_code(f[2], ALIGNMENTS, path, ln, "alignment"), _bool(f[3], path, ln, "flip"), f[4],
                         _vec3(f[5], path, ln, "origin"), _int_code(f[6], REF_TYPES, path, ln, "entity type"),
                         _vec3(f[7], path, ln, "point"), _vec3(f[8], path, ln, "direction"),
                         _num(f[9], path, ln, "radius 1"), _num(f[10], path, ln, "radius 2")))
    return raws, dims, flags, dir_line


# ----------------------------------------------------------------------------- read.txt
_LABEL = re.compile(r"^\s*([^=]+?)\s*=\s*(.*?)\s*$")


def _read_header_line(path: str, ln: int, s: str, head: dict) -> bool:
    """The read file's non-mate lines (units, removal flags, dims) into ``head``; False for any other line."""
    low = s.lower()
    if low.startswith("all dimensions are in"):
        unit_word = low[len("all dimensions are in"):].strip().rstrip(".")
        if unit_word != "mm":
            raise CadImportError(path, ln, f"inconsistent units: the exporter writes mm, this file says "
                                           f"'{unit_word}'")
        head["units_seen"] = True
        return True
    if low.startswith("1 is possible"):
        return True
    if low.startswith("(x+"):
        m = _LABEL.match(s)
        if not m:
            raise CadImportError(path, ln, "direction line needs '(x+, x-, y+, y-, z+, z-) = (..)'")
        vals = [v for v in m.group(2).strip("()").split(",")]
        if len(vals) != 6:
            raise CadImportError(path, ln, f"direction line needs 6 flags, got {len(vals)}")
        if head["dir_line"] is not None:
            raise CadImportError(path, ln, f"a second direction line (the first is line {head['dir_line']})")
        head["flags"] = tuple(_int_code(v, {0: "collides", 1: "possible"}, path, ln, "dir flag") for v in vals)
        head["dir_line"] = ln
        return True
    if low.startswith("dims") or low.startswith("dimensions"):
        if head["dims_line"] is not None:
            raise CadImportError(path, ln, f"a second dimensions line (the first is line {head['dims_line']})")
        head["dims_line"] = ln
        m = _LABEL.match(s)
        vals = m.group(2).strip("()").split(",") if m else []
        if len(vals) != 3:
            raise CadImportError(path, ln, "dims line needs '(h, w, d) = (H, W, D)'")
        head["dims"] = tuple(_num(v, path, ln, "dims") for v in vals)
        return True
    return False


def _mate_label(path: str, ln: int, m, label: str, value: str, mate: dict, ent: dict | None) -> bool:
    """A mate's own labelled line (Type, Alignment, Can be flipped) into ``mate``; False for any other label."""
    mate_label = {"type": "type", "alignment": "alignment", "can be flipped": "flip"}.get(label)
    if mate_label is None:
        return False
    if ent is None and mate_label in mate:
        raise CadImportError(path, ln, f"mate '{mate['name']}': '{m.group(1).strip()}' given twice (lines "
                                       f"{mate['_l_' + mate_label]} and {ln})")
    if ent is not None:
        raise CadImportError(path, ln, f"mate '{mate['name']}': '{m.group(1).strip()}' inside an entity block "
                                       f"(it belongs before the first 'Component =' line)")
    mate["_l_" + mate_label] = ln
    if label == "type":
        mate["type"] = _int_code(value, MATE_TYPES, path, ln, "mate type")
    elif label == "alignment":
        mate["alignment"] = _int_code(value, ALIGNMENTS, path, ln, "alignment")
    else:
        mate["flip"] = _bool(value, path, ln, "Can be flipped")
    return True


def _parse_read(path: str) -> tuple[list[_Raw], tuple[float, ...] | None, tuple[int, ...] | None, int | None]:
    lines = _text_lines(path)
    raws: list[_Raw] = []
    head: dict[str, Any] = {"units_seen": False, "dir_line": None, "flags": None, "dims_line": None, "dims": None}
    mate: dict[str, Any] | None = None
    ent: dict[str, Any] | None = None
    ent_keys = ("component", "origin", "mate entity type", "(x,y,z)", "(i,j,k)", "radius 1", "radius 2")

    def flush_entity(ln: int) -> None:
        nonlocal ent
        if ent is None:
            return
        missing = [k for k in ent_keys if k not in ent]
        if missing:
            raise CadImportError(path, ent["_line"], f"entity of mate '{mate['name']}' lacks {', '.join(missing)}")
        el = ent["_line"]
        raws.append(_Raw(el, mate["name"], mate["type"], mate["alignment"], mate["flip"], ent["component"],
                         _vec3(ent["origin"], path, ent["_l_origin"], "Origin"),
                         _int_code(ent["mate entity type"], REF_TYPES, path, ent["_l_mate entity type"],
                                   "entity type"),
                         _vec3(ent["(x,y,z)"], path, ent["_l_(x,y,z)"], "(x,y,z)"),
                         _vec3(ent["(i,j,k)"], path, ent["_l_(i,j,k)"], "(i,j,k)"),
                         _num(ent["radius 1"], path, ent["_l_radius 1"], "Radius 1"),
                         _num(ent["radius 2"], path, ent["_l_radius 2"], "Radius 2")))
        ent = None

    for ln, text in enumerate(lines, start=1):
        s = text.strip()
        if not s or s.startswith("#"):
            continue
        if _read_header_line(path, ln, s, head):
            continue
        m = _LABEL.match(s)
        if not m:
            # a mate name line starts a new mate
            flush_entity(ln)
            if mate is not None and mate["n"] != 2:
                raise CadImportError(path, mate["_line"], f"mate '{mate['name']}' has {mate['n']} entities, needs 2")
            if " " in s:
                raise CadImportError(path, ln, f"unexpected line '{s}' (mate names have no spaces; "
                                               "labelled lines look like 'Label = value')")
            mate = {"name": s, "_line": ln, "n": 0}
            continue
        label, value = m.group(1).strip().lower(), m.group(2)
        if mate is None:
            raise CadImportError(path, ln, f"'{label}' before any mate name")
        if _mate_label(path, ln, m, label, value, mate, ent):
            continue
        if label == "component":
            for k in ("type", "alignment", "flip"):
                if k not in mate:
                    raise CadImportError(path, ln, f"mate '{mate['name']}' lacks its {k} line before its entities")
            flush_entity(ln)
            mate["n"] += 1
            ent = {"component": value.strip(), "_line": ln}
        elif label in ent_keys:
            if ent is None:
                raise CadImportError(path, ln, f"'{label}' outside an entity block")
            if label in ent:
                raise CadImportError(path, ln, f"mate '{mate['name']}': '{m.group(1).strip()}' given twice in one "
                                               f"entity (lines {ent['_l_' + label]} and {ln})")
            ent[label] = value
            ent["_l_" + label] = ln
        else:
            raise CadImportError(path, ln, f"unknown label '{m.group(1).strip()}'")
    flush_entity(len(lines))
    if mate is not None and mate["n"] != 2:
        raise CadImportError(path, mate["_line"], f"mate '{mate['name']}' has {mate['n']} entities, needs 2")
    if not head["units_seen"]:
        raise CadImportError(path, None, "missing 'All dimensions are in mm' line: the units cannot be confirmed")
    return raws, head["dims"], head["flags"], head["dir_line"]


# ----------------------------------------------------------------------------- common build
def side_file_for(path: str | Path) -> Path:
    """The default side file of an exporter file: ``<asm>_side.yaml`` in the same folder."""
    p = Path(path)
    stem = re.sub(r"_(calc|read)$", "", p.stem)
    return p.with_name(stem + "_side.yaml")


def _assembly_name(path: str) -> str:
    return re.sub(r"_(calc|read)$", "", Path(path).stem)


def _load_side(side: Path) -> tuple[dict[str, Any], dict[tuple, int]]:
    data, lines = load_yaml(str(side), "side file")
    data = data or {}
    if not isinstance(data, dict):
        raise CadImportError(str(side), 1, "side file must be a mapping")
    return data, lines


_SIDE_KEYS = {"assembly", "units", "base", "components", "mates"}
_SIDE_COMP_KEYS = {"rotation", "grasp", "insertion_direction", "geometry", "fixed"}
_SIDE_MATE_KEYS = {"value", "flipped"}


def _side_pose(d: Any, ls: float, ang: float, side: str, line: int | None, what: str) -> np.ndarray:
    T = np.eye(4)
    if d is None:
        return T
    if not isinstance(d, dict) or not set(d) <= {"position", "quaternion", "rpy"}:
        raise CadImportError(side, line, f"{what}: expected a mapping with position and quaternion or rpy")
    try:
        if "position" in d:
            T[:3, 3] = np.asarray(d["position"], dtype=float).reshape(3) * ls
        if "quaternion" in d:
            q = np.asarray(d["quaternion"], dtype=float).reshape(4)
            if np.linalg.norm(q) < 1e-9:
                raise ValueError("zero quaternion")
            T[:3, :3] = quat_to_matrix(q)
        elif "rpy" in d:
            T[:3, :3] = rpy_to_matrix(np.asarray(d["rpy"], dtype=float).reshape(3) * ang)
    except (ValueError, TypeError) as e:
        raise CadImportError(side, line, f"{what}: {e}") from None
    if not np.all(np.isfinite(T)):
        raise CadImportError(side, line, f"{what}: non-finite value")
    return T


@dataclasses.dataclass
class _Side:
    """A loaded side file: its data, the line of each key (``smap``), its units and name."""

    name: str
    data: dict
    smap: dict
    ls: float        # length scale to m
    ang: float       # angle scale to rad

    def line(self, *key) -> int | None:
        return self.smap.get(key)

    @property
    def components(self) -> dict:
        return self.data.get("components", {}) or {}

    @property
    def mates(self) -> dict:
        return self.data.get("mates", {}) or {}


def _component_origins(path: str, raws: list[_Raw]) -> dict[str, tuple[np.ndarray, int]]:
    """Each component's origin [mm] and the first line giving it; a second, different origin is an error."""
    origins: dict[str, tuple[np.ndarray, int]] = {}
    for r in raws:
        if r.comp in origins:
            if np.linalg.norm(origins[r.comp][0] - r.origin) > 1e-6:
                raise CadImportError(path, r.line, f"component '{r.comp}' origin {r.origin.tolist()} differs from "
                                                   f"{origins[r.comp][0].tolist()} on line {origins[r.comp][1]}")
        else:
            origins[r.comp] = (r.origin, r.line)
    return origins


def _read_side(path: str, side_path: str | Path | None, raws: list[_Raw], origins: dict,
               assumptions: list[str]) -> _Side:
    """The side file (default ``<asm>_side.yaml``), its keys, units and names checked against the mate file."""
    data: dict[str, Any] = {}
    smap: dict[tuple, int] = {}
    sp = Path(side_path) if side_path is not None else side_file_for(path)
    name = str(sp)
    if sp.exists():
        data, smap = _load_side(sp)
        bad = set(data) - _SIDE_KEYS
        if bad:
            raise CadImportError(name, smap.get((sorted(bad)[0],)), f"unknown key(s) {sorted(bad)}; valid: "
                                                                    f"{sorted(_SIDE_KEYS)}")
    elif side_path is not None:
        raise CadImportError(name, None, "side file not found")
    else:
        assumptions.append(f"no side file ({sp.name}): every gap below is filled with a default")
    units = data.get("units", {}) or {}
    lu, au = units.get("length", "m"), units.get("angle", "rad")
    if lu not in ("m", "mm") or au not in ("rad", "deg"):
        raise CadImportError(name, smap.get(("units",)), f"inconsistent units: units must be length m|mm, "
                                                        f"angle rad|deg, got {units}")
    side = _Side(name, data, smap, 1.0 if lu == "m" else MM, 1.0 if au == "rad" else math.pi / 180)
    for cname in side.components:
        if cname not in origins:
            raise CadImportError(name, side.line("components", cname),
                                 f"unknown component '{cname}'; components in {Path(path).name}: "
                                 f"{', '.join(origins)}")
    mate_names = {r.name for r in raws}
    for mname in side.mates:
        if mname not in mate_names:
            raise CadImportError(name, side.line("mates", mname), f"unknown mate '{mname}'; mates: "
                                                                  f"{', '.join(sorted(mate_names))}")
    base = data.get("base")
    if base is not None and base not in origins:
        raise CadImportError(name, side.line("base"), f"unknown component '{base}' as base; components: "
                                                      f"{', '.join(origins)}")
    return side


def _geometry(side: _Side, cname: str, sc: dict) -> list[Primitive]:
    """The side file's collision primitives of component ``cname``."""
    geo = []
    for j, g in enumerate(sc.get("geometry", []) or []):
        gl = side.line("components", cname, "geometry", j)
        if not isinstance(g, dict) or g.get("shape") not in ("box", "cylinder"):
            raise CadImportError(side.name, gl, f"component '{cname}' geometry {j}: shape must be box or cylinder")
        Tg = _side_pose({k: v for k, v in g.items() if k in ("position", "quaternion", "rpy")}, side.ls, side.ang,
                        side.name, gl, f"component '{cname}' geometry {j}")
        try:
            size = tuple(float(v) * side.ls for v in (g["size"] if g["shape"] == "box" else (g["radius"], g["length"])))
        except (KeyError, TypeError, ValueError) as e:
            raise CadImportError(side.name, gl, f"component '{cname}' geometry {j}: bad size ({e})") from None
        if (g["shape"] == "box" and len(size) != 3) or not all(0 < s <= MAX_VALUE_MM * MM for s in size):
            raise CadImportError(side.name, gl, f"component '{cname}' geometry {j}: sizes must be > 0")
        geo.append(Primitive(g["shape"], size, Tg))
    return geo


def _component(side: _Side, cname: str, origin: np.ndarray, base: str, assumptions: list[str]) -> Component:
    """Component ``cname`` at its exporter origin [mm], with the side file's rotation, grasp, direction, shapes."""
    sc = side.components.get(cname) or {}
    if not isinstance(sc, dict) or not set(sc) <= _SIDE_COMP_KEYS:
        raise CadImportError(side.name, side.line("components", cname),
                             f"component '{cname}': keys must be among {sorted(_SIDE_COMP_KEYS)}")
    T = np.eye(4)
    T[:3, 3] = origin * MM
    if "rotation" in sc:
        R = _side_pose(sc["rotation"], side.ls, side.ang, side.name, side.line("components", cname, "rotation"),
                       f"component '{cname}' rotation")
        T[:3, :3] = R[:3, :3]
    else:
        assumptions.append(f"component '{cname}': rotation identity (the exporter writes only the origin "
                           f"translation {np.round(origin, 6).tolist()} mm)")
    if "grasp" in sc:
        G = _side_pose(sc["grasp"], side.ls, side.ang, side.name, side.line("components", cname, "grasp"),
                       f"component '{cname}' grasp")
    else:
        G = np.eye(4)
        if cname != base:
            assumptions.append(f"component '{cname}': grasp frame at the component origin (identity)")
    d = None
    if sc.get("insertion_direction") is not None:
        try:
            d = unit(sc["insertion_direction"])
        except (ValueError, TypeError) as e:
            raise CadImportError(side.name, side.line("components", cname, "insertion_direction"),
                                 f"component '{cname}' insertion_direction: {e}") from None
    return Component(cname, T, G, cname == base or bool(sc.get("fixed", False)), d, _geometry(side, cname, sc))


def _entity(path: str, r: _Raw) -> MateEntity:
    """The mate entity of one exporter line (mm -> m)."""
    rt = REF_TYPES[r.reftype]
    if rt == "set":
        raise CadImportError(path, r.line, f"mate '{r.name}': entity type 'set' (6) is not supported")
    if rt in ("point", "sphere"):
        dvec = unit(r.direction) if np.linalg.norm(r.direction) > 1e-12 else np.zeros(3)
    else:
        try:
            dvec = unit(r.direction)
        except ValueError:
            raise CadImportError(path, r.line, f"mate '{r.name}': zero direction {r.direction.tolist()} for "
                                               f"a {rt}") from None
    if r.r1 < 0 or r.r2 < 0:
        raise CadImportError(path, r.line, f"mate '{r.name}': negative radius")
    return MateEntity(r.comp, rt, r.point * MM, dvec, r.r1 * MM, r.r2 * MM)


def _mate_value(side: _Side, mate: Mate, sm: dict, sml: int | None, assumptions: list[str]) -> None:
    """Flip and value of a distance/angle/tangent mate: the side file's, else measured in the assembly."""
    mtype, name = mate.type, mate.name
    measured, mflip = measure_value(mate)
    if "flipped" in sm:
        mate.flipped = bool(sm["flipped"])
    else:
        mate.flipped = mflip
        if mtype != "angle":
            assumptions.append(f"mate '{name}': flipped = {mflip} (side measured in the assembled state; "
                               "the exporter's flip column is only CanBeFlipped)")
    if mtype not in ("distance", "angle"):
        return
    if "value" not in sm:
        mate.value = measured
        unit_s = "rad" if mtype == "angle" else "m"
        assumptions.append(f"mate '{name}': {mtype} value {measured:.6g} {unit_s} measured in the "
                           "assembled state (the exporter does not write it)")
        return
    try:
        v = float(sm["value"])
    except (TypeError, ValueError):
        raise CadImportError(side.name, sml, f"mate '{name}': value '{sm['value']}' is not a number") from None
    if not math.isfinite(v) or abs(v * side.ls) > MAX_VALUE_MM * MM:
        raise CadImportError(side.name, sml, f"mate '{name}': value {v} is not finite or absurd")
    mate.value = v * (side.ang if mtype == "angle" else side.ls)
    if mtype == "distance" and abs(mate.value - measured) > 1e-6:
        assumptions.append(f"mate '{name}': side-file value {mate.value:.6g} differs from the "
                           f"assembled geometry ({measured:.6g}); the side file wins")


def _mate(path: str, ra: _Raw, rb: _Raw, side: _Side, assumptions: list[str]) -> Mate:
    """The mate of two consecutive entity lines of the same name, with the side file's flip/value."""
    if ra.name != rb.name:
        raise CadImportError(path, rb.line, f"mate '{ra.name}' (line {ra.line}) needs two entity lines; the next "
                                            f"line belongs to '{rb.name}'")
    for what in ("mtype", "align", "can_flip"):
        if getattr(ra, what) != getattr(rb, what):
            raise CadImportError(path, rb.line, f"mate '{ra.name}': {what} differs between its two lines")
    mtype = MATE_TYPES[ra.mtype]
    mate = Mate(ra.name, mtype, ALIGNMENTS[ra.align], False, (_entity(path, ra), _entity(path, rb)), None,
                ra.can_flip)
    sm = side.mates.get(ra.name) or {}
    sml = side.line("mates", ra.name)
    if not isinstance(sm, dict) or not set(sm) <= _SIDE_MATE_KEYS:
        raise CadImportError(side.name, sml, f"mate '{ra.name}': keys must be among {sorted(_SIDE_MATE_KEYS)}")
    if mtype in ("distance", "angle", "tangent"):
        _mate_value(side, mate, sm, sml, assumptions)
    elif "value" in sm:
        raise CadImportError(side.name, sml, f"mate '{ra.name}': a {mtype} mate has no value")
    elif "flipped" in sm:
        mate.flipped = bool(sm["flipped"])
    why = mate_problem(mate)
    if why:
        raise CadImportError(path, ra.line, why)
    return mate


def _apply_dir_line(asm: Assembly, flags: Sequence[int], dir_line: int | None, assumptions: list[str]) -> None:
    """The exporter's removal flags (x+ .. z-) of the last mated component; its direction if only one is free."""
    target = asm.mates[-1].entities[1].component
    asm.removal_flags = (target, tuple(flags))
    c = asm.components[target]
    if c.insertion_direction is not None:
        return
    free = [AXES[i] for i, f in enumerate(flags) if f]
    if len(free) == 1:
        c.insertion_direction = -np.asarray(_AXIS_VEC[free[0]], dtype=float) + 0.0
        assumptions.append(f"component '{target}': insertion direction {(c.insertion_direction + 0.0).tolist()} = "
                           f"minus the only removal direction {free[0]} of the dir line (line {dir_line})")
    elif not free:
        assumptions.append(f"component '{target}': the dir line (line {dir_line}) finds no free removal "
                           "direction; the direction is derived from the mates")
    else:
        assumptions.append(f"component '{target}': the dir line (line {dir_line}) allows removal along "
                           f"{', '.join(free)}; the direction used is derived from the mates (see its "
                           "insertion direction)")


def _check_unique_labels(path: str, raws: list[_Raw]) -> None:
    """Each mate (a pair of consecutive entity lines) has its own label; a label used by two mates is an error."""
    first: dict[str, int] = {}
    for k in range(0, len(raws) - 1, 2):
        r = raws[k]
        if r.name in first:
            raise CadImportError(path, r.line, f"mate label '{r.name}' given twice (first on line {first[r.name]}); "
                                               "rename one: every mate needs its own label")
        first[r.name] = r.line


def _build(path: str, raws: list[_Raw], dims: Any, flags: Any, dir_line: int | None,
           side_path: str | Path | None) -> Assembly:
    """The assembly of an exporter file's entity lines, completed by its side file."""
    if not raws:
        raise CadImportError(path, None, "no mates in the file")
    if len(raws) % 2:   # entity lines pair up into mates: consecutive lines with the same name
        raise CadImportError(path, raws[-1].line, f"mate '{raws[-1].name}' has only one entity line")
    _check_unique_labels(path, raws)
    assumptions: list[str] = []
    origins = _component_origins(path, raws)
    side = _read_side(path, side_path, raws, origins, assumptions)
    base = side.data.get("base")
    if base is None:
        base = raws[0].comp
        assumptions.append(f"reference part: '{base}' (first component of the first mate; SolidWorks fixes the "
                           "first part placed)")
    comps = {cname: _component(side, cname, origin, base, assumptions) for cname, (origin, _) in origins.items()}
    mates = [_mate(path, raws[k], raws[k + 1], side, assumptions) for k in range(0, len(raws), 2)]
    asm = Assembly(_assembly_name(path), comps, mates, assumptions=assumptions, source=path,
                   base_source="file" if side.data.get("base") is not None else "default")
    if dims is not None:
        asm.dims = tuple(float(v) * MM for v in dims)
    if flags is not None:
        _apply_dir_line(asm, flags, dir_line, assumptions)
    return asm


def _read_exporter(parse, path: str | Path, side: str | Path | None) -> Assembly:
    path = str(path)
    try:
        raws, dims, flags, dl = parse(path)
    except OSError as e:
        raise CadImportError(path, None, f"cannot read: {e}") from e
    return _build(path, raws, dims, flags, dl, side)


def read_calc(path: str | Path, side: str | Path | None = None) -> Assembly:
    """Read a thesis exporter ``<asm>_calc.txt`` (mm) with its optional side file."""
    return _read_exporter(_parse_calc, path, side)


def read_read(path: str | Path, side: str | Path | None = None) -> Assembly:
    """Read a thesis exporter ``<asm>_read.txt`` (labelled, mm) with its optional side file."""
    return _read_exporter(_parse_read, path, side)


def read_mates(path: str | Path, side: str | Path | None = None) -> Assembly:
    """Read any supported mate file, chosen by its name.

    ``*_calc.txt`` and ``*_read.txt``: thesis exporter; ``.yaml``/``.yml``/``.json``: neutral;
    ``.step``/``.stp``: a STEP assembly (mates inferred, :mod:`.step_import`; ``side``: its
    ``<file>.yaml`` side file).
    """
    p = str(path)
    if p.endswith("_calc.txt"):
        return read_calc(p, side)
    if p.endswith("_read.txt"):
        return read_read(p, side)
    if p.endswith((".step", ".stp", ".STEP", ".STP")):
        from .step_import import read_step_mates
        return read_step_mates(p, side)
    if p.endswith((".yaml", ".yml", ".json")):
        if side is not None:
            raise CadImportError(str(side), None, "a side file only applies to the thesis exporter's files")
        return load_neutral(p)
    raise CadImportError(p, None, "unknown mate file kind; expected <asm>_calc.txt, <asm>_read.txt, "
                                  "<asm>.mates.yaml or .json, <asm>.step or .stp")


def convert(src: str | Path, dst: str | Path, side: str | Path | None = None) -> Assembly:
    """Read ``src`` (any supported kind) and write it to ``dst`` in the neutral format."""
    asm = read_mates(src, side)
    save_neutral(asm, dst)
    return asm
