"""Mate model of a CAD assembly (ROS-free, SI units).

An :class:`Assembly` holds components (name, pose in the assembly frame,
grasp frame, optional box/cylinder geometry), mates between two entities of
two components, and per-component insertion directions. Everything is in the
*assembly frame* as assembled (the SolidWorks API convention: entity
parameters are given in assembly model space), lengths in [m], angles in [rad].

Codes (SolidWorks API enums, as written by the thesis exporter):

* mate types: COINCIDENT 0, CONCENTRIC 1, PERPENDICULAR 2, PARALLEL 3,
  TANGENT 4, DISTANCE 5, ANGLE 6;
* entity reference types: Point 0, Line 1, Circle 2, Plane 3, Cylinder 4,
  Sphere 5, Set 6, Cone 7;
* alignment: ALIGNED 0, ANTI_ALIGNED 1, CLOSEST 2.

Frames: ``T_asm_comp`` is the component frame's pose in the assembly frame,
``T_comp_grasp`` the grasp (tool) frame's pose in the component frame.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

import numpy as np

__all__ = [
    "MATE_TYPES", "REF_TYPES", "ALIGNMENTS", "GEOMETRIC_KIND", "SUPPORTED",
    "MateEntity", "Mate", "Primitive", "Component", "Assembly",
    "pose_matrix", "pose_parts", "quat_to_matrix", "matrix_to_quat", "unit", "mate_problem",
]

#: SolidWorks swMateType_e codes -> names used in the neutral format
MATE_TYPES = {0: "coincident", 1: "concentric", 2: "perpendicular", 3: "parallel", 4: "tangent",
              5: "distance", 6: "angle"}
#: swMateEntity2ReferenceType_e codes -> names
REF_TYPES = {0: "point", 1: "line", 2: "circle", 3: "plane", 4: "cylinder", 5: "sphere", 6: "set", 7: "cone"}
#: swMateAlign_e codes -> names
ALIGNMENTS = {0: "aligned", 1: "anti_aligned", 2: "closest"}

#: reference type -> geometric kind used by the mate math (point / line / plane)
GEOMETRIC_KIND = {"point": "point", "line": "line", "circle": "line", "plane": "plane",
                  "cylinder": "line", "sphere": "point", "cone": "line"}

#: supported (mate type, kind a, kind b) combinations (order-free). Circles act
#: as their axis for concentric/parallel/perpendicular/angle and as their centre
#: point for coincident/distance/tangent.
SUPPORTED = {
    "coincident": {("point", "point"), ("point", "line"), ("point", "plane"), ("line", "line"),
                   ("line", "plane"), ("plane", "plane")},
    "concentric": {("line", "line"), ("point", "point"), ("point", "line")},
    "perpendicular": {("line", "line"), ("line", "plane"), ("plane", "plane")},
    "parallel": {("line", "line"), ("line", "plane"), ("plane", "plane")},
    "tangent": {("plane", "cylinder"), ("plane", "sphere"), ("line", "sphere"), ("line", "cylinder")},
    "distance": {("point", "point"), ("point", "line"), ("point", "plane"), ("line", "line"),
                 ("line", "plane"), ("plane", "plane")},
    "angle": {("line", "line"), ("line", "plane"), ("plane", "plane")},
}


from ...rotations import homogeneous, matrix_to_quat as _matrix_to_quat, quat_to_matrix  # noqa: E402


def unit(v: Sequence[float]) -> np.ndarray:
    """``v`` normalised; raises ValueError for a (near) zero vector."""
    a = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(a))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f"zero direction {a.tolist()}")
    return a / n


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """3x3 rotation to a quaternion (x, y, z, w) with w >= 0, as an array."""
    return np.array(_matrix_to_quat(np.asarray(R, dtype=float)))


def pose_matrix(position: Sequence[float] = (0.0, 0.0, 0.0),
                quaternion: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    """4x4 homogeneous transform from a position [m] and quaternion (x, y, z, w)."""
    return homogeneous(quat_to_matrix(quaternion), position)


def pose_parts(T: np.ndarray) -> tuple[list[float], list[float]]:
    """(position [m], quaternion xyzw) of a 4x4 transform, as plain lists."""
    return [float(v) for v in T[:3, 3]], [float(v) for v in matrix_to_quat(T[:3, :3])]


@dataclasses.dataclass
class MateEntity:
    """One side of a mate.

    Attributes:
        component: name of the component the entity belongs to.
        ref_type: point, line, circle, plane, cylinder, sphere or cone.
        point: point of the entity in the assembly frame [m] (on the axis,
            on the plane, or the centre).
        direction: unit direction in the assembly frame (line/axis direction,
            plane normal; zero for points and spheres).
        radius1, radius2: radii [m] (cylinder, sphere, cone, circle), else 0.
    """

    component: str
    ref_type: str
    point: np.ndarray
    direction: np.ndarray
    radius1: float = 0.0
    radius2: float = 0.0

    @property
    def kind(self) -> str:
        """Geometric kind of the entity: point, line or plane."""
        return GEOMETRIC_KIND[self.ref_type]

    def in_component(self, T_asm_comp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point, direction) expressed in the component frame."""
        R, p = T_asm_comp[:3, :3], T_asm_comp[:3, 3]
        return R.T @ (self.point - p), R.T @ self.direction


