r"""The experiment's conditions: what each turns the operator's command into.

Every condition reads the same rows the controller builds for the tick (so the
comparison is about *processing*, not about detection) and returns the
end-effector velocity sent to the robot, shape (3,) [m/s]:

* ``stop``: the commercial behaviour and the paper's baseline: when the command
  would drive the robot into a detected limitation (any row violated by
  :math:`v_u`), the velocity is set to zero; otherwise :math:`v_u` passes.
* ``slide``: qpslide with the paper's activation (``b = 0`` once detected).
* ``slide-damper``: qpslide with a velocity damper (approach slowed smoothly).
* ``sequential``: the same rows projected one after another (Fig. 3): not
  simultaneous, can trespass a row handled earlier.
* ``potential-field``: a reactive virtual spring-damper on the contact rows
  (obstacles, zones, self pairs, shoulder; joint limits are left to the
  mechanical stops), as Section I describes:
  :math:`v = v_u + \sum_i \hat a_i (k\, s_i - c\, s_i \min(0, \hat a_i^T v_u))`,
  with :math:`s_i = \max(0, 1 + b_i / \xi)` the depth of row ``i`` in its
  damper band (0 at the detection distance, 1 at the safety distance), spring
  ``k`` [m/s] and damping ``c`` (dimensionless). It pushes only after the robot
  is inside the band, and nothing bounds the result.
"""

from __future__ import annotations

import numpy as np

from qpslide.halfspaces import HalfSpaces
from qpslide.methods.sequential import sequential_rule
from qpslide.sliding import solve

CONDITIONS = ("stop", "slide", "slide-damper", "sequential", "potential-field")
#: Conditions that read the damper's offsets instead of the paper's.
DAMPER_ROWS = ("slide-damper", "potential-field")
#: Spring [m/s] and damping (dimensionless) of the potential field.
FIELD_SPRING = 0.15
FIELD_DAMPING = 1.0


def command(
    condition: str, problem: HalfSpaces, v_u: np.ndarray, damper_gain: float
) -> np.ndarray:
    r"""The velocity sent to the robot under ``condition``.

    Args:
        condition: One of :data:`CONDITIONS`.
        problem: The tick's rows (paper offsets, or damper offsets for
            :data:`DAMPER_ROWS`).
        v_u: The operator's command, shape (3,) [m/s].
        damper_gain: The damper's :math:`\xi` [m/s] (potential field depth).

    Returns:
        Shape (3,) [m/s].
    """
    if problem.m == 0:
        return v_u.copy()
    if condition in ("slide", "slide-damper"):
        return solve(problem, v_u, on_infeasible="least_violation").velocity
    if condition == "stop":
        violated = (problem.slack(v_u) < -1e-12).any()
        return np.zeros(3) if violated else v_u.copy()
    if condition == "sequential":
        return sequential_rule(problem.unit_normals, problem.unit_offsets, v_u)
    if condition == "potential-field":
        A = problem.unit_normals
        contact = np.array(
            [not lab.startswith(("joint", "elbow")) for lab in problem.labels]
        )
        depth = np.maximum(0.0, 1.0 + problem.offsets / damper_gain) * contact
        toward = np.minimum(0.0, A @ v_u)
        push = FIELD_SPRING * depth - FIELD_DAMPING * depth * toward
        return v_u + A.T @ push
    raise ValueError(condition)  # unreachable: validated by the runner
