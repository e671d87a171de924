"""The ``qpslide`` command: ``qpslide demo`` and ``qpslide solvers``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from qpslide.halfspaces import HalfSpaces
from qpslide.methods.qp import installed_solvers
from qpslide.methods.sequential import sequential_rule
from qpslide.sliding import solve

#: The paper's Fig. 3/4 set-up: two planes meeting along z, v_u toward both.
FIG_NORMALS = np.array([[1.0, 0.0, 0.0], [-1.0, 1.0, 0.0]])
FIG_V_USER = np.array([-1.0, -2.0, 0.5])


def _fmt(v: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:+.4f}" for x in v) + ")"


def demo(out: object = sys.stdout) -> int:
    """Print the paper's Fig. 3 and Fig. 4 cases solved by every method."""
    problem = HalfSpaces(FIG_NORMALS, labels=["plane 1", "plane 2"])
    w = out.write  # type: ignore[attr-defined]
    w("qpslide demo: two limitation planes through the origin, normals\n")
    w(f"  a1 = {_fmt(FIG_NORMALS[0])}, a2 = {_fmt(FIG_NORMALS[1])}\n")
    w(f"  user's velocity v_u = {_fmt(FIG_V_USER)}, going toward both\n\n")
    seq = sequential_rule(problem.unit_normals, problem.unit_offsets, FIG_V_USER)
    w("Fig. 3, limitations processed one after the other:\n")
    w(f"  v = {_fmt(seq)}; slack on plane 1 = {problem.slack(seq)[0]:+.4f}"
      " (negative: it trespasses plane 1)\n\n")
    w("Fig. 4, all limitations at once (slides along the intersection line):\n")
    for method, solver in [("enumeration", None), ("paper", None)] + [
        ("qp", s) for s in installed_solvers()
    ]:
        r = solve(problem, FIG_V_USER, method=method, solver=solver)
        name = method if solver is None else f"qp/{solver}"
        w(f"  {name:<14} v = {_fmt(r.velocity)}  active: {', '.join(r.active_labels)}\n")
    a2 = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    v_u = np.array([-1.0, 0.5, 1.0])
    exact = solve(HalfSpaces(a2), v_u).velocity
    paper = solve(HalfSpaces(a2), v_u, method="paper").velocity
    w("\nWhere the paper's literal rule is not the projection (NOTES.md):\n")
    w(f"  a1 = (1,0,0), a2 = (1,1,0)/sqrt2, v_u = {_fmt(v_u)}\n")
    w(f"  exact {_fmt(exact)} |v| = {np.linalg.norm(exact):.4f}; paper's sum "
      f"{_fmt(paper)} |v| = {np.linalg.norm(paper):.4f} > |v_u| = "
      f"{np.linalg.norm(v_u):.4f}\n")
    return 0


def solvers(out: object = sys.stdout) -> int:
    """Print the QP backends usable on this machine."""
    out.write("installed QP solvers: " + ", ".join(installed_solvers()) + "\n")  # type: ignore[attr-defined]
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qpslide`` command."""
    parser = argparse.ArgumentParser(prog="qpslide", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("demo", help="the paper's Fig. 3 and Fig. 4 cases, solved")
    sub.add_parser("solvers", help="list the installed QP backends")
    args = parser.parse_args(argv)
    return {"demo": demo, "solvers": solvers}[args.command]()


if __name__ == "__main__":
    sys.exit(main())
