r"""qpslide: the user's velocity slides along every limitation of a collaborative robot.

Every limitation (an obstacle, a protection zone, a joint limit, a singularity,
another link) becomes a half-space of end-effector velocities
:math:`a_i^T v \ge b_i`; qpslide returns the velocity closest to the one the user
commands that respects all of them at once.

Quick use::

    import qpslide
    v = qpslide.slide([-1.0, -2.0, 0.5], [[1, 0, 0], [-1, 1, 0]])   # -> [0, 0, 0.5]

    problem = qpslide.HalfSpaces(normals, offsets, labels)
    result = qpslide.solve(problem, v_user, method="qp", solver="osqp")
    result.velocity, result.active_labels, result.certificate
"""

from qpslide.batch import slide_batch
from qpslide.controller import ControllerStep, SingularJacobianError, SlidingController
from qpslide.errors import (
    ConcurrentUseError,
    ConfigurationError,
    InfeasibleLimitationsError,
    InvalidInputError,
    ModelError,
    QPSlideError,
    SolverFailedError,
    SolverNotInstalledError,
    UnknownMethodError,
    UnknownSolverError,
)
from qpslide.geometry import (
    Box,
    BoxZone,
    ConvexPolyhedron,
    Cylinder,
    HalfSpaceZone,
    Sphere,
)
from qpslide.halfspaces import HalfSpaces
from qpslide.methods.qp import installed_solvers, known_solvers
from qpslide.result import SlidingResult
from qpslide.robot import Robot, load_robot
from qpslide.scene import Scene
from qpslide.sliding import METHODS, slide, solve

__version__ = "0.1.0"

__all__ = [
    "METHODS",
    "Box",
    "BoxZone",
    "ConcurrentUseError",
    "ConfigurationError",
    "ControllerStep",
    "ConvexPolyhedron",
    "Cylinder",
    "HalfSpaceZone",
    "HalfSpaces",
    "InfeasibleLimitationsError",
    "InvalidInputError",
    "ModelError",
    "QPSlideError",
    "Robot",
    "Scene",
    "SingularJacobianError",
    "SlidingController",
    "SlidingResult",
    "SolverFailedError",
    "SolverNotInstalledError",
    "Sphere",
    "UnknownMethodError",
    "UnknownSolverError",
    "__version__",
    "installed_solvers",
    "known_solvers",
    "load_robot",
    "slide",
    "slide_batch",
    "solve",
]
