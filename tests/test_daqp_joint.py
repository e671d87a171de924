"""The joint-space solve's fast route: daqp's face, solved exactly, certified.

``solve_joint(method="face")`` (the default, and the controller's) must give
the exact active set's answer (``method="active_set"``, the reference) on

* random problems of the harness (``test_joint_sliding.random_problem``);
* the problems of closed loops of the UR5 and the Panda pushing into a wall,
  with the controller's own workspace warm-started tick to tick;
* infeasible problems (``on_infeasible="least_violation"``);

and answer most of them itself (not by its fallback), and no tick of a
controller may import a package.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from test_joint_sliding import SHAPES, random_problem, velocity_scale, worst_violation

import qpslide
from qpslide.joint_problem import JointProblem
from qpslide.joint_sliding import FEAS_RTOL, solve_joint
from qpslide.methods import joint_certificate, joint_face
from qpslide.methods.daqp_joint import JointWorkspace
from qpslide.robots import jaco6, panda, ur5


def _same(face, exact, J, w, s, v_u):
    """The two answers agree: v_m to 1e-9 (task metric), qdot to 1e-7 s."""
    root = np.sqrt(w)
    v_tol = 1e-9 * max(
        np.linalg.norm(root * v_u), np.linalg.norm(root[:, None] * J, 2) * s, 1e-300
    )
    dv = np.linalg.norm(root * (face.velocity - exact.velocity))
    assert dv <= v_tol, dv / v_tol
    assert np.linalg.norm(face.qdot - exact.qdot) <= 1e-7 * max(s, 1e-300)
    # (the least violation is unique: both phases 1 find it, to rounding)
    np.testing.assert_allclose(face.relaxation, exact.relaxation, atol=1e-12 * s)


# -- (a) random problems -----------------------------------------------------------


@pytest.mark.parametrize("k, nv", SHAPES)
def test_the_face_route_gives_the_exact_answer_on_random_problems(k, nv):
    rng = np.random.default_rng(77 + 10 * k + nv)
    workspace, own = JointWorkspace(), 0
    for _ in range(60):
        J, G, h, v_u, w, q_p = random_problem(rng, k, nv)
        problem = qpslide.JointProblem(
            J, qpslide.HalfSpaces(G, h, n=nv), v_u, weights=w, qdot_target=q_p
        )
        s = velocity_scale(J, G, h, v_u, w, q_p)
        exact = qpslide.solve_joint(problem, method="active_set")
        # one workspace across problems of every size: its warm start is a
        # hint from another problem, which must never change the answer
        face = qpslide.solve_joint(problem, workspace=workspace)
        assert face.method == "face" and face.certificate.accepted
        _same(face, exact, J, w, s, v_u)
        cold = qpslide.solve_joint(problem)
        _same(cold, face, J, w, s, v_u)  # (different faces: level 2 to 1e-7 s)
        own += not face.fallback
    assert own >= 55, own  # measured: 59-60 of 60 (poisoned rows fall back)


def test_a_face_that_still_holds_answers_without_daqp(monkeypatch):
    # the last certified face is solved first: where it still certifies (the
    # same rows, the command a little longer), daqp is not asked, and the
    # answer is still the exact one
    rng = np.random.default_rng(19)
    workspace, kept, asked = JointWorkspace(), 0, []
    propose = JointWorkspace.propose

    def counted(self, *args, **options):
        asked.append(1)
        return propose(self, *args, **options)

    for _ in range(30):
        J, G, h, v_u, w, q_p = random_problem(rng, 3, 7)
        rows = qpslide.HalfSpaces(G, h, n=7)
        first = JointProblem(J, rows, v_u, weights=w, qdot_target=q_p)
        qpslide.solve_joint(first, workspace=workspace)
        again = JointProblem(J, rows, 1.01 * v_u, weights=w, qdot_target=q_p)
        exact = qpslide.solve_joint(again, method="active_set")
        asked.clear()
        with monkeypatch.context() as patch:
            patch.setattr(JointWorkspace, "propose", counted)
            face = qpslide.solve_joint(again, workspace=workspace)
        s = velocity_scale(J, G, h, 1.01 * v_u, w, q_p)
        _same(face, exact, J, w, s, 1.01 * v_u)
        assert face.method == "face" and face.certificate.accepted
        kept += not asked and bool(face.active)
    assert kept >= 10, kept  # measured: 27 of 30 (the others: faces change)


# -- (b) closed loops: a wall push, the controller's workspace ---------------------

SCENES = {
    "ur5": (
        ur5,
        [
            qpslide.Box(center=(0.95, 0, 0.5), size=(0.6, 2, 2), name="wall"),
            qpslide.Box(center=(0.5, 0, 0.15), size=(0.6, 2, 0.4), name="table"),
        ],
    ),
    "panda": (
        panda,
        [
            qpslide.Box(center=(0.8, 0, 0.5), size=(0.6, 2, 2), name="wall"),
            qpslide.Box(center=(0.5, 0, 0.2), size=(0.6, 2, 0.4), name="table"),
        ],
    ),
}
#: benchmarks/peers.py's phases for these arms, half as long.
PHASES = (((1.0, 0.0, -1.0), 75), ((0.0, 1.0, 0.0), 100), ((-1.0, 0.0, -0.3), 75))


def _recorded_loop(name, task, **options):
    """The wall push: every tick's (JointProblem, answer, warm start)."""
    factory, obstacles = SCENES[name]
    robot = factory()
    # exact ticks (task_tolerance=0): the tolerant answers on slivers are
    # tests/test_task_tolerance.py's
    ctrl = qpslide.SlidingController(
        robot, qpslide.Scene(obstacles), task=task, task_tolerance=0.0, **options
    )
    ticks, solve = [], ctrl._solve_joint

    def recorded(tick, problem, v_u):
        result = solve(tick, problem, v_u)
        target = None
        if ctrl.secondary == "posture" and ctrl.posture_gain > 0.0:
            target = ctrl._posture(tick.angle_values, tick.dt)
        joint = qpslide.JointProblem(
            tick.jacobian, problem, v_u, weights=ctrl.task.weights, qdot_target=target
        )
        ticks.append((joint, result, ctrl._workspace.warm))
        return result

    ctrl._solve_joint = recorded
    q = robot.home
    for direction, count in PHASES:
        d = np.array(direction) / np.linalg.norm(direction)
        v = 0.1 * d if task == "position" else np.concatenate([0.1 * d, np.zeros(3)])
        for _ in range(count):
            q = robot.integrate(q, ctrl.step(q, v, 0.01).qdot, 0.01)
    return ticks


