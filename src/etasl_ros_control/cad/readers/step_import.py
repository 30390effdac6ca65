"""A STEP assembly -> the mate model (:class:`~..model.assembly.Assembly`): read, infer the mates, apply the side file.

Steps: :func:`.step_reader.read_step` (tree, placements, features, mm -> m),
:func:`.inference.infer_mates` (contacts in the assembled state), the side
file (:mod:`.step_side`: base part, grasp frames, mates by name, ignored
mates). Distance / angle values and flipped states that the side file does
not give are measured in the assembled state. Every default taken and every
inferred mate (with its faces, confidence and fit) is listed in
``Assembly.assumptions``.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ...exceptions import CadImportError
from ..model.geometry import measure_value
from .inference import InferredMate, infer_mates
from ..model.assembly import Assembly, Component, Mate, mate_problem
from .step_reader import read_step
from .step_side import StepSide, load_step_side, resolve_selector, side_file_for_step

__all__ = ["read_step_mates", "STEP_SUFFIXES"]

STEP_SUFFIXES = (".step", ".stp", ".STEP", ".STP")


def _same_entities(a: Mate, b: Mate) -> bool:
    def key(m: Mate):
        return {(e.component, e.ref_type, tuple(np.round(e.point, 6)), tuple(np.round(e.direction, 6)))
                for e in m.entities}
    return a.type == b.type and key(a) == key(b)


def _named_mates(sd: StepSide, sa, assumptions: list[str]) -> list[Mate]:
    """The side file's mates by name, their entities resolved on the parts; unset values measured (noted)."""
    named: list[Mate] = []
    for nm in sd.mates:
        ents = []
        for j, sel in enumerate(nm.selectors):
            _, e = resolve_selector(sd, sel, sa.components[sel["component"]], f"mate '{nm.name}' entity {j}")
            ents.append(e)
        m = Mate(nm.name, nm.type, nm.alignment, bool(nm.flipped), (ents[0], ents[1]), nm.value, None)
        if nm.type in ("distance", "angle", "tangent"):
            measured, mflip = measure_value(m)
            if nm.flipped is None:
                m.flipped = mflip
                if nm.type != "angle":
                    assumptions.append(f"mate '{nm.name}': flipped = {mflip} (measured in the assembled state)")
            if nm.type in ("distance", "angle") and nm.value is None:
                m.value = measured
                assumptions.append(f"mate '{nm.name}': {nm.type} value {measured:.6g} "
                                   f"{'rad' if nm.type == 'angle' else 'm'} measured in the assembled state")
        elif nm.value is not None:
            raise CadImportError(sd.path, nm.line, f"mate '{nm.name}': a {nm.type} mate has no value")
        why = mate_problem(m)
        if why:
            raise CadImportError(sd.path, nm.line, why)
        named.append(m)
    return named


def _kept_inferred(path: str, inferred: list[InferredMate], named: list[Mate], sd: StepSide,
                   assumptions: list[str]) -> list[Mate]:
    """The inferred mates the side file neither ignores nor replaces (each noted with its faces)."""
    mates: list[Mate] = []
    for im in inferred:
        m = im.mate
        if m.name in sd.ignore:
            assumptions.append(f"inferred mate {im.describe()}: ignored (side file)")
            continue
        if any(n.name == m.name for n in named):
            assumptions.append(f"inferred mate {m.name}: replaced by the side file's mate of that name")
            continue
        if any(_same_entities(m, n) for n in named):
            assumptions.append(f"inferred mate {m.name}: the same as a side-file mate; kept once")
            continue
        why = mate_problem(m)
        if why:
            raise CadImportError(path, None, f"inferred {why}")
        mates.append(m)
        assumptions.append(f"inferred mate {im.describe()}")
    return mates


def read_step_mates(path: str | Path, side: str | Path | None = None) -> Assembly:
    """Read the STEP assembly at ``path`` with its side file (default ``<path>.yaml`` when it exists).

    Raises:
        CadImportError: a bad STEP or side file (file:line), a moving part without any mate.
    """
    path = str(path)
    sa = read_step(path)
    names = list(sa.components)
    sp = Path(side) if side is not None else side_file_for_step(path)
    assumptions: list[str] = list(sa.notes)
    if sp.exists():
        sd = load_step_side(sp, names)
    elif side is not None:
        raise CadImportError(str(sp), None, "side file not found")
    else:
        sd = StepSide(str(sp))
        assumptions.append(f"no side file ({sp.name}): mates from the geometry only, defaults below")
    base = sd.base or names[0]
    if sd.base is None:
        assumptions.append(f"reference part: '{base}' (the first component of the file)")
    inferred: list[InferredMate] = infer_mates(sa, sd.tolerances)
    known = {im.mate.name for im in inferred}
    for n in sd.ignore:
        if n not in known:
            raise CadImportError(sd.path, sd.line("ignore"), f"ignore: no inferred mate '{n}'; inferred: "
                                                             f"{', '.join(sorted(known)) or '(none)'}")
    named = _named_mates(sd, sa, assumptions)
    mates = _kept_inferred(path, inferred, named, sd, assumptions)
    mates += named
    comps: dict[str, Component] = {}
    for n, sc in sa.components.items():
        G = sd.grasp.get(n)
        if G is None:
            G = np.eye(4)
            if n != base:
                assumptions.append(f"component '{n}': grasp frame at the part origin (identity)")
        comps[n] = Component(n, sc.T_asm_comp.copy(), G, n == base or sd.fixed.get(n, False),
                             sd.insertion.get(n), [], sc)
    asm = Assembly(sa.name, comps, mates, assumptions=assumptions, source=path,
                   base_source="file" if sd.base is not None else "default")
    touched = {c for m in mates for c in m.components}
    for n in asm.moving():
        if n not in touched:
            raise CadImportError(path, sa.line_of(n), f"{sa.entity_of(n)}: component '{n}' touches no other part: "
                                                      f"no mate inferred (tolerances "
                                             f"{dataclasses.asdict(sd.tolerances)}); give its mates by name in "
                                             f"{Path(sd.path).name}")
    if not mates:
        raise CadImportError(path, None, "no mates: the parts do not touch in the assembled state")
    return asm
