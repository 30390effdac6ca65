"""geometric3: the thesis's CAD-mate constraint library (Appendix A) plus Distance and Angle mates.

Everything is importable under the thesis names::

    from etasl_ros_control.geometric3 import Concentric, Coincident_plane_plane, ANTI_ALIGNED
    Concentric(context=ctx, point_a=p_hole, dir_a=z_hole, point_b=p_peg, dir_b=z_peg)

Modules: ``args`` (Point/Direction, alignment codes, argument checks),
``helpers`` (distance_* / angle_* expressions), ``mates`` (one function per
mate), ``table`` (entities, DOF, math per mate; docs/geometric3.md),
``free_body`` (6-variable free body) and ``examples`` (random mate
arguments) for tests, benchmarks and figures.
"""
from .args import ALIGNED, ANTI_ALIGNED, CLOSEST, Direction, Point
from .helpers import __all__ as _helpers_all
from .helpers import *  # noqa: F401,F403
from .mates import __all__ as _mates_all
from .mates import *  # noqa: F401,F403
from .table import MATES, MateInfo, mate_info

__all__ = ["ALIGNED", "ANTI_ALIGNED", "CLOSEST", "Point", "Direction", "MATES", "MateInfo", "mate_info"] \
    + list(_helpers_all) + list(_mates_all)