@pytest.mark.parametrize("name", list(SCENES))
@pytest.mark.parametrize(
    "task, options",
    [
        (  # the peers benchmark's controller
            "position",
            dict(
                secondary="least speed",
                singular_value=None,
                activation="damper",
                detection_distance=0.05,
                safety_distance=0.01,
                damper_gain=0.1,
                joint_margin=0.1,
                joint_damper_gain=0.5,
            ),
        ),
        ("pose", dict(secondary="posture", posture_gain=1.0)),  # defaults otherwise
    ],
)
def test_the_controller_ticks_of_a_wall_push_are_exact(name, task, options):
    ticks = _recorded_loop(name, task, **options)
    contacts = warm = own = 0
    for joint, result, started_warm in ticks:
        exact = qpslide.solve_joint(
            joint, method="active_set", on_infeasible="least_violation"
        )
        s = result.scale
        _same(result, exact, joint.jacobian, joint.weights, s, joint.v_user)
        contacts += bool(result.active)
        warm += started_warm
        own += result.method == "face" and not result.fallback
    assert contacts >= len(ticks) // 5  # the wall and the table were met
    assert warm >= contacts // 2  # the warm start was exercised
    assert own >= len(ticks) - 2, (own, len(ticks))  # measured: every tick


# -- (c) infeasible rows -----------------------------------------------------------


