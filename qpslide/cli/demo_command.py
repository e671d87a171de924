"""``qpslide demo``: the paper's Fig. 3 and Fig. 4 cases, solved by every method."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TextIO

from qpslide.cli.parsing import _Formatter

#: The paper's Fig. 3/4 set-up: two planes meeting along z, v_u toward both.
FIG_NORMALS = ((1.0, 0.0, 0.0), (-1.0, 1.0, 0.0))
FIG_V_USER = (-1.0, -2.0, 0.5)


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:+.4f}" for x in v) + ")"


def demo(out: TextIO | None = None) -> int:
    """Print the paper's Fig. 3 and Fig. 4 cases solved by every method.

    Args:
        out: Where to print (default: ``sys.stdout``).

    Returns:
        The exit status, 0.
    """
    import numpy as np

    from qpslide.halfspaces import HalfSpaces
    from qpslide.methods.qp import installed_solvers
    from qpslide.methods.sequential import sequential_rule
    from qpslide.sliding import solve

    problem = HalfSpaces(FIG_NORMALS, labels=["plane 1", "plane 2"])
    v_user = np.array(FIG_V_USER)
    w = (sys.stdout if out is None else out).write
    w("qpslide demo: two limitation planes through the origin, normals\n")
    w(f"  a1 = {_fmt(FIG_NORMALS[0])}, a2 = {_fmt(FIG_NORMALS[1])}\n")
    w(f"  user's velocity v_u = {_fmt(FIG_V_USER)}, going toward both\n\n")
    seq = sequential_rule(problem.unit_normals, problem.unit_offsets, v_user)
    w("Fig. 3, limitations processed one after the other:\n")
    w(
        f"  v = {_fmt(seq)}; slack on plane 1 = {problem.slack(seq)[0]:+.4f}"
        " (negative: it trespasses plane 1)\n\n"
    )
    w("Fig. 4, all limitations at once (slides along the intersection line):\n")
    for method, solver in [("enumeration", None), ("paper", None)] + [
        ("qp", s) for s in installed_solvers()
    ]:
        r = solve(problem, v_user, method=method, solver=solver)
        name = method if solver is None else f"qp/{solver}"
        w(
            f"  {name:<14} v = {_fmt(r.velocity)}  "
            f"active: {', '.join(r.active_labels)}\n"
        )
    a2 = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    v_u = np.array([-1.0, 0.5, 1.0])
    exact = solve(HalfSpaces(a2), v_u).velocity
    paper = solve(HalfSpaces(a2), v_u, method="paper").velocity
    w(
        "\nWhere the paper's literal rule (method='paper': the sum of the "
        "surviving\nprojections) is not the projection: both rows active, the "
        "plane and the line\nprojections both survive, and their sum is faster "
        "than the user asked:\n"
    )
    w(f"  a1 = (1,0,0), a2 = (1,1,0)/sqrt2, v_u = {_fmt(v_u)}\n")
    w(
        f"  exact {_fmt(exact)} |v| = {np.linalg.norm(exact):.4f}; paper's sum "
        f"{_fmt(paper)} |v| = {np.linalg.norm(paper):.4f} > |v_u| = "
        f"{np.linalg.norm(v_u):.4f}\n"
    )
    return 0


def _add_demo(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "demo",
        help="the paper's Fig. 3 and Fig. 4 cases, solved by every method",
        description=(
            "Solve the paper's Fig. 3 and Fig. 4 cases (two limitation planes, the\n"
            "user's velocity toward both) by the sequential rule, the exact\n"
            "enumeration, the paper's literal rule and every installed QP backend,\n"
            "and show a case where the paper's literal rule is faster than asked."
        ),
        formatter_class=_Formatter,
    )
    parser.set_defaults(run=lambda args: demo())
