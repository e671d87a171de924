r"""What a :class:`~qpslide.controller.SlidingController` is told: its settings.

A newcomer chooses five things: the ``robot``, the ``scene``, the ``task``
(``"position"`` or ``"pose"``), the ``activation`` (``"paper"`` or
``"damper"``) and the two distances (``detection_distance`` :math:`d_i` and
``safety_distance`` :math:`d_s` [m]). Everything else has a documented default
and lives in one of six immutable, validated settings objects, each given to the
controller under its own snake-case name::

    controller = SlidingController(
        robot, scene, activation="damper",
        damper_settings=DamperSettings(damper_gain=0.2),
        limitation_settings=LimitationSettings(ignore=[("base_link", "*")]),
    )

* ``task_settings``: :class:`TaskSettings`, the pose metric's length and how
  the joints are chosen among those giving :math:`v_m`;
* ``solver_settings``: :class:`SolverSettings`, the method, the QP backend, the
  joint-space task tolerance and ``strict``;
* ``damper_settings``: :class:`DamperSettings`, the approach speeds at
  :math:`d_i` (``activation="damper"``);
* ``recovery_settings``: :class:`RecoverySettings`, how fast a violation is left;
* ``speed_settings``: :class:`SpeedSettings`, the bounds a tick obeys after the
  solve;
* ``limitation_settings``: :class:`LimitationSettings`, which limitations beyond
  obstacles and zones, and their bands.

The flat keywords of earlier versions (``damper_gain=0.2``) are still accepted:
each is the field of the same name of exactly one settings object
(:data:`FLAT`); :func:`gather` builds :class:`ControllerSettings` from either
form and refuses a flat keyword given with the object that holds it.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from qpslide import checks
from qpslide.errors import InvalidInputError
from qpslide.limitations import Limitation
from qpslide.limitations.activation import Activation
from qpslide.scene import DETECTION_DISTANCE
from qpslide.sliding import check_options
from qpslide.task import CHARACTERISTIC_LENGTH, Task

#: The lower-priority choices of joint velocities among those giving v_m.
SECONDARIES = ("least speed", "posture")
#: Largest posture gain [1/s].
MAX_POSTURE_GAIN = 100.0
#: The default task tolerance of the joint-space solve [m/s]: of the values
#: tried (3e-5, 5e-5, 1e-4) the largest that keeps the judge's sliding error
#: median under 0.1 mm/s on the UR5's and the Panda's wall pushes (UR5: 0.03,
#: 0.06, 0.14 mm/s; its ticks above 0.9 of a speed limit 34, 7, 18).
TASK_TOLERANCE = 5e-5


def _set(record: object, name: str, value: object) -> None:
    """Store a field's checked value on a frozen record (its ``__post_init__``)."""
    object.__setattr__(record, name, value)


@dataclass(frozen=True)
class TaskSettings:
    r"""How the task is weighed, and how the joints are chosen among those giving it.

    Attributes:
        characteristic_length: :math:`L` [m] of the pose metric
            :math:`\|v\|^2 + L^2 \|\omega\|^2`, in [0.001, 10]. Default 0.1 m
            (``qpslide.task.CHARACTERISTIC_LENGTH``, about the hand's size).
        secondary: How the joint velocities are chosen among those giving
            :math:`v_m` (a redundant arm, or a position task on 6 joints):
            ``"least speed"`` (default: the least :math:`\|\dot q\|`) or
            ``"posture"`` (closest to :math:`\dot q_p = k_p (\theta_{home} -
            \theta)`, ``robot.home``'s angles, continuous joints the short way
            round). :math:`\dot q_p` is scaled down to a quarter of each bound
            the tick obeys after the solve (:mod:`qpslide.tick_bounds`), so that
            the posture alone never slows the user's command.
        posture_gain: :math:`k_p` [1/s], 0 to 100. Default 1.

    Raises:
        InvalidInputError: A field out of range, named.
    """

    characteristic_length: float = CHARACTERISTIC_LENGTH
    secondary: str = "least speed"
    posture_gain: float = 1.0

    def __post_init__(self) -> None:
        _set(
            self,
            "characteristic_length",
            Task("pose", self.characteristic_length).length,
        )
        if self.secondary not in SECONDARIES:
            raise InvalidInputError(
                "secondary", f"unknown {self.secondary!r}; choose one of {SECONDARIES}"
            )
        gain = checks.positive("posture_gain", self.posture_gain, "1/s", zero_ok=True)
        if gain > MAX_POSTURE_GAIN:
            raise InvalidInputError(
                "posture_gain",
                f"expected at most {MAX_POSTURE_GAIN:g} [1/s] (a posture error of "
                f"1 rad asks {MAX_POSTURE_GAIN:g} rad/s), got {gain:g}",
            )
        _set(self, "posture_gain", gain)