@dataclasses.dataclass
class Mate:
    """A mate between two entities.

    Attributes:
        name: the CAD mate name (a label; may repeat).
        type: coincident, concentric, perpendicular, parallel, tangent, distance, angle.
        alignment: aligned, anti_aligned or closest (relation of the two directions).
        flipped: the offset of a distance/tangent mate is measured along the
            negative direction of entity a (the side); see docs/cad_import.md.
        entities: (a, b); a belongs to the component assembled first (the reference).
        value: distance [m] or angle [rad] of distance/angle mates, else None.
        can_be_flipped: the exporter's capability flag (information only).
    """

    name: str
    type: str
    alignment: str
    flipped: bool
    entities: tuple[MateEntity, MateEntity]
    value: float | None = None
    can_be_flipped: bool | None = None
    #: False for a relation without contact (coaxial bores of two parts, aligned because a third part, a
    #: pin, passes through both): it fixes the final pose, never an insertion axis
    contact: bool = True

    @property
    def components(self) -> tuple[str, str]:
        return self.entities[0].component, self.entities[1].component


@dataclasses.dataclass
class Primitive:
    """A geometric primitive of a component, in the component frame [m].

    ``shape`` box (``size`` = x, y, z edge lengths) or cylinder (``size`` =
    radius, length; axis along local z), centred at ``T_comp_prim``.
    """

    shape: str
    size: tuple[float, ...]
    T_comp_prim: np.ndarray


@dataclasses.dataclass
class Component:
    """A part of the assembly.

    Attributes:
        name: unique name; also the task input prefix (``<name>_frame``).
        T_asm_comp: pose of the component frame in the assembly frame (assembled).
        T_comp_grasp: grasp frame in the component frame (where the gripper's
            tool frame sits when holding it); identity by default.
        fixed: True for the reference part (not moved by the robot).
        insertion_direction: unit direction, in the assembly frame, in which the
            part moves when it is inserted (None: derive it).
        geometry: primitives for drawing and path checks (may be empty).
        brep: the component's B-rep when read from a STEP file (a
            :class:`~..readers.step_reader.StepComponent`: OCC shape in the part frame, colour);
            used for the sweep directions and the meshes. None otherwise.
    """

    name: str
    T_asm_comp: np.ndarray
    T_comp_grasp: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(4))
    fixed: bool = False
    insertion_direction: np.ndarray | None = None
    geometry: list[Primitive] = dataclasses.field(default_factory=list)
    brep: Any = None


