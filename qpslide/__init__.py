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

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

#: Where each public name lives. Modules are imported on first use (PEP 562), so
#: that ``import qpslide`` (and the command line's ``--help``, ``--version`` and
#: argument errors) does not pay for Pinocchio and coal until they are needed.
_EXPORTS = {
    "slide_batch": "qpslide.batch",
    "ControllerStep": "qpslide.controller",
    "ControllerSettings": "qpslide.controller",
    "DamperSettings": "qpslide.controller",
    "LimitationSettings": "qpslide.controller",
    "RecoverySettings": "qpslide.controller",
    "SolverSettings": "qpslide.controller",
    "SpeedSettings": "qpslide.controller",
    "TaskSettings": "qpslide.controller",
    "SingularJacobianError": "qpslide.controller",
    "SlidingController": "qpslide.controller",
    "ConcurrentUseError": "qpslide.errors",
    "ConfigurationError": "qpslide.errors",
    "InfeasibleLimitationsError": "qpslide.errors",
    "InvalidInputError": "qpslide.errors",
    "ModelError": "qpslide.errors",
    "QPSlideError": "qpslide.errors",
    "SolverFailedError": "qpslide.errors",
    "SolverNotInstalledError": "qpslide.errors",
    "UnknownMethodError": "qpslide.errors",
    "UnknownSolverError": "qpslide.errors",
    "Box": "qpslide.geometry",
    "BoxZone": "qpslide.geometry",
    "ConvexPolyhedron": "qpslide.geometry",
    "Cylinder": "qpslide.geometry",
    "HalfSpaceZone": "qpslide.geometry",
    "Sphere": "qpslide.geometry",
    "HalfSpaces": "qpslide.halfspaces",
    "PointCloud": "qpslide.point_cloud",
    "JointProblem": "qpslide.joint_problem",
    "JointResult": "qpslide.joint_result",
    "solve_joint": "qpslide.joint_sliding",
    "installed_solvers": "qpslide.methods.qp",
    "known_solvers": "qpslide.methods.qp",
    "Result": "qpslide.result",
    "SlidingResult": "qpslide.result",
    "Robot": "qpslide.robot",
    "load_robot": "qpslide.robot",
    "Scene": "qpslide.scene",
    "METHODS": "qpslide.sliding",
    "slide": "qpslide.sliding",
    "solve": "qpslide.sliding",
}

__all__ = [
    "METHODS",
    "Box",
    "BoxZone",
    "ConcurrentUseError",
    "ConfigurationError",
    "ControllerSettings",
    "ControllerStep",
    "ConvexPolyhedron",
    "Cylinder",
    "DamperSettings",
    "HalfSpaceZone",
    "HalfSpaces",
    "InfeasibleLimitationsError",
    "InvalidInputError",
    "JointProblem",
    "JointResult",
    "LimitationSettings",
    "ModelError",
    "PointCloud",
    "QPSlideError",
    "RecoverySettings",
    "Result",
    "Robot",
    "Scene",
    "SingularJacobianError",
    "SlidingController",
    "SlidingResult",
    "SolverFailedError",
    "SolverNotInstalledError",
    "SolverSettings",
    "SpeedSettings",
    "Sphere",
    "TaskSettings",
    "UnknownMethodError",
    "UnknownSolverError",
    "__version__",
    "installed_solvers",
    "known_solvers",
    "load_robot",
    "slide",
    "slide_batch",
    "solve",
    "solve_joint",
]


def __getattr__(name: str) -> object:
    """Import the module of a public name on first use, then keep the name."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'qpslide' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})


if TYPE_CHECKING:  # what static tools see: the same names, eagerly
    from qpslide.batch import slide_batch
    from qpslide.controller import (
        ControllerSettings,
        ControllerStep,
        DamperSettings,
        LimitationSettings,
        RecoverySettings,
        SingularJacobianError,
        SlidingController,
        SolverSettings,
        SpeedSettings,
        TaskSettings,
    )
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
    from qpslide.joint_problem import JointProblem
    from qpslide.joint_result import JointResult
    from qpslide.joint_sliding import solve_joint
    from qpslide.methods.qp import installed_solvers, known_solvers
    from qpslide.point_cloud import PointCloud
    from qpslide.result import Result, SlidingResult
    from qpslide.robot import Robot, load_robot
    from qpslide.scene import Scene
    from qpslide.sliding import METHODS, slide, solve
