"""Expression types (Scalar, Vector, Rotation, Frame, Twist, Wrench) and functions on them."""
from .types import (Expr, Frame, Rotation, Scalar, Twist, Vector, Wrench, as_scalar, as_vector, cross,
                    from_flat, SIZES, TYPES)
from .functions import *  # noqa: F401,F403
from .functions import __all__ as _fn_all

__all__ = ["Expr", "Frame", "Rotation", "Scalar", "Twist", "Vector", "Wrench", "as_scalar", "as_vector",
           "cross", "from_flat", "SIZES", "TYPES"] + list(_fn_all)
