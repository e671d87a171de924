"""The gate keeps its contract when the answer would be far longer than s.

Near-antiparallel rows with positive offsets put the projection at 1e5-1e8 times
|v_u|. The contract's tolerance is 1e-9 s with s = max(|v_u|, max b_i^+/|a_i|),
but a slack is computed in floats with a rounding error of ~1e-16 |v_m|: such
answers (longer than MAX_ANSWER s) are refused on every route, and every answer
given is judged here in exact rational arithmetic. Found by a fuzzer comparing
the float path (slide on lists) and the general path (solve on a tuple of
np.float64).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import qpslide
from qpslide.sliding import FEAS_RTOL


def exact_violation(A, b, v) -> float:  # type: ignore[no-untyped-def]
    """max_i (b_i - a_i^T v) / |a_i|, the products and sums exact."""
    worst = -math.inf
    for a, bi in zip(A, b, strict=True):
        dot = sum(Fraction(x) * Fraction(y) for x, y in zip(a, v, strict=True))
        norm = math.sqrt(float(sum(Fraction(x) ** 2 for x in a)))
        worst = max(worst, float(Fraction(bi) - dot) / norm)
    return worst


def scale(A, b, v) -> float:  # type: ignore[no-untyped-def]
    A, b = np.asarray(A, float), np.asarray(b, float)
    demand = (b / np.linalg.norm(A, axis=1)).max(initial=0.0)
    return max(float(np.linalg.norm(v)), float(demand), 0.0)


def outcome(call):  # type: ignore[no-untyped-def]
    try:
        return call()
    except qpslide.QPSlideError as err:
        return type(err)


# 2-D: rows 1 and 2 nearly opposite (|a| ~ 4e5, a duplicate of row 0 scaled by
# 1e6, and its negative tilted by ~1e-12), row 2 with a positive offset. The
# float path returns |v| ~ 1.3e8 (|v_u| = 3 mm/s) violating row 2 by 6.5e-7 s;
# the general path refuses the same problem with SolverFailedError.
WEDGE_2D = (
    [-0.003098384074215775, -0.0007243337729352257],
    [
        [0.07764851958059504, -0.38944149565922964],
        [77648.51958059505, -389441.49565922964],
        [-77648.51958172227, 389441.4956596446],
    ],
    [0.0, 0.0, 137.7956672377147],
)
# 2-D: rows 1 and 3 nearly opposite, row 3 with b > 0: every path returns
# |v| ~ 6e5 violating a row by 1.37e-9 s (> FEAS_RTOL s).
SLAB_2D = (
    [-0.0013249491472722686, 0.0135833469690511],
    [
        [0.12422101808380594, 0.03625730583098158],
        [0.4746189209092696, 0.5150014596404768],
        [1.4286689083327913, -1.6872151765210612],
        [-0.4746189307042542, -0.5150014734297471],
    ],
    [0.0, 0.0, 0.0, 0.001335540774470151],
)


def routes(v, A, b):  # type: ignore[no-untyped-def]
    return {
        "slide (float path)": outcome(lambda: qpslide.slide(v, A, b)),
        "solve (general path)": outcome(
            lambda: (
                qpslide.solve(
                    qpslide.HalfSpaces(A, b), tuple(np.float64(x) for x in v)
                ).velocity
            )
        ),
    }


@pytest.mark.parametrize("case", [WEDGE_2D, SLAB_2D], ids=["wedge", "slab"])
def test_no_answer_violates_a_row_beyond_the_contract_exactly(case):
    v, A, b = case
    s = scale(A, b, v)
    for route, got in routes(v, A, b).items():
        if isinstance(got, type):
            continue  # a qpslide error is allowed
        assert exact_violation(A, b, got.tolist()) <= FEAS_RTOL * s, route


def test_the_float_and_general_paths_agree_on_the_wedge():
    v, A, b = WEDGE_2D
    got = routes(v, A, b)
    kinds = {k: (o if isinstance(o, type) else "answer") for k, o in got.items()}
    assert len(set(kinds.values())) == 1, kinds


# 3-D: rows 0 and 4 nearly opposite, row 4 with b > 0. As given, every path
# raises InfeasibleLimitationsError; with every row duplicated (m = 10, still
# the float path; or m > 64) slide() answers |v_m| ~ 1.1e7 s instead. Repeating
# a row must not change the set, hence not the outcome.
THIN_3D = (
    [5.067614365239939, -2.102247979478515, -12.597401047952472],
    [
        [0.6958976307479006, -0.04931228386056493, 2.9503091187053103],
        [-2.220974920844088, -0.8030299236859753, 0.04966338613705988],
        [0.09265119477708843, -0.9626398025781179, 0.25444128320447595],
        [-0.7662823628239744, 0.6166599518980682, -0.18039358123275617],
        [-0.6958976359711826, 0.04931228448981126, -2.9503091204692544],
    ],
    [
        -1.8009971537998863,
        0.7990041698362693,
        -27.48051492130128,
        -27.480514853564177,
        2.506174217435601,
    ],
)


@pytest.mark.parametrize("copies", [2, 13])
def test_duplicated_rows_do_not_change_the_outcome(copies):
    v, A, b = THIN_3D
    once = outcome(lambda: qpslide.slide(v, A, b))
    many = outcome(lambda: qpslide.slide(v, A * copies, b * copies))
    kind = [o if isinstance(o, type) else "answer" for o in (once, many)]
    assert kind[0] == kind[1], kind
