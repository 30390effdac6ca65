"""Test helpers: config/cad/make_step.py imported as a module, and STEP files of small assemblies made on the fly."""
from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import numpy as np

CAD = Path(__file__).resolve().parents[1] / "config" / "cad"
_spec = importlib.util.spec_from_file_location("make_step", CAD / "make_step.py")
make_step = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_step)

from etasl_ros_control.cad.generation.step_writer import InstanceSpec, PartSpec, write_step  # noqa: E402


def write(path: Path, name: str, parts: list[tuple[str, object]], placements: list[tuple[str, str, np.ndarray]]
          ) -> Path:
    """A STEP file of ``parts`` [(part name, shape mm)] placed as [(instance, part, T mm)]."""
    write_step(path, name, [PartSpec(n, s) for n, s in parts],
               [InstanceSpec(i, p, T) for i, p, T in placements])
    return path


def copy_shipped(name: str, dst: Path, with_side: bool = True) -> Path:
    """A shipped STEP file copied to ``dst`` (with or without its side file)."""
    out = dst / f"{name}.step"
    shutil.copy(CAD / f"{name}.step", out)
    side = CAD / f"{name}.step.yaml"
    if with_side and side.exists():
        shutil.copy(side, dst / side.name)
    return out
