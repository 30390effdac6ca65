"""Random example arguments for every mate (used by the tests, the benchmark and the doc figures).

Entity a is fixed in the world, entity b is carried by a body frame (or the
other way round with ``moving="a"``); all values are drawn from a seeded
numpy Generator so every use is reproducible.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..expressions import Frame, Vector
from .table import MATES

__all__ = ["example_arguments", "unit"]


def unit(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit vector."""
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def example_arguments(function: str, rng: np.random.Generator, body: Frame, moving: str = "b",
                      values: dict[str, Any] | None = None) -> dict[str, Any]:
    """Keyword arguments (without ``context``) for ``function`` with random entities.

    Args:
        function: a mate name from the table.
        rng: the random generator.
        body: pose of the moving body ``T_w_body`` (e.g. from :func:`~.free_body.free_body`).
        moving: ``"b"`` (entity b, the sphere center included, on the body) or ``"a"``.
        values: fixed values for r / distance / angle / alignment / side (override the random ones).

    Returns:
        kwargs with points/directions as Vector expressions (world frame) and values.
    """
    info = MATES[function]
    values = dict(values or {})
    out: dict[str, Any] = {}
    for spec in info.args:
        n = spec.name
        if n in values:
            continue
        on_body = (n.endswith("_b") or n == "center") == (moving == "b")
        if spec.kind == "point":
            if on_body:
                out[n] = body * Vector(rng.uniform(-0.1, 0.1, 3))
            else:
                out[n] = Vector(rng.uniform(-0.3, 0.3, 3))
        elif spec.kind == "direction":
            d = unit(rng)
            out[n] = body.rot * Vector(d) if on_body else Vector(d)
        elif spec.kind == "radius":
            out[n] = float(rng.uniform(0.05, 0.2))
        elif spec.kind in ("distance", "offset"):
            out[n] = float(rng.uniform(0.05, 0.3))
        elif spec.kind == "angle":
            deg = rng.choice([30.0, 60.0, -30.0]) if function == "Angle_line_plane" else rng.choice([30.0, 60.0, 120.0])
            out[n] = math.radians(float(deg))
    out.update(values)
    return out