@dataclass(frozen=True)
class SolverSettings:
    r"""How each tick's projection is computed, and what a failure does.

    Attributes:
        method: ``"enumeration"`` (default: the exact finite method, the 3-D
            enumeration or in joint space :func:`~qpslide.joint_sliding.
            solve_joint`'s active set) or ``"qp"``. The paper's literal rule,
            ``"paper"``, needs every offset to be 0, which the joints' speed
            limits never are: it is refused.
        solver: The QP backend for ``method="qp"`` (``None``: its default);
            must be ``None`` for ``"enumeration"``.
        task_tolerance: :math:`\delta` [m/s] >= 0 of the joint-space solve
            (:mod:`qpslide.joint_sliding.task_tolerance`): where the exact
            answer is a sliver (its last :math:`\delta` of task velocity costs
            joint speed out of proportion), the executed task velocity may
            differ from :math:`v_m` by :math:`\delta` in each weighted
            component (``step.result.exact_velocity`` keeps :math:`v_m`);
            elsewhere the answer is exact. The default,
            :data:`TASK_TOLERANCE`, keeps the sliding error within 0.1 mm/s;
            0: exact always.
        strict: ``False`` (default): on valid input ``step`` never raises; a
            tick no route certifies returns the safe answer (``step.status``
            ``"recovering"`` or ``"stopped"``, ``step.reason`` says why).
            ``True``: it raises instead (``SolverFailedError``,
            ``SingularJacobianError`` in the 3-D case).

    Raises:
        InvalidInputError: A field out of range, named; ``method="paper"``.
        UnknownMethodError, UnknownSolverError, SolverNotInstalledError: An
            unknown ``method`` or ``solver``, or one not installed.
    """

    method: str = "enumeration"
    solver: str | None = None
    task_tolerance: float = TASK_TOLERANCE
    strict: bool = False

    def __post_init__(self) -> None:
        check_options(self.method, self.solver, "least_violation")
        if self.method == "paper":
            raise InvalidInputError(
                "method",
                "the paper's literal rule is defined for b = 0 only, and every tick "
                "has rows with b < 0 (the joints' speed limits, the damper): "
                "compare it on a step's rows instead, qpslide.solve(step.problem, "
                "v_user, method='paper')",
            )
        tolerance = checks.positive(
            "task_tolerance", self.task_tolerance, "m/s", zero_ok=True
        )
        _set(self, "task_tolerance", tolerance)
        _set(self, "strict", checks.flag("strict", self.strict))


@dataclass(frozen=True)
class DamperSettings:
    r"""The approach allowed near a limitation (``activation="damper"`` only).

    A row's offset falls linearly from :math:`-\xi` at the detection distance to
    0 at the safety distance (:mod:`qpslide.limitations.activation`).

    Attributes:
        damper_gain: :math:`\xi` [m/s] > 0, the approach speed allowed at
            :math:`d_i` (obstacles, zones, self pairs, the shoulder). Default 0.1.
        joint_damper_gain: The angular :math:`\xi` [rad/s] > 0 (joint limits,
            the elbow). Default 0.5.

    Raises:
        InvalidInputError: A field not finite and > 0, named.
    """

    damper_gain: float = 0.1
    joint_damper_gain: float = 0.5

    def __post_init__(self) -> None:
        _set(
            self, "damper_gain", checks.positive("damper_gain", self.damper_gain, "m/s")
        )
        gain = checks.positive("joint_damper_gain", self.joint_damper_gain, "rad/s")
        _set(self, "joint_damper_gain", gain)


