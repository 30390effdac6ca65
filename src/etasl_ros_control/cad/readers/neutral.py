"""The project's neutral mate format (YAML or JSON), reader and writer.

The format is specified by ``docs/cad_mates.schema.json`` and described in
``docs/cad_import.md``. A file is checked against the schema, then
semantically (unit directions, known components, supported mate
combinations, unit consistency); any problem raises
:class:`~etasl_ros_control.exceptions.CadImportError` with file, line and
reason, and nothing is returned half-loaded.

Units: the file states ``units: {length: m|mm, angle: rad|deg}``; everything
returned is SI (m, rad).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import yaml

from ...exceptions import CadImportError
from ...jsonfile import write_json
from ...paths import package_path
from ...rotations import rpy_to_matrix
from ..model.assembly import Assembly, Component, Mate, MateEntity, Primitive, mate_problem, pose_parts, quat_to_matrix, unit

__all__ = ["SCHEMA_PATH", "load_schema", "load_neutral", "assembly_to_dict", "save_neutral", "FORMAT_NAME"]

SCHEMA_PATH = Path(package_path("docs", "cad_mates.schema.json"))
FORMAT_NAME = "etasl_ros_control/cad_mates"
#: a coordinate beyond this [m] in a file that says metres is taken as a unit mix-up
MAX_COORDINATE_M = 20.0
_LENGTH = {"m": 1.0, "mm": 1e-3}
_ANGLE = {"rad": 1.0, "deg": math.pi / 180.0}
_schema_cache: dict[str, Any] = {}


def load_schema() -> dict[str, Any]:
    """The JSON Schema of the neutral format (docs/cad_mates.schema.json)."""
    if "s" not in _schema_cache:
        with open(SCHEMA_PATH) as fh:
            _schema_cache["s"] = json.load(fh)
    return _schema_cache["s"]


# ------------------------------------------------------------------ line numbers
def _line_map(node: yaml.Node, path: tuple = (), out: dict | None = None) -> dict[tuple, int]:
    """Map every data path (keys / indices) to its 1-based line in the file."""
    out = {} if out is None else out
    out[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = k.value
            out[path + (key,)] = k.start_mark.line + 1
            _line_map(v, path + (key,), out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _line_map(v, path + (i,), out)
    return out


def check_duplicate_keys(node: yaml.Node | None, path: str) -> None:
    """A key given twice in one mapping (YAML would silently keep the last) is an error naming both lines."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for k, v in node.value:
            key = k.value
            if key in seen:
                raise CadImportError(path, k.start_mark.line + 1, f"key '{key}' given twice (lines {seen[key]} and "
                                                                  f"{k.start_mark.line + 1})")
            seen[key] = k.start_mark.line + 1
            check_duplicate_keys(v, path)
    elif isinstance(node, yaml.SequenceNode):
        for v in node.value:
            check_duplicate_keys(v, path)


class _Lines:
    def __init__(self, lines: dict[tuple, int]):
        self.lines = lines

    def __call__(self, *path: Any) -> int | None:
        p = tuple(path)
        while p not in self.lines and p:
            p = p[:-1]
        return self.lines.get(p)


