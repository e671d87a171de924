"""One trial: a simulated operator, one condition, the task, until done or time-out.

The loop, every tick of ``dt`` seconds:

1. the controller builds the tick's rows (kinematics, proximity, limitations);
2. the operator looks at the end-effector and sets the command ``v_u``; what it
   perceives of the protected limitations
   (:class:`~qpslide.experiment.operator.Percept`) is the visible surfaces near
   the arm, from the scene's geometry and the arm's pose
   (:func:`~qpslide.experiment.perception.perceive`), never from the
   controller: the same in every condition and whatever the controller's
   detection distance or rows;
3. the condition turns ``v_u`` into the velocity ``v_m`` sent to the robot
   (:mod:`qpslide.experiment.conditions`); ``qdot = J^-1 v_m``. An arm with
   more joints (``jaco6``, ``panda``: the controller works in joint space) has
   its rows over ``qdot``: the condition returns ``qdot`` itself
   (:func:`~qpslide.experiment.conditions.joint_command`), ``v_m = J qdot``,
   and the rows that "shaped" a tick are those ``J^+ v_u`` breaks;
4. the arm integrates ``qdot``. Joint angles are clamped at the mechanical limits
   (counted apart, ``joint_limit_clamps``: a baseline may drive a joint there;
   a clamp is not a penetration and is not counted as a violation); a
   configuration where ``J`` is singular faults the robot and ends the
   trial as not completed;
5. metrics: clearance and penetration of protected limitations (a
   *violation* is an episode of penetration deeper than
   :data:`PENETRATION_TOL`, so none is counted without one), collisions
   with the unprotected cylinders (entries into them), path length, speed ratio.

A trial not completed (time-out, or a fault) has ``completion_time_s = None``
and ``time_s`` = :data:`TIME_OUT`, flagged by ``timed_out``: the summaries count
it at the time-out (it was at least that slow), never leave it out.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from qpslide.controller import SingularJacobianError, SlidingController
from qpslide.errors import SolverFailedError
from qpslide.experiment.conditions import (
    CONDITIONS,
    DAMPER_ROWS,
    command,
    joint_command,
)
from qpslide.experiment.moving import CLOUD_NAME, LiveScenes
from qpslide.experiment.operator import CylinderView, Operator, OperatorModel, Percept
from qpslide.experiment.perception import perceive
from qpslide.experiment.task import WAYPOINT_RADIUS, Task
from qpslide.limitations.joint_limits import JointLimits
from qpslide.proximity import proximities
from qpslide.robot import Robot

#: Tick of the simulated control loop [s].
DT = 0.02
#: A trial not completed by then is a time-out [s].
TIME_OUT = 150.0
#: Penetrations shallower than this count as numerical contact, not violation [m].
PENETRATION_TOL = 1e-3
#: How the joint-space controllers choose among the joint velocities giving
#: ``v_m``: no pull toward a posture, so the arm keeps the start's (the Panda's
#: home elbow stands where the placed post is).
SECONDARY = "least speed"


@dataclass
class TrialResult:
    """The metrics of one trial (the JSON's ``trials`` entries).

    ``participant`` and ``participant_params`` (every drawn parameter of both
    attention levels, :meth:`~qpslide.experiment.participants.Participant.parameters`)
    say who did it; ``escape`` is its escape habit, ``session`` its place in the
    participant's order (from 0), ``repeat`` the trial's number for this
    participant, condition and attention, ``replication`` its independent
    participant set (from 0). ``time_s`` is the completion time, or
    the time-out when not completed (``timed_out``). ``error_score_unstressed``
    is the same trial's error score had ``omit_while_stuck`` been 0.
    ``protected_violations`` counts episodes of penetration deeper than
    :data:`PENETRATION_TOL` (``max_penetration_m`` is then above it);
    ``joint_limit_clamps`` the ticks in which a joint was clamped at its
    mechanical limit.
    ``solver_failures`` counts the ticks of a joint-space arm where the joint
    solver gave no certified answer: the arm was held still (zero joint
    velocity) for that tick.

    ``--task moving`` only (:mod:`qpslide.experiment.moving`; ``None`` and 0
    otherwise): ``box_started_s`` when the box started to move in (``None``:
    the hand never crossed its way point), ``box_in_path`` whether the hand,
    going straight from where it was to its next way point, would have run
    into the box at some tick after it started (its true geometry, the
    straight line swept by the arm's last capsule's radius),
    ``box_min_clearance_m``
    the arm's least clearance to the box (``inf`` if never within the
    detection distance; the box also counts in the protected clearance and
    violations), ``camera_frames`` the frames the controller was given.
    """

    condition: str
    operator: str
    seed: int
    participant: int
    participant_params: dict
    escape: str
    session: int
    repeat: int
    completed: bool
    completion_time_s: float | None
    time_s: float
    timed_out: bool
    collisions: int
    protected_violations: int
    max_penetration_m: float
    min_clearance_m: float
    path_length_m: float
    max_speed_ratio: float
    error_score: int
    error_score_unstressed: int
    omissions: int
    wrong_names: int
    escapes: int
    time_escaping_s: float
    time_in_violation_s: float
    waypoints_crossed: int
    faulted: bool
    active_share: dict[str, float]
    solver_failures: int = 0
    joint_limit_clamps: int = 0
    replication: int = 0
    box_started_s: float | None = None
    box_in_path: bool | None = None
    box_min_clearance_m: float | None = None
    camera_frames: int = 0

    def as_json(self) -> dict:
        """The dict written to ``--json``."""
        return asdict(self)


def make_controllers(robot: Robot, task: Task) -> dict[str, SlidingController]:
    """One controller per activation mode, shared by the trials.

    Arms other than a 3-joint one are driven in joint space, their joint
    velocities chosen by :data:`SECONDARY`; the task's ``dropped_self_pairs``
    are left out and its ``joint_ranges`` added as joint limits (same
    activation as the controller's own).
    """
    common: dict = {"ignore": task.ignore}
    if robot.nv != 3:
        common["secondary"] = SECONDARY
    if task.dropped_self_pairs:
        drop = set(task.dropped_self_pairs)
        common["self_pairs"] = tuple(
            p
            for p in robot.self_collision_pairs
            if p not in drop and p[::-1] not in drop
        )
    if task.joint_ranges:
        limits = next(
            lim
            for lim in SlidingController(robot, task.protected).limitations
            if isinstance(lim, JointLimits)
        )
        ranges = _Ranges(robot.lower.copy(), robot.upper.copy(), robot.nv)
        for k, lo, hi in task.joint_ranges:
            ranges.lower[k], ranges.upper[k] = lo, hi
        common["extra"] = [
            JointLimits(ranges, limits.activation, [k for k, _, _ in task.joint_ranges])  # type: ignore[arg-type]
        ]
    return {
        "paper": SlidingController(robot, task.protected, activation="paper", **common),
        "damper": SlidingController(
            robot, task.protected, activation="damper", **common
        ),
    }


def run_trial(
    robot: Robot,
    task: Task,
    controllers: dict[str, SlidingController],
    condition: str,
    model: OperatorModel,
    seed: int,
    *,
    participant: int = 0,
    participant_params: dict | None = None,
    session: int = 0,
    repeat: int = 0,
    replication: int = 0,
    dt: float = DT,
    time_out: float = TIME_OUT,
    record: bool = False,
) -> tuple[TrialResult, np.ndarray | None]:
    """Run one trial; returns its metrics and (if ``record``) the EE path (T, 3).

    Args:
        robot: The arm (``jaco3``, ``jaco6`` or ``panda``: ``task.robot``).
        task: The scene and way points.
        controllers: From :func:`make_controllers`.
        condition: One of :data:`~qpslide.experiment.conditions.CONDITIONS`.
        model: The operator's parameters (the participant's, this session).
        seed: Seeds the operator's generator (noise, lapses, detours, colours).
        participant: The participant's number (recorded).
        participant_params: Its drawn parameters (recorded).
        session: Its place in the participant's order (recorded).
        repeat: The trial's number for this participant and condition (recorded).
        replication: Its participant set (recorded).
        dt: Tick [s].
        time_out: Trial length limit [s].
        record: Return the end-effector path.
    """
    if condition not in CONDITIONS:
        raise ValueError(f"unknown condition {condition!r}")
    damped = condition in DAMPER_ROWS
    controller = controllers["damper" if damped else "paper"]
    gain = controller.activation.gain
    operator = Operator(model, np.random.default_rng(seed))
    views = [
        CylinderView(np.asarray(c.center), c.radius) for c in task.unprotected.obstacles
    ]
    q = robot.configuration(task.start_angles)
    m = _Metrics(controller.contact.skips)
    live = (
        None if task.moving is None else LiveScenes(task.protected, task.moving, robot)
    )
    wp, path = 0, []
    steps = round(time_out / dt)
    for k in range(steps):
        t = k * dt
        # the box moves, the camera's frame (if one is due) becomes the scene
        frame = None if live is None else live.advance(t, wp, q)
        try:
            tick = controller.tick_input(q, dt, scene=frame)
        except SingularJacobianError:
            m.faulted = True
            break
        state = tick.state
        ee = state.ee_position
        if record:
            path.append(ee.copy())
        while (
            wp < len(task.waypoints)
            and np.linalg.norm(ee - task.waypoints[wp]) < WAYPOINT_RADIUS
        ):
            wp += 1
        if wp == len(task.waypoints):
            m.completion = t
            break
        _, problem = controller.build(tick)
        # every protected obstacle is visible, the moving box where it is now
        seen = task.protected if live is None else live.visible()

        def percept(state=state, seen=seen) -> Percept:  # type: ignore[no-untyped-def]
            return perceive(state.capsules_world, state.ee_position, seen, task.ignore)

        if live is not None:
            m.observe_box(live, state, task.waypoints[wp], wp)

        if tick.joint_space:
            J = tick.jacobian
            J_plus = np.linalg.pinv(J)
            v_u = operator.act(t, ee, task.waypoints[wp], views, percept)
            try:
                qdot = joint_command(condition, problem, J, v_u, gain, J_plus)
            except SolverFailedError:  # no certified answer: hold still
                qdot = np.zeros(robot.nv)
                m.solver_failures += 1
            m.observe(tick, state, task, v_u, J @ qdot, problem, dt, J_plus @ v_u)
            q, clamped = _integrate_clamped(robot, q, qdot, dt)
            m.clamps += clamped
            continue
        v_u = operator.act(t, ee, task.waypoints[wp], views, percept)
        v_m = command(condition, problem, v_u, gain)
        m.observe(tick, state, task, v_u, v_m, problem, dt)
        q, clamped = _integrate_clamped(robot, q, tick.jacobian_inverse @ v_m, dt)
        m.clamps += clamped
    who = {
        "participant": participant,
        "participant_params": participant_params or {},
        "session": session,
        "repeat": repeat,
        "replication": replication,
    }
    result = m.result(condition, model, seed, operator, wp, time_out, who)
    return result, (np.array(path) if record else None)


@dataclass(frozen=True)
class _Ranges:
    """What :class:`~qpslide.limitations.joint_limits.JointLimits` reads of a robot."""

    lower: np.ndarray
    upper: np.ndarray
    nv: int


def _integrate_clamped(robot: Robot, q, qdot, dt):  # type: ignore[no-untyped-def]
    angles = robot.angles(robot.integrate(q, qdot, dt))
    clipped = np.clip(angles, robot.lower, robot.upper)
    return robot.configuration(clipped), int(np.any(clipped != angles))


class _Metrics:
    """Accumulates a trial's metrics tick by tick."""

    def __init__(self, skips) -> None:  # type: ignore[no-untyped-def]
        self.skips = skips  # the controller's ignored (link, other) pairs
        self.completion: float | None = None
        self.faulted = False
        self.collisions = 0
        self.inside: set[str] = set()
        self.violations = 0
        self.violating = False
        self.clamps = 0
        self.max_penetration = 0.0
        self.min_clearance = math.inf
        self.time_in_violation = 0.0
        self.path = 0.0
        self.last_ee: np.ndarray | None = None
        self.max_ratio = 0.0
        self.ticks = 0
        self.active: dict[str, int] = {}
        self.solver_failures = 0
        # --task moving: the true box's distances this tick, and its own metrics
        self.box_distances: list[float] = []
        self.box: dict | None = None

    def observe_box(self, live, state, target, wp) -> None:  # type: ignore[no-untyped-def]
        """The moving box this tick, measured on its true geometry (not the cloud)."""
        box = self.box
        if box is None:
            box = self.box = {
                "box_started_s": None,
                "box_in_path": False,
                "box_min_clearance_m": math.inf,
                "camera_frames": 0,
            }
        self.box_distances = live.clearances(state)
        box["box_min_clearance_m"] = min(
            box["box_min_clearance_m"], *self.box_distances, math.inf
        )
        box["box_started_s"] = live.started
        box["camera_frames"] = live.frames
        if not box["box_in_path"] and wp == live.moving.trigger + 1:
            hand = float(state.capsule_radii[-1])
            box["box_in_path"] = live.in_path(state.ee_position, target, hand)

    def observe(self, tick, state, task, v_u, v_m, problem, dt, probe=None) -> None:  # type: ignore[no-untyped-def]
        """One tick; ``probe`` is what the rows test (default ``v_u``)."""
        self.ticks += 1
        protected = [
            p.distance
            for p in tick.proximities
            if not self.skips(p.link, p.other, p.kind) and p.other != CLOUD_NAME
        ]  # the camera's cloud is the controller's estimate: the true box counts
        protected += self.box_distances
        d_min = min(protected, default=math.inf)
        self.min_clearance = min(self.min_clearance, d_min)
        violating = d_min < -PENETRATION_TOL
        if violating:
            self.time_in_violation += dt
            self.max_penetration = max(self.max_penetration, -d_min)
            if not self.violating:
                self.violations += 1
        self.violating = violating
        hits = {
            p.other
            for p in proximities(state.capsules_world, task.unprotected, 0.01)
            if p.distance < 0
        }
        self.collisions += len(hits - self.inside)
        self.inside = hits
        ee = state.ee_position
        if self.last_ee is not None:
            self.path += float(np.linalg.norm(ee - self.last_ee))
        self.last_ee = ee.copy()
        speed = float(np.linalg.norm(v_u))
        if speed > 1e-9:
            self.max_ratio = max(self.max_ratio, float(np.linalg.norm(v_m)) / speed)
        shaped = problem.slack(v_u if probe is None else probe) < -1e-12
        for label in {_kind(problem.labels[i]) for i in np.flatnonzero(shaped)}:
            self.active[label] = self.active.get(label, 0) + 1

    def result(self, condition, model, seed, operator, wp, time_out, who):  # type: ignore[no-untyped-def]
        completed = self.completion is not None and not self.faulted
        errors = unstressed = 3 * self.collisions
        if model.colour_period > 0:
            errors += 2 * operator.omissions + operator.wrong_names
            unstressed += (
                2 * operator.omissions_unstressed + operator.wrong_names_unstressed
            )
        return TrialResult(
            condition=condition,
            operator=model.name,
            seed=seed,
            escape=model.escape,
            completed=completed,
            completion_time_s=self.completion if completed else None,
            time_s=float(self.completion) if completed else float(time_out),
            timed_out=not completed,
            collisions=self.collisions,
            protected_violations=self.violations,
            joint_limit_clamps=self.clamps,
            max_penetration_m=self.max_penetration,
            min_clearance_m=self.min_clearance,
            path_length_m=self.path,
            max_speed_ratio=self.max_ratio,
            error_score=errors,
            error_score_unstressed=unstressed,
            omissions=operator.omissions,
            wrong_names=operator.wrong_names,
            escapes=operator.escapes,
            time_escaping_s=operator.escape_time,
            time_in_violation_s=self.time_in_violation,
            waypoints_crossed=wp,
            faulted=self.faulted,
            active_share={
                k: v / max(self.ticks, 1) for k, v in sorted(self.active.items())
            },
            solver_failures=self.solver_failures,
            **(self.box or {}),
            **who,
        )


def _kind(label: str) -> str:
    """The kind of limitation a row label names (obstacle name, joint limit ...)."""
    if label.startswith(("obstacle ", "zone ")):
        return label.split(" @ ")[0]
    return label