@dataclass(frozen=True)
class RecoverySettings:
    r"""How fast a violated limitation (:math:`d < d_s`) is left.

    Attributes:
        recovery_speed: Largest speed [m/s] >= 0 a violated distance row asks
            to leave it. Default 0.02.
        joint_recovery_speed: The same [rad/s] >= 0 for joint limits and the
            elbow. Default 0.2.
        max_recovery_speed: Largest speed [m/s] > 0 of any point of the arm (of
            the end-effector for ``jaco3``) while leaving a violated limitation:
            where the arm barely moves the limitation's point, its recovery is
            slowed to this instead of an unbounded speed (``step.slowed`` names
            those limitations; :mod:`qpslide.recovery`). Default 0.25.

    Raises:
        InvalidInputError: A field out of range, named.
    """

    recovery_speed: float = 0.02
    joint_recovery_speed: float = 0.2
    max_recovery_speed: float = 0.25

    def __post_init__(self) -> None:
        speed = checks.positive("recovery_speed", self.recovery_speed, "m/s", True)
        joint = checks.positive(
            "joint_recovery_speed", self.joint_recovery_speed, "rad/s", True
        )
        largest = checks.positive("max_recovery_speed", self.max_recovery_speed, "m/s")
        _set(self, "recovery_speed", speed)
        _set(self, "joint_recovery_speed", joint)
        _set(self, "max_recovery_speed", largest)


@dataclass(frozen=True)
class SpeedSettings:
    r"""The bounds every tick obeys after the solve (:mod:`qpslide.tick_bounds`).

    Attributes:
        max_speed: Largest user speed [m/s] > 0 acted on: a longer ``v_user`` is
            scaled down to it before the solve (``step.limited`` says ``"user
            speed"``). Default 0.25, the reduced speed of ISO 10218-1 for
            collaborative operation.
        velocity_limit_scale: Fraction in (0, 1] of the robot's joint speed
            limits (``robot.velocity_limits``, from the URDF) the controller may
            command. Default 1.
        max_tick_error: :math:`E` [m] > 0, the documented gap: a clearance kept
            by the damper never goes below its safety distance minus :math:`E`.
            Each tick's second-order error (:mod:`qpslide.tick_error`) is kept
            within what each record's clearance can spare above :math:`d_s - E`,
            and a violation shallower than :math:`E/2` is not pushed out.
            Default 5e-4 (0.5 mm).

    Raises:
        InvalidInputError: A field out of range, named.
    """

    max_speed: float = 0.25
    velocity_limit_scale: float = 1.0
    max_tick_error: float = 5e-4

    def __post_init__(self) -> None:
        _set(self, "max_speed", checks.positive("max_speed", self.max_speed, "m/s"))
        scale = checks.positive("velocity_limit_scale", self.velocity_limit_scale, "1")
        if not scale <= 1.0:
            raise InvalidInputError(
                "velocity_limit_scale",
                f"expected a fraction of the URDF's speed limits in (0, 1], got "
                f"{self.velocity_limit_scale!r}",
            )
        _set(self, "velocity_limit_scale", scale)
        error = checks.positive("max_tick_error", self.max_tick_error, "m")
        _set(self, "max_tick_error", error)


def _limitations(extra: object) -> tuple[Limitation, ...]:
    """``extra`` as a tuple of limitations, each with a callable ``rows``."""
    if isinstance(extra, (str, bytes)) or not isinstance(extra, Iterable):
        raise InvalidInputError(
            "extra",
            f"expected a sequence of limitations (objects with rows(tick) -> Rows), "
            f"got {extra!r}; use () for none",
        )
    out = tuple(extra)
    for item in out:
        if not callable(getattr(item, "rows", None)):
            raise InvalidInputError(
                "extra",
                f"{item!r} is not a limitation: it needs a method rows(tick) -> "
                "qpslide.limitations.Rows",
            )
    return out


