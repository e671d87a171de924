"""Stage 5 of a tick: the post-solve bounds, the status, the joint-limit gate.

The solved velocity becomes joint velocities, scaled into
:mod:`qpslide.tick_bounds`, and the :class:`~qpslide.controller.ControllerStep`
saying what decided them; last of all the exact gate of
:func:`qpslide.safe_answer.limit_scale` keeps every joint within its limits.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from qpslide import safe_answer
from qpslide.controller.step import ControllerStep
from qpslide.halfspaces import HalfSpaces
from qpslide.joint_result import JointResult
from qpslide.limitations import Rows, TickInput
from qpslide.limitations.contact import contact_label
from qpslide.proximity import Proximity, sphere_gap
from qpslide.result import SlidingResult

#: [m/s] A relative rate short of the activation's bound by more than this is
#: an overrun (rounding of the solve and of the post-solve scaling is far less).
OVERRUN_TOLERANCE = 1e-6


def _bases(labels: Sequence[str]) -> list[str]:
    """The labels without their capsule ends' rows, once each, in order."""
    return list(dict.fromkeys(label.partition(" (end ")[0] for label in labels))


class TickOutput:
    """Stage 5 of :class:`~qpslide.controller.SlidingController`'s tick.

    A part of the controller (it reads ``bounds``, ``task``, the contact
    limitation, the recovery and the joint limits).
    """

    def _clearance(self, records: Sequence[Proximity]) -> float:
        """Smallest distance of the records the contact limitation does not skip."""
        if self._contact.ignore:
            skipped = self._contact.skips
            records = [p for p in records if not skipped(p.link, p.other, p.kind)]
        return float(min([p.distance for p in records], default=math.inf))

    def _output(
        self,
        tick: TickInput,
        rows: Rows,
        problem: HalfSpaces,
        result: SlidingResult | JointResult,
        v_u: np.ndarray,
        clamped: bool = False,
    ) -> ControllerStep:
        """The step record: joint velocities and what decided them (stage 5).

        In joint space the answer is ``result.qdot``; in the 3-D case
        :math:`J^{-1} v_m`. Either way the tick is then scaled into the
        post-solve bounds (:mod:`qpslide.tick_bounds`).
        """
        velocity = result.velocity
        if tick.joint_space:
            rates, speed = result.qdot.tolist(), self.task.norm(velocity)
        else:
            vx, vy, vz = velocity.tolist()
            rates = [a * vx + b * vy + c * vz for a, b, c in tick.jacobian_inverse_rows]
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        rates, alpha, limited = self.bounds.scaled(
            rates,
            speed,
            tick.dt,
            clamped,
            tick.state,
            tick.proximities,
            self._recovery.last.moves,
            self._world(tick),
        )
        status, reason = "ok", ""
        if alpha != 1.0:
            velocity = velocity * alpha
            status = "slowed"
            reason = f"scaled by {alpha:.3g} after the solve: {', '.join(limited)}"
        done = self._recovery.last
        held = "; ".join(f"{label} cannot be left: {why}" for label, why in done.held)
        if done.recovering:  # it moves: said first, the held ones after it
            status = "recovering"
            reason = (
                f"leaving {', '.join(done.recovering)} (no point faster than "
                f"{self.max_recovery_speed:g} m/s)"
            )
            if held:
                reason = f"{reason}; {held}"
        elif done.giving_way:
            status = "giving way"
            reason = (
                f"giving way to {', '.join(_bases(done.giving_way))} (no point "
                f"faster than "
                f"{self.max_recovery_speed:g} m/s)"
            )
            if held:
                reason = f"{reason}; {held}"
        elif done.held:
            status = "held"
            reason = held
        return self._record(
            tick,
            rows,
            problem,
            result,
            v_u,
            np.array(rates),
            velocity,
            alpha,
            limited,
            status,
            reason,
        )

    def _record(
        self,
        tick: TickInput,
        rows: Rows,
        problem: HalfSpaces,
        result: SlidingResult | JointResult,
        v_u: np.ndarray,
        qdot: np.ndarray,
        velocity: np.ndarray,
        alpha: float,
        limited: tuple[str, ...],
        status: str,
        reason: str,
    ) -> ControllerStep:
        """The step record of ``tick``, the rest read off the tick and its rows.

        The solved tick and the safe answer
        (:class:`~qpslide.controller.safe_step.SafeStep`) build it alike.
        """
        return ControllerStep(
            qdot=qdot,
            velocity=velocity,
            v_user=v_u,
            active=result.active_labels,
            min_clearance=self._clearance(tick.proximities),
            result=result,
            problem=problem,
            proximities=tick.proximities,
            unavoidable=rows.unavoidable,
            det_jacobian=tick.det_jacobian,
            slowed=rows.slowed,
            scale=alpha,
            limited=limited,
            jacobian=tick.jacobian,
            joint_space=tick.joint_space,
            status=status,
            reason=reason,
        )

    def _overrun(
        self, tick: TickInput, rows: Rows, out: ControllerStep
    ) -> ControllerStep:
        r"""``out``, its status ``"overrun"`` if a moving object comes too fast.

        For each record of a moving object (:attr:`~qpslide.proximity.
        Proximity.motion`) the executed velocity gives the relative rate
        :math:`\dot d = n^T v_P - n^T v_{P'}` (:math:`n^T v_P` the record's
        row times the executed velocity). While :math:`\dot d \ge b_D(d) =
        \max(-\xi (d - d_s)/(d_i - d_s), -(d - d_s)/\Delta t)`, the damper's
        bound (whatever the activation: with ``"paper"`` the rows ask more, no
        approach at all), the clearance tends to :math:`d_s` and never crosses
        it. Where the arm cannot give way that fast (its joint speed limits,
        ``max_recovery_speed``, other rows), the step says so before the
        safety distance is crossed, with the time to it at the current rate,
        :math:`(d - d_s) / (-\dot d)`. A violated record is an overrun while
        it gets deeper (:math:`\dot d < 0`).
        """
        speed, turning = self._world_speed
        if not (speed or turning):  # a still scene (the tick's lane: one test)
            return out
        jump = self._jump(tick)
        if jump:
            reason = f"{jump}; {out.reason}" if out.reason else jump
            return dataclasses.replace(out, status="overrun", reason=reason)
        moving = [p for p in tick.proximities if p.motion is not None]
        if not moving:
            return out
        metric, dt = self.activation, tick.dt
        d_i, d_s = metric.detection_distance, metric.safety_distance
        damper = self._contact.damper.offset
        normals, _ = rows.floats()
        row = dict(zip(rows.labels, normals, strict=True))
        u = (out.qdot if tick.joint_space else out.velocity).tolist()
        worst = None
        for p in moving:
            if p.distance >= d_i or self._contact.skips(p.link, p.other, p.kind):
                continue
            a = row.get(contact_label(p.kind, p.link, p.other))
            own = 0.0 if a is None else sum(x * y for x, y in zip(a, u, strict=True))
            rate = own - p.approach_speed
            if p.distance >= d_s:
                short = damper(p.distance, dt) - rate
            else:
                short = -rate  # deeper
            if short > OVERRUN_TOLERANCE and (worst is None or short > worst[0]):
                worst = (short, p, rate, own)
        if worst is None:
            return out
        _, p, rate, own = worst
        gap = p.distance - d_s
        when = (
            f"reaches the safety distance in {gap / -rate:.3g} s at this rate"
            if gap > 0.0 and rate < 0.0
            else "is inside the safety distance and getting nearer"
            if gap <= 0.0
            else "may reach the safety distance"
        )
        reason = (
            f"{p.other} comes at {p.link} at {p.approach_speed:.3g} m/s and the arm "
            f"gives way at {own:.3g} m/s: it {when}"
        )
        return dataclasses.replace(
            out,
            status="overrun",
            reason=f"{reason}; {out.reason}" if out.reason else reason,
        )

    def _jump(self, tick: TickInput) -> str:
        r"""Why an obstacle may cross the safety distance unseen, or ``""``.

        Proximity records what is within :math:`d_i`; an obstacle that moves
        more than :math:`d_i - d_s` in a tick (:math:`(|v| + |\omega| \rho)
        \Delta t`) can come from beyond it to within :math:`d_s` in one tick,
        before any row sees it. Such an obstacle is an overrun as soon as its
        bounding sphere is within that reach of a capsule
        (:func:`~qpslide.proximity.sphere_gap`).
        """
        scene, dt = self._proximity.scene, tick.dt
        band = self.activation.detection_distance - self.activation.safety_distance
        if not self._world_speed[0] * dt > band:
            return ""
        for obstacle in (*scene.obstacles, *scene.clouds):
            if obstacle.motion is None:
                continue
            step = obstacle.max_point_speed * dt
            if not step > band:
                continue
            gap = sphere_gap(
                tick.state.segments,
                self._radii,
                obstacle.bounding_center.tolist(),
                obstacle.bounding_radius,
            )
            if gap < self.activation.detection_distance + step:
                return (
                    f"{obstacle.name} moves up to {step:.3g} m a tick, more than "
                    f"the {band:.3g} m between the detection and safety distances, "
                    f"and is {max(gap, 0.0):.3g} m from the arm at most: it can "
                    "cross the safety distance before a row sees it"
                )
        return ""

    def _within_limits(self, tick: TickInput, out: ControllerStep) -> ControllerStep:
        """``out`` scaled so that no joint leaves its limits over the tick.

        The exact gate of :func:`qpslide.safe_answer.limit_scale`: the joint
        limit rows ask the same, this holds it whatever the solver's rounding.
        """
        rates = out.qdot.tolist()
        held = safe_answer.beyond_held(tick.angle_values, rates, tick.dt, self._limits)
        if held:  # a rounding outward of a joint already past its limit
            qdot = out.qdot.copy()
            qdot[held] = 0.0
            velocity = (
                tick.jacobian @ qdot
                if tick.joint_space
                else out.velocity - tick.jacobian[:, held] @ out.qdot[held]
            )
            out = dataclasses.replace(out, qdot=qdot, velocity=velocity)
            rates = qdot.tolist()
        alpha, k = safe_answer.limit_scale(
            tick.angle_values, rates, tick.dt, self._limits
        )
        if alpha == 1.0:
            return out
        label = f"joint {k + 1} limit"
        status = "slowed" if out.status == "ok" else out.status
        reason = f"scaled by {alpha:.3g} to keep {label}"
        return dataclasses.replace(
            out,
            qdot=out.qdot * alpha,
            velocity=out.velocity * alpha,
            scale=out.scale * alpha,
            limited=(*out.limited, label),
            status=status,
            reason=f"{out.reason}; {reason}" if out.reason else reason,
        )