# ------------------------------------------------------------------ loading
def read_text(path: str) -> str:
    """The file as text; unreadable or binary (not UTF-8, at its line) is a CadImportError."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as e:
        raise CadImportError(path, None, f"cannot read: {e}") from e
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise CadImportError(path, data[:e.start].count(b"\n") + 1, "binary data (not UTF-8 text)") from None


def load_yaml(path: str, what: str) -> tuple[Any, dict[tuple, int]]:
    """Parse the YAML (or JSON) file at ``path``: (data, line of every data path).

    Args:
        what: the file's kind for the error message, e.g. "side file".

    Raises:
        CadImportError: unreadable, binary, not YAML (at its line), a key given twice.
    """
    text = read_text(path)
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise CadImportError(path, mark.line + 1 if mark else None,
                             f"{what} is not valid YAML: {getattr(e, 'problem', None) or e}") from None
    check_duplicate_keys(node, path)
    return data, (_line_map(node) if node is not None else {})


def load_neutral(path: str | Path) -> Assembly:
    """Read a neutral mate file (``.yaml``, ``.yml`` or ``.json``).

    Raises:
        CadImportError: unreadable, not the format, schema violation, zero
            direction, unknown component, unsupported mate, inconsistent units.
    """
    path = str(path)
    data, lines = load_yaml(path, "mate file (YAML/JSON)")
    if not isinstance(data, dict):
        raise CadImportError(path, 1, "not a mate file: expected a mapping at the top level")
    where = _Lines(lines)
    validator = jsonschema.Draft7Validator(load_schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: (where(*e.absolute_path) or 0))
    if errors:
        e = errors[0]
        loc = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        raise CadImportError(path, where(*e.absolute_path), f"{loc}: {e.message}")
    return _build(data, path, where)


#: any length beyond this [m] (1e6 mm) is rejected whatever the unit: no robot cell is that large
MAX_LENGTH_M = 1e3


def _vec(v: Any, scale: float, path: str, line: int | None, what: str, length: bool = True) -> np.ndarray:
    a = np.asarray(v, dtype=float) * scale
    if not np.all(np.isfinite(a)):
        raise CadImportError(path, line, f"{what}: non-finite value {v}")
    if length and np.any(np.abs(a) > MAX_LENGTH_M):
        raise CadImportError(path, line, f"{what}: {v} is beyond {MAX_LENGTH_M * 1e3:.0e} mm")
    return a


def _num(v: Any, scale: float, path: str, line: int | None, what: str, length: bool = True) -> float:
    return float(_vec([v], scale, path, line, what, length)[0])


def _check_length(a: np.ndarray, length_unit: str, path: str, line: int | None, what: str) -> None:
    if length_unit == "m" and np.any(np.abs(a) > MAX_COORDINATE_M):
        raise CadImportError(path, line, f"inconsistent units: {what} {np.asarray(a).tolist()} is over "
                             f"{MAX_COORDINATE_M} m although units.length is 'm' (millimetres?)")


def _pose(d: dict | None, ls: float, ang: float, path: str, line: int | None, what: str,
          length_unit: str) -> np.ndarray:
    T = np.eye(4)
    if not d:
        return T
    p = _vec(d.get("position", [0, 0, 0]), ls, path, line, f"{what} position")
    _check_length(p, length_unit, path, line, f"{what} position")
    T[:3, 3] = p
    if "quaternion" in d:
        q = np.asarray(d["quaternion"], dtype=float)
        if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
            raise CadImportError(path, line, f"{what} quaternion {d['quaternion']} is zero or not finite")
        T[:3, :3] = quat_to_matrix(q)
    elif "rpy" in d:
        T[:3, :3] = rpy_to_matrix(_vec(d["rpy"], ang, path, line, f"{what} rpy", length=False))
    return T


def _geometry(comp: dict, i: int, name: str, path: str, where: _Lines, ls: float, ang: float,
              lu: str) -> list[Primitive]:
    prims = []
    for j, prim in enumerate(comp.get("geometry", [])):
        line = where("components", i, "geometry", j)
        T_comp_prim = _pose(prim, ls, ang, path, line, f"component '{name}' geometry {j}", lu)
        if prim["shape"] == "box":
            size = tuple(_vec(prim["size"], ls, path, line, f"component '{name}' geometry {j} size"))
        else:
            size = (_num(prim["radius"], ls, path, line, f"component '{name}' geometry {j} radius"),
                    _num(prim["length"], ls, path, line, f"component '{name}' geometry {j} length"))
        if not all(v > 0 for v in size):
            raise CadImportError(path, line, f"component '{name}' geometry {j}: sizes must be > 0")
        prims.append(Primitive(prim["shape"], size, T_comp_prim))
    return prims


def _components(data: dict, path: str, where: _Lines, ls: float, ang: float, lu: str) -> dict[str, Component]:
    comps: dict[str, Component] = {}
    for i, comp in enumerate(data["components"]):
        name = comp["name"]
        if name in comps:
            raise CadImportError(path, where("components", i), f"component '{name}' defined twice")
        T_asm_comp = _pose(comp.get("pose"), ls, ang, path, where("components", i, "pose"),
                           f"component '{name}' pose", lu)
        T_comp_grasp = _pose(comp.get("grasp"), ls, ang, path, where("components", i, "grasp"),
                             f"component '{name}' grasp", lu)
        insertion = None
        if comp.get("insertion_direction") is not None:
            try:
                insertion = unit(comp["insertion_direction"])
            except ValueError as ex:
                raise CadImportError(path, where("components", i, "insertion_direction"),
                                     f"component '{name}' insertion_direction: {ex}") from None
        comps[name] = Component(name, T_asm_comp, T_comp_grasp, bool(comp.get("fixed", False)), insertion,
                                _geometry(comp, i, name, path, where, ls, ang, lu))
    if not any(c.fixed for c in comps.values()):
        raise CadImportError(path, where("components"), "no component is fixed (mark the reference part "
                                                        "with fixed: true)")
    return comps


def _entity(ent: dict, i: int, j: int, mate_name: str, comps: dict, path: str, where: _Lines, ls: float,
            lu: str) -> MateEntity:
    line = where("mates", i, "entities", j)
    if ent["component"] not in comps:
        raise CadImportError(path, where("mates", i, "entities", j, "component"),
                             f"mate '{mate_name}': unknown component '{ent['component']}'; "
                             f"components: {', '.join(comps)}")
    point = _vec(ent["point"], ls, path, line, f"mate '{mate_name}' point")
    _check_length(point, lu, path, line, f"mate '{mate_name}' point")
    ref_type = ent["type"]
    raw = _vec(ent.get("direction", [0, 0, 0]), 1.0, path, line, f"mate '{mate_name}' direction", False)
    if ref_type in ("point", "sphere"):
        direction = unit(raw) if np.linalg.norm(raw) > 1e-12 else np.zeros(3)
    else:
        try:
            direction = unit(raw)
        except ValueError as ex:
            raise CadImportError(path, where("mates", i, "entities", j, "direction"),
                                 f"mate '{mate_name}' entity {j}: {ex} ({ref_type} needs a direction)") from None
    r1 = _num(ent.get("radius1", 0.0), ls, path, line, f"mate '{mate_name}' radius1")
    r2 = _num(ent.get("radius2", 0.0), ls, path, line, f"mate '{mate_name}' radius2")
    return MateEntity(ent["component"], ref_type, point, direction, r1, r2)


def _mates(data: dict, comps: dict, path: str, where: _Lines, ls: float, ang: float, lu: str) -> list[Mate]:
    mates: list[Mate] = []
    first_line: dict[str, int | None] = {}
    for i, mate in enumerate(data["mates"]):
        line = where("mates", i)
        name = mate["name"]
        if name in first_line:
            raise CadImportError(path, where("mates", i, "name") or line,
                                 f"mate label '{name}' given twice (first on line {first_line[name]}); "
                                 "rename one: every mate needs its own label")
        first_line[name] = where("mates", i, "name") or line
        ents = [_entity(ent, i, j, name, comps, path, where, ls, lu) for j, ent in enumerate(mate["entities"])]
        val = mate.get("value")
        if val is not None:
            val = _num(val, ang if mate["type"] == "angle" else ls, path, where("mates", i, "value"),
                       f"mate '{name}' value", mate["type"] != "angle")
        out = Mate(name, mate["type"], mate.get("alignment", "closest"), bool(mate.get("flipped", False)),
                   (ents[0], ents[1]), val, mate.get("can_be_flipped"), contact=bool(mate.get("contact", True)))
        why = mate_problem(out)
        if why:
            raise CadImportError(path, line, why)
        mates.append(out)
    return mates


def _build(data: dict, path: str, where: _Lines) -> Assembly:
    units = data.get("units", {})
    lu, au = units.get("length", "m"), units.get("angle", "rad")
    ls, ang = _LENGTH[lu], _ANGLE[au]
    comps = _components(data, path, where, ls, ang, lu)
    mates = _mates(data, comps, path, where, ls, ang, lu)
    asm = Assembly(data["assembly"], comps, mates, source=path,
                   assumptions=list(data.get("assumptions", [])))
    if data.get("dims") is not None:
        asm.dims = tuple(_vec(data["dims"], ls, path, where("dims"), "dims"))
    flags = data.get("removal_flags")
    if flags:
        if flags["component"] not in comps:
            raise CadImportError(path, where("removal_flags"), f"removal_flags: unknown component "
                                                                f"'{flags['component']}'")
        asm.removal_flags = (flags["component"], tuple(int(v) for v in flags["flags"]))
    return asm


# ------------------------------------------------------------------ writing
def _r(x: float) -> float:
    v = round(float(x), 12)
    return 0.0 if v == 0 else v


def _lst(a: Any) -> list[float]:
    return [_r(v) for v in np.asarray(a, dtype=float).ravel()]


def _pose_dict(T: np.ndarray) -> dict[str, list[float]]:
    p, q = pose_parts(T)
    return {"position": _lst(p), "quaternion": _lst(q)}


def _component_dict(comp: Component) -> dict[str, Any]:
    entry: dict[str, Any] = {"name": comp.name}
    if comp.fixed:
        entry["fixed"] = True
    entry["pose"] = _pose_dict(comp.T_asm_comp)
    if not np.allclose(comp.T_comp_grasp, np.eye(4)):
        entry["grasp"] = _pose_dict(comp.T_comp_grasp)
    if comp.insertion_direction is not None:
        entry["insertion_direction"] = _lst(comp.insertion_direction)
    if comp.geometry:
        geo = []
        for prim in comp.geometry:
            prim_entry: dict[str, Any] = {"shape": prim.shape}
            if prim.shape == "box":
                prim_entry["size"] = _lst(prim.size)
            else:
                prim_entry["radius"], prim_entry["length"] = _r(prim.size[0]), _r(prim.size[1])
            prim_entry.update(_pose_dict(prim.T_comp_prim))
            geo.append(prim_entry)
        entry["geometry"] = geo
    return entry


def _mate_dict(mate: Mate) -> dict[str, Any]:
    entry: dict[str, Any] = {"name": mate.name, "type": mate.type, "alignment": mate.alignment,
                             "flipped": mate.flipped}
    if mate.value is not None:
        entry["value"] = _r(mate.value)
    if mate.can_be_flipped is not None:
        entry["can_be_flipped"] = bool(mate.can_be_flipped)
    if not mate.contact:
        entry["contact"] = False
    entry["entities"] = [{"component": ent.component, "type": ent.ref_type, "point": _lst(ent.point),
                          "direction": _lst(ent.direction), "radius1": _r(ent.radius1), "radius2": _r(ent.radius2)}
                         for ent in mate.entities]
    return entry


def assembly_to_dict(asm: Assembly) -> dict[str, Any]:
    """The neutral-format document (SI units) of ``asm``."""
    comps = [_component_dict(comp) for comp in asm.components.values()]
    mates = [_mate_dict(mate) for mate in asm.mates]
    doc: dict[str, Any] = {"format": FORMAT_NAME, "version": 1, "assembly": asm.name,
                           "units": {"length": "m", "angle": "rad"}}
    if asm.dims is not None:
        doc["dims"] = _lst(asm.dims)
    if asm.removal_flags is not None:
        doc["removal_flags"] = {"component": asm.removal_flags[0], "flags": list(asm.removal_flags[1])}
    doc["components"] = comps
    doc["mates"] = mates
    if asm.assumptions:
        doc["assumptions"] = list(asm.assumptions)
    return doc


class _FlowDumper(yaml.SafeDumper):
    pass


def _repr_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, (int, float)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_FlowDumper.add_representer(list, _repr_list)


def save_neutral(asm: Assembly, path: str | Path) -> None:
    """Write ``asm`` in the neutral format (JSON for ``.json``, YAML otherwise)."""
    doc = assembly_to_dict(asm)
    path = str(path)
    if path.endswith(".json"):
        write_json(path, doc, indent=2)
        return
    with open(path, "w") as fh:
        fh.write(f"# Neutral mate file of assembly '{asm.name}' (etasl_ros_control, docs/cad_import.md).\n")
        yaml.dump(doc, fh, Dumper=_FlowDumper, sort_keys=False, width=110)

