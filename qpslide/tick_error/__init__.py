r"""The second-order error of a control tick, per capsule and self pair.

The rows of a tick are first-order: exact along the tangent of each point's
path. A point of a capsule :math:`c` leaves that tangent, in a tick
:math:`\Delta t`, by at most :math:`e_c = \tfrac12 A_c \Delta t^2`
(:mod:`qpslide.tick_error.levers`: each joint's lever and the acceleration bound
:math:`A_c`). Only a body near contact is watched, and only as much as its
clearance needs (:mod:`qpslide.tick_error.watch`: :class:`TickError`, the error
:math:`\bar e` each body may make without its clearance going below
:math:`d_s - E`); the joints' speed rows are narrowed to caps within which no
joint velocity breaks that (:mod:`qpslide.tick_error.caps`).
"""

from qpslide.tick_error.levers import Levers, acceleration, chain_levers
from qpslide.tick_error.watch import TickError, tick_error_model

__all__ = ["Levers", "TickError", "acceleration", "chain_levers", "tick_error_model"]
