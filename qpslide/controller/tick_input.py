"""Stages 0-2 of a tick, both kinds: checked input, kinematics, proximity.

The 3-D case (``jaco3``, ``task="position"``) inverts the 3×3 translational
Jacobian (:func:`inverse3`, :class:`SingularJacobianError` beyond
``MAX_CONDITION``); a joint-space tick inverts nothing. Either way the stages end
in one :class:`~qpslide.limitations.TickInput`, the limitations' input.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from qpslide.checks import positive as _positive
from qpslide.errors import ConfigurationError, InvalidInputError
from qpslide.halfspaces import as_vector
from qpslide.kinematics import KinematicState
from qpslide.limitations import TickInput
from qpslide.proximity import Proximity, segment_proximities
from qpslide.scene import Scene

#: Largest accepted Frobenius condition number ``||J||_F ||J^-1||_F`` of the
#: end-effector Jacobian (>= its 2-norm condition number).
MAX_CONDITION = 1e6
#: Longest accepted tick [s]: a controller ticking more slowly than 1 Hz is not
#: in control of anything.
MAX_DT = 1.0
#: Shortest accepted tick [s]: no controller runs at more than 1 MHz, and the
#: tick's bounds divide by dt^2 (below ~1e-154 s that overflows).
MIN_DT = 1e-6


class SingularJacobianError(ConfigurationError):
    """The end-effector Jacobian is singular or ill-conditioned at this ``q``.

    The singularity limitations keep a controlled arm away from this; it can
    still happen when the controller is started at (or moved by other means
    into) a singular configuration. Such a ``q`` is valid input (it is within
    the joint limits): :meth:`~qpslide.controller.SlidingController.step`
    then solves the tick in joint space, where nothing is inverted, and raises
    this only when the controller is ``strict`` (``tick_input`` always does).

    Attributes:
        argument: ``"q"``.
        condition: The Frobenius condition number (``inf`` if det J = 0).
    """

    def __init__(self, condition: float) -> None:
        super().__init__(
            "q",
            f"the end-effector Jacobian is singular (Frobenius condition number "
            f"{condition:.3g} > {MAX_CONDITION:.0g}): move the arm away from the "
            "singularity (stretched elbow, point above the shoulder) in joint space "
            "before using the controller",
        )
        self.condition = condition


def inverse3(
    J: Sequence[Sequence[float]],
) -> tuple[tuple[tuple[float, ...], ...], float, float]:
    """Inverse of a 3×3 matrix by its adjugate, its determinant and condition.

    On Python floats (the tick's lane): the numpy calls would cost more than
    the arithmetic.

    Args:
        J: 3 rows of 3 floats.

    Returns:
        ``(J^-1, det J, ||J||_F ||J^-1||_F)``, the inverse as 3 rows; the
        condition is ``inf`` and the inverse NaN when ``det J = 0``.
    """
    (a, b, c), (d, e, f), (g, h, i) = J
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    if det == 0.0:
        return ((math.nan,) * 3,) * 3, 0.0, math.inf
    k = 1.0 / det
    inv = (
        (c0 * k, (c * h - b * i) * k, (b * f - c * e) * k),
        (c1 * k, (a * i - c * g) * k, (c * d - a * f) * k),
        (c2 * k, (b * g - a * h) * k, (a * e - b * d) * k),
    )
    fro2 = a * a + b * b + c * c + d * d + e * e + f * f + g * g + h * h + i * i
    (p, q, r), (s, t, u), (v, w, x) = inv
    inv2 = p * p + q * q + r * r + s * s + t * t + u * u + v * v + w * w + x * x
    return inv, det, math.sqrt(fro2 * inv2)


def fastest(scene: Scene) -> tuple[float, tuple[tuple[float, ...], ...]]:
    r"""How fast the scene's objects move: ``(speed, turning zones)``.

    ``speed`` [m/s] is the largest :math:`|v| + |\omega| \rho` of an obstacle
    (:attr:`~qpslide.geometry.Obstacle.max_point_speed`) or the :math:`|v|`
    of a zone that only translates. A turning zone's planes are unbounded, so
    its speed near the arm depends on where the arm is: its motion
    ``(v, w, c)`` is returned for :meth:`TickInputStages._world` to bound at
    the tick.
    """
    speed, turning = 0.0, []
    for item in scene:
        if not item.moving:
            continue
        if math.isfinite(item.max_point_speed):
            speed = max(speed, item.max_point_speed)
        else:
            turning.append(item.motion)
    return speed, tuple(turning)


class TickInputStages:
    """Stages 0-2 of :class:`~qpslide.controller.SlidingController`'s tick.

    A part of the controller (it reads the attributes its ``__init__`` sets:
    ``robot``, ``task``, ``scene``, the capsules' radii and self pairs, the
    proximity state), one method a stage so that a benchmark can time them.
    """

    def tick_input(
        self, q: np.ndarray, dt: float, scene: Scene | None = None
    ) -> TickInput:
        """Kinematics, Jacobian inverse and proximity of ``q`` (steps 1-2).

        Args:
            q: A configuration already checked by ``robot.check_configuration``,
                shape (nq,).
            dt: Tick duration [s], > 0 (checked by the caller).
            scene: The latest scene (it becomes ``controller.scene``), or
                ``None``: the last one.

        Raises:
            SingularJacobianError: :math:`J` singular or ill-conditioned (the
                3-D case only: in joint space nothing is inverted).
            InvalidInputError: ``scene`` is not a Scene.
        """
        self._take_scene(scene)
        return self._input(q, dt)

    def _input(self, q: np.ndarray, dt: float) -> TickInput:
        """:meth:`tick_input` on the scene already taken (the tick's own call)."""
        if self.joint_space:
            return self._joint_input(q, dt)
        state, J_inv, det = self._kinematics(q)
        return self._tick(q, state, J_inv, det, self._proximities(state), dt)

    # The stages of a tick, one method each, so that a benchmark can time them
    # separately on the very code ``step`` runs.

    def _check(
        self, q: np.ndarray, v_user: ArrayLike, dt: float
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Validated ``(q, v_u, dt)`` (stage 0)."""
        step = _positive("dt", dt, "s")
        if step > MAX_DT:
            raise InvalidInputError(
                "dt",
                f"a tick of {step:g} s is longer than {MAX_DT:g} s: call step() at "
                "the control rate (e.g. dt = 0.01 s at 100 Hz)",
            )
        if step < MIN_DT:
            raise InvalidInputError(
                "dt",
                f"a tick of {step:.7g} s is shorter than {MIN_DT:g} s: give dt in "
                "seconds (e.g. dt = 0.01 s at 100 Hz)",
            )
        return (
            self.robot.check_configuration(q),
            as_vector(v_user, "v_user", self.task.size),
            step,
        )

    def _kinematics(
        self, q: np.ndarray
    ) -> tuple[KinematicState, tuple[tuple[float, ...], ...], float]:
        """``(state, J^-1 as 3 rows of floats, det J)`` of a checked ``q`` (stage 1).

        Raises:
            SingularJacobianError: :math:`J` singular or ill-conditioned.
        """
        state = self.robot.kinematics(q)
        J_inv, det, cond = inverse3(state.ee_jacobian_rows)
        if not cond <= MAX_CONDITION:
            raise SingularJacobianError(cond)
        return state, J_inv, det

    def _joint_kinematics(
        self, q: np.ndarray
    ) -> tuple[KinematicState, tuple[float, ...], np.ndarray]:
        """``(state, angles, J)`` of a checked ``q`` (stage 1 in joint space).

        The angles as nv floats, the task Jacobian shape (k, nv); nothing is
        inverted.
        """
        state = self.robot.kinematics(q)
        return state, self.robot.angle_values(q), self.task.jacobian(state)

    def _take_scene(self, scene: Scene | None) -> None:
        """The tick's scene, read once: ``scene``, else the latest one.

        The proximity state follows it (obstacles matched by name); every
        later stage of the tick reads ``self._proximity.scene``, never
        :attr:`scene` again, so a scene handed over by another thread during
        the tick waits for the next one.
        """
        if scene is not None:
            self.scene = scene  # (checks it)
        latest = self._scene  # one read: the whole tick sees this scene
        if latest is not self._proximity.scene:
            self._proximity.follow(latest)
            self._world_speed = fastest(latest)

    def _world(self, tick: TickInput) -> float:
        r"""How far [m] the tick's objects may move in it, near the arm.

        :math:`W = s\,\Delta t`, ``s`` the scene's fastest point
        (:func:`fastest`); a turning zone's points within :math:`d_i` of a
        capsule are at most :math:`\rho = \max_e |e - c| + r + d_i` from its
        center (capsule ends :math:`e`, radii :math:`r`), so they move at most
        at :math:`|v| + |\omega| \rho`.
        """
        speed, turning = self._world_speed
        if turning:
            far = max(self._radii) + self._d_i
            for vx, vy, vz, wx, wy, wz, cx, cy, cz in turning:
                rho = far + max(
                    math.dist(end, (cx, cy, cz))
                    for x0, y0, z0, x1, y1, z1 in tick.state.segments
                    for end in ((x0, y0, z0), (x1, y1, z1))
                )
                spin = math.sqrt(wx * wx + wy * wy + wz * wz)
                move = math.sqrt(vx * vx + vy * vy + vz * vz)
                speed = max(speed, move + spin * rho)
        return speed * tick.dt

    def _proximities(self, state: KinematicState) -> tuple[Proximity, ...]:
        """Proximity records of the state's capsules (stage 2)."""
        return segment_proximities(
            state.capsule_names,
            state.segments,
            self._radii,
            self._proximity.scene,
            self._d_i,
            self._self_indices,
            self._proximity,
            self._self_allowances,
        )

    def _tick(
        self,
        q: np.ndarray,
        state: KinematicState,
        J_inv: tuple[tuple[float, ...], ...],
        det: float,
        records: tuple[Proximity, ...],
        dt: float,
    ) -> TickInput:
        """The limitations' input of stages 1 and 2 (end of stage 2)."""
        return TickInput._of(state, self.robot.angle_values(q), J_inv, det, records, dt)

    def _joint_tick(
        self,
        state: KinematicState,
        angles: tuple[float, ...],
        jacobian: np.ndarray,
        records: tuple[Proximity, ...],
        dt: float,
    ) -> TickInput:
        """The limitations' input of a joint-space tick (end of stage 2)."""
        return TickInput._of(
            state, angles, self._identity, math.nan, records, dt, jacobian, True
        )

    def _joint_input(self, q: np.ndarray, dt: float) -> TickInput:
        """The joint-space tick input of a checked ``q`` (rows over q̇)."""
        state, angles, jacobian = self._joint_kinematics(q)
        return self._joint_tick(state, angles, jacobian, self._proximities(state), dt)