@dataclasses.dataclass
class Assembly:
    """A whole assembly.

    Attributes:
        name: assembly name (``<asm>`` of the file names).
        components: by name, in assembly order.
        mates: all mates, in file order.
        dims: overall height, width, depth of the assembly [m] (exporter's dims line), if known.
        removal_flags: the exporter's raw ``dir`` flags (x+, x-, y+, y-, z+, z-) and the
            component they were found for, if read from a thesis file.
        assumptions: every gap that a reader filled from defaults, in words.
        source: the file it was read from.
    """

    name: str
    components: dict[str, Component]
    mates: list[Mate]
    dims: tuple[float, float, float] | None = None
    removal_flags: tuple[str, tuple[int, ...]] | None = None
    assumptions: list[str] = dataclasses.field(default_factory=list)
    source: str = ""
    #: how the fixed part was chosen: "file" (the file or side file says), "default" (a reader's fallback,
    #: which the assembly planner replaces), "user" (--base), "planner" (most contacts / largest volume)
    base_source: str = "file"

    @property
    def base(self) -> str:
        """Name of the (first) fixed component."""
        for c in self.components.values():
            if c.fixed:
                return c.name
        return next(iter(self.components))

    def moving(self) -> list[str]:
        """Names of the components that get assembled (all but the fixed ones), in order."""
        return [c.name for c in self.components.values() if not c.fixed]

    def pairs(self) -> list[tuple[str, str]]:
        """Component pairs that share mates, in first-mate order (reference first)."""
        seen: list[tuple[str, str]] = []
        for m in self.mates:
            a, b = m.components
            key = (a, b)
            if key not in seen and (b, a) not in seen:
                seen.append(key)
        return seen

    def mates_between(self, a: str, b: str) -> list[Mate]:
        return [m for m in self.mates if set(m.components) == {a, b}]

    def mates_of(self, name: str) -> list[Mate]:
        return [m for m in self.mates if name in m.components]


def mate_problem(mate: Mate) -> str | None:
    """Why ``mate`` is not supported, or None when it is."""
    ea, eb = mate.entities
    for e in (ea, eb):
        if e.ref_type == "set":
            return f"mate '{mate.name}': entity type 'set' (6) is not supported"
    if mate.type not in SUPPORTED:
        return f"mate '{mate.name}': unknown mate type '{mate.type}'"
    ka, kb = _kind_for(mate.type, ea), _kind_for(mate.type, eb)
    ka2 = "cylinder" if mate.type == "tangent" and ea.ref_type == "cylinder" else \
        ("sphere" if mate.type == "tangent" and ea.ref_type == "sphere" else ka)
    kb2 = "cylinder" if mate.type == "tangent" and eb.ref_type == "cylinder" else \
        ("sphere" if mate.type == "tangent" and eb.ref_type == "sphere" else kb)
    combos = SUPPORTED[mate.type]
    if (ka2, kb2) not in combos and (kb2, ka2) not in combos:
        valid = ", ".join(sorted(f"{x}-{y}" for x, y in combos))
        return (f"mate '{mate.name}': {mate.type} between {ea.ref_type} and {eb.ref_type} is not supported; "
                f"valid: {valid}")
    if mate.type in ("distance", "angle") and mate.value is None:
        return f"mate '{mate.name}': {mate.type} mate without a value"
    if mate.type == "tangent":
        r = ea.radius1 if ea.ref_type in ("cylinder", "sphere") else eb.radius1
        if not r > 0:
            return f"mate '{mate.name}': tangent mate needs a radius > 0 on its cylinder/sphere"
    if ea.component == eb.component:
        return f"mate '{mate.name}': both entities on component '{ea.component}'"
    return None


def _kind_for(mate_type: str, e: MateEntity) -> str:
    """Geometric kind of ``e`` inside a mate of ``mate_type`` (circles: axis or centre)."""
    if e.ref_type == "circle":
        return "line" if mate_type in ("concentric", "parallel", "perpendicular", "angle") else "point"
    if e.ref_type == "sphere" and mate_type == "concentric":
        return "point"
    return GEOMETRIC_KIND[e.ref_type]


def kind_in_mate(mate: Mate, index: int) -> str:
    """Geometric kind (point/line/plane) of entity ``index`` of ``mate``."""
    return _kind_for(mate.type, mate.entities[index])