def _infeasible(rng, k, nv):
    """A random problem plus two rows that contradict each other."""
    J, G, h, v_u, w, q_p = random_problem(rng, k, nv, m_max=12)
    g = rng.standard_normal(nv)
    G = np.vstack([G, g, -g * rng.uniform(0.5, 2)]) if G.size else np.vstack([g, -g])
    demand = rng.uniform(0.1, 1.0, 2) * max(np.linalg.norm(v_u), 0.1)
    h = np.concatenate([h, demand])
    return J, G, h, v_u, w, q_p


@pytest.mark.parametrize("k, nv", [(3, 6), (3, 7), (6, 7)])
def test_infeasible_rows_get_the_exact_least_violation(k, nv):
    rng = np.random.default_rng(5 + k + nv)
    workspace, own = JointWorkspace(), 0
    for _ in range(15):
        J, G, h, v_u, w, q_p = _infeasible(rng, k, nv)
        problem = qpslide.JointProblem(
            J, qpslide.HalfSpaces(G, h, n=nv), v_u, weights=w, qdot_target=q_p
        )
        exact = qpslide.solve_joint(
            problem, method="active_set", on_infeasible="least_violation"
        )
        assert exact.relaxation.any()
        face = qpslide.solve_joint(
            problem, workspace=workspace, on_infeasible="least_violation"
        )
        s = max(exact.scale, 1e-300)
        _same(face, exact, J, w, s, v_u)
        own += not face.fallback  # phase 1 by daqp's face, then the search
        with pytest.raises(qpslide.InfeasibleLimitationsError):
            qpslide.solve_joint(problem, workspace=workspace)
    assert own >= 12, own


# -- the pieces --------------------------------------------------------------------


def _scaled(problem):
    U1, sigma, V = problem.decomposition()
    rows = problem.rows
    cu = U1.T @ (np.sqrt(problem.weights) * problem.v_user)
    unit = max(np.linalg.norm(cu / sigma), rows.demand())
    A, b = rows.unit_normals @ V, rows.unit_offsets / unit
    return A, b, sigma, cu / unit, V.T @ problem.qdot_target / unit, V, unit


def test_the_certificate_refuses_the_answer_of_a_wrong_face():
    rng = np.random.default_rng(3)
    refused = 0
    for _ in range(40):
        J, G, h, v_u, w, q_p = random_problem(rng, 3, 7, m_max=12)
        problem = qpslide.JointProblem(
            J, qpslide.HalfSpaces(G, h, n=7), v_u, weights=w, qdot_target=q_p
        )
        exact = qpslide.solve_joint(problem, method="active_set")
        loose = [i for i in range(problem.m) if i not in exact.active]
        if not loose or len(exact.active) >= 7:
            continue
        A, b, sigma, c, xi_p, V, unit = _scaled(problem)
        # the right face plus a row that is not tight at the answer
        face = np.array(sorted([*exact.active, loose[0]]), dtype=np.intp)
        found = joint_face.solve_face(A, b, sigma, c, xi_p, face, 1e-9)
        if found is None:
            continue
        q = V @ found.xi * unit
        if np.linalg.norm(q - exact.qdot) <= 1e-6 * exact.scale:
            continue  # (that row happens to be harmless)
        root = np.sqrt(w)
        cert = joint_certificate.from_multipliers(
            root[:, None] * J,
            root * v_u,
            q_p,
            V[:, 3:],
            problem.rows.unit_normals,
            problem.rows.unit_offsets,
            q,
            face,
            found.lam * unit,
            None if found.beta is None else found.beta * unit,
            top=float(sigma[0]),
            scale=exact.scale,
            feas_tol=FEAS_RTOL * exact.scale,
            kkt_rtol=1e-8,
        )
        assert not cert.accepted, (cert, np.linalg.norm(q - exact.qdot))
        refused += 1
    assert refused >= 10