@dataclass(frozen=True)
class LimitationSettings:
    r"""Which limitations the controller builds beyond obstacles and zones.

    Attributes:
        joint_margin: Detection band [rad] > 0 of the joint limits and of the
            elbow singularity (rows start this far from the limit); also the
            farthest a joint moves in one tick. Default 0.1.
        elbow_margin: Closest allowed :math:`|\theta_3 - \pi|` [rad] > 0, or
            ``None`` (off). ``jaco3`` only (the robot whose singular set is
            known); for another robot, pass an :class:`~qpslide.limitations.
            singularity.ElbowSingularity` in ``extra``. Default 0.15.
        shoulder_radius: Radius :math:`r_s` [m] >= 0 of the cylinder around
            joint 1's axis the end-effector point stays out of (at
            ``shoulder_radius + safety_distance``), or ``None`` (off).
            ``jaco3`` only, like ``elbow_margin``. Default 0.1.
        singular_value: The singularity limitation of any arm solved in joint
            space (:class:`~qpslide.limitations.singular_value.
            SingularValueLimitation`: the task Jacobian's smallest singular
            value stays above a threshold [m/rad]): ``"recommended"``
            (default: the thresholds measured on qpslide's arms,
            ``RECOMMENDED``; for an arm without a measurement the position
            task's, stop at 0.03 m/rad, detect at 0.10), an ``Activation`` of
            its own, or ``None`` (off). Not used by ``jaco3``'s end-effector
            ticks, which keep the elbow and shoulder rows.
        self_pairs: Capsule pairs checked for self-collision; ``None``
            (default): ``robot.self_collision_pairs`` (for a loaded URDF from
            a sweep of its capsules, :mod:`qpslide.self_collision`).
        ignore: ``(link, other)`` proximity pairs to skip (``other`` may be
            ``"*"``), see :class:`~qpslide.limitations.contact.
            ContactLimitation`. Default none.
        extra: More limitations (anything with ``rows(tick) -> Rows``).
            Default none.

    The names in ``self_pairs`` and ``ignore`` are checked against the robot's
    capsules when the controller is built.

    Raises:
        InvalidInputError: A field out of range or of the wrong kind, named.
    """

    joint_margin: float = 0.1
    elbow_margin: float | None = 0.15
    shoulder_radius: float | None = 0.1
    singular_value: Activation | str | None = "recommended"
    self_pairs: tuple[tuple[str, str], ...] | None = None
    ignore: tuple[tuple[str, str], ...] = ()
    extra: tuple[Limitation, ...] = field(default=())

    def __post_init__(self) -> None:
        _set(
            self,
            "joint_margin",
            checks.positive("joint_margin", self.joint_margin, "rad"),
        )
        if self.elbow_margin is not None:
            margin = checks.positive("elbow_margin", self.elbow_margin, "rad")
            _set(self, "elbow_margin", margin)
        if self.shoulder_radius is not None:
            radius = checks.positive("shoulder_radius", self.shoulder_radius, "m", True)
            _set(self, "shoulder_radius", radius)
        given = self.singular_value
        if not (
            given is None or given == "recommended" or isinstance(given, Activation)
        ):
            raise InvalidInputError(
                "singular_value",
                f"expected 'recommended', an Activation or None, got {given!r}",
            )
        if self.self_pairs is not None:
            _set(self, "self_pairs", checks.pairs("self_pairs", self.self_pairs))
        _set(self, "ignore", checks.pairs("ignore", self.ignore))
        _set(self, "extra", _limitations(self.extra))


#: The settings objects, by the keyword the controller takes each under.
GROUPS: dict[str, type] = {
    "task_settings": TaskSettings,
    "solver_settings": SolverSettings,
    "damper_settings": DamperSettings,
    "recovery_settings": RecoverySettings,
    "speed_settings": SpeedSettings,
    "limitation_settings": LimitationSettings,
}
#: Every flat keyword of earlier versions: the settings object that holds it,
#: as the field of the same name.
FLAT: dict[str, str] = {
    f.name: keyword for keyword, kind in GROUPS.items() for f in fields(kind)
}
#: The keywords a newcomer chooses, given to the controller directly.
CHOSEN = ("task", "activation", "detection_distance", "safety_distance")