def test_a_degenerate_cone_that_daqp_refuses_is_still_answered_by_the_face_route():
    # many rows through the origin, v_u pointing into them: daqp's dual method
    # reports "infeasible" (exit flag -1) on such cones; the search from 0 answers
    rng = np.random.default_rng(11)
    answered = 0
    for _ in range(30):
        J = rng.standard_normal((3, 6))
        G = rng.standard_normal((20, 6))
        problem = qpslide.JointProblem(J, qpslide.HalfSpaces(G, np.zeros(20)), J @ G[0])
        exact = qpslide.solve_joint(problem, method="active_set")
        face = qpslide.solve_joint(problem)
        s = exact.scale
        _same(face, exact, J, np.ones(3), s, problem.v_user)
        answered += not face.fallback
    assert answered >= 27


def test_a_tick_imports_nothing():
    # the first tick of every route (the face, the exact fallback, the QP
    # fallback) runs on what the controller's construction imported
    script = textwrap.dedent(
        """
        import sys
        import numpy as np
        import qpslide
        import qpslide.joint_sliding.call as js
        from qpslide.methods import active_set
        from qpslide.robots import ur5

        robot = ur5()
        wall = qpslide.Box(center=(0.95, 0, 0.5), size=(0.6, 2, 2))
        ctrl = qpslide.SlidingController(robot, qpslide.Scene([wall]))
        qp_ctrl = qpslide.SlidingController(
            robot, qpslide.Scene([wall]), method="qp", solver="osqp"
        )
        before = set(sys.modules)
        ctrl.step(robot.home, [0.1, 0, 0], 0.01)
        qp_ctrl.step(robot.home, [0.1, 0, 0], 0.01)

        def refused(*args, **kwargs):
            raise active_set.ActiveSetError("forced")

        js._face_route = lambda *args: (None, "forced")
        active_set.minimise = refused
        out = ctrl.step(robot.home, [0.1, 0, 0], 0.01)
        assert out.result.method == "qp", out.result
        print(sorted(set(sys.modules) - before))
        """
    )
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    )
    assert run.stdout.strip() == "[]", run.stdout + run.stderr


def test_random_ticks_that_raised_are_answered():
    # ticks on which the exact active set cycled and then the QP route failed
    # (SolverFailedError: 30 of 12,000 random valid ticks before the face
    # route; 29 of them, a fresh controller each, are kept here)
    path = Path(__file__).parent / "data" / "ticks_that_raised.json"
    data = json.loads(path.read_text())
    scene = qpslide.Scene(
        [
            qpslide.Box(center=(0.85, 0, 0.5), size=(0.6, 2, 2), name="wall"),
            qpslide.Box(center=(0.4, 0, 0.05), size=(0.8, 2, 0.3), name="table"),
        ]
    )
    robots = {"jaco6": jaco6(), "ur5": ur5()}
    for tick in data["ticks"]:
        robot = robots[tick["robot"]]
        ctrl = qpslide.SlidingController(robot, scene, task=tick["task"])
        q = robot.configuration(tick["angles"])
        # the solve alone, on the rows the controller builds for this tick
        ticked = ctrl.tick_input(q, 0.01)
        rows = ctrl.build(ticked)[1]
        command = ctrl.task.clamp(np.asarray(tick["v_user"], float), ctrl.max_speed)[0]
        problem = JointProblem(
            ticked.jacobian, rows, command, weights=ctrl.task.weights
        )
        result = solve_joint(
            problem, on_infeasible="least_violation", workspace=JointWorkspace()
        )
        assert result.method == "face" and result.certificate.accepted
        # the gate, recomputed: every row, relaxed as reported, met
        h = rows.offsets - result.relaxation
        assert worst_violation(rows.normals, h, result.qdot) <= FEAS_RTOL * (
            result.scale
        )
        # and the step: no exception; a least-violation answer that takes a
        # violated limitation deeper is refused for the safe answer
        out = ctrl.step(q, tick["v_user"], 0.01)
        assert out.status in ("ok", "slowed", "recovering", "held", "stopped")
        if out.status == "stopped":
            assert "deeper" in out.reason