@dataclass(frozen=True)
class ControllerSettings:
    r"""Everything a controller was told, validated (``controller.settings``).

    Attributes:
        task: ``"position"`` (the end-effector point's velocity [m/s], shape
            (3,)) or ``"pose"`` (a twist, linear [m/s] then angular [rad/s],
            shape (6,)); see :mod:`qpslide.task`. Default ``"position"``.
        activation: ``"paper"`` (default: :math:`b = 0` once detected) or
            ``"damper"`` (:class:`DamperSettings`).
        detection_distance: :math:`d_i` [m] > 0 for obstacles, zones, self
            pairs and the shoulder cylinder. Default 0.05.
        safety_distance: :math:`d_s` [m], ``0 <= d_s < d_i``. Default 0.01.
        task_settings, solver_settings, damper_settings, recovery_settings,
        speed_settings, limitation_settings: The six settings objects
        (module docstring), each with its defaults when not given.

    Raises:
        InvalidInputError: An unknown task or activation, a distance out of
            range; a settings object of the wrong type.
    """

    task: str = "position"
    activation: str = "paper"
    detection_distance: float = DETECTION_DISTANCE
    safety_distance: float = 0.01
    task_settings: TaskSettings = field(default_factory=TaskSettings)
    solver_settings: SolverSettings = field(default_factory=SolverSettings)
    damper_settings: DamperSettings = field(default_factory=DamperSettings)
    recovery_settings: RecoverySettings = field(default_factory=RecoverySettings)
    speed_settings: SpeedSettings = field(default_factory=SpeedSettings)
    limitation_settings: LimitationSettings = field(default_factory=LimitationSettings)

    def __post_init__(self) -> None:
        Task(self.task)  # an unknown task, named
        distances = Activation(
            self.activation, self.detection_distance, self.safety_distance
        )
        _set(self, "detection_distance", distances.detection_distance)
        _set(self, "safety_distance", distances.safety_distance)
        for keyword, kind in GROUPS.items():
            if not isinstance(getattr(self, keyword), kind):
                raise InvalidInputError(
                    keyword,
                    f"expected a qpslide.{kind.__name__} (or None for its "
                    f"defaults), got {getattr(self, keyword)!r:.80}",
                )

    def __getattr__(self, name: str) -> Any:
        """A flat name (``settings.damper_gain``): the field of its object."""
        keyword = FLAT.get(name)
        if keyword is None:
            raise AttributeError(f"ControllerSettings has no setting {name!r}")
        return getattr(getattr(self, keyword), name)


def gather(
    chosen: Mapping[str, object],
    groups: Mapping[str, object | None],
    flat: Mapping[str, object],
) -> ControllerSettings:
    """The controller's settings from its keywords, grouped or flat.

    Args:
        chosen: The four chosen values (:data:`CHOSEN`), by name.
        groups: Each settings object given, by its keyword (:data:`GROUPS`), or
            ``None`` for its defaults.
        flat: The flat keywords given (each a field of one settings object,
            :data:`FLAT`).

    Returns:
        The validated :class:`ControllerSettings`.

    Raises:
        InvalidInputError: An unknown keyword (named, with the closest valid
            ones); a flat keyword given together with the object that holds it
            (both named); any value out of range (named).
    """
    valid = (*CHOSEN, *GROUPS, *FLAT)
    for name in flat:
        if name not in FLAT:
            close = difflib.get_close_matches(name, valid, n=3, cutoff=0.5)
            hint = f" (did you mean {' or '.join(map(repr, close))}?)" if close else ""
            raise InvalidInputError(
                name,
                f"SlidingController has no setting {name!r}{hint}; see "
                "help(qpslide.SlidingController) for the settings it takes",
            )
    built = {}
    for keyword, kind in GROUPS.items():
        given = groups.get(keyword)
        mine = {name: v for name, v in flat.items() if FLAT[name] == keyword}
        if given is not None and mine:
            name = next(iter(mine))
            raise InvalidInputError(
                name,
                f"{name}= was given together with {keyword}=, which holds it: give "
                f"{keyword}={kind.__name__}({name}=...) alone",
            )
        if given is None:
            given = kind(**mine)
        built[keyword] = given
    return ControllerSettings(**chosen, **built)
