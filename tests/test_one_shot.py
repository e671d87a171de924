"""The one-shot calls' float paths give what the general paths give, errors too.

``slide(v, A, b)`` reads plain input on Python floats (``plain_unit_rows``) and
never builds a ``HalfSpaces``; ``solve()`` on a built problem stays on floats
too. Both fall back to the general path (``HalfSpaces`` and numpy) on anything
they do not vouch for; ``FAST_MAX_ROWS = 0`` forces that path everywhere, so
each test runs both and compares: the same velocity, or the same error (class,
argument and message).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from instances import random_instance

import qpslide
from qpslide import HalfSpaces, sliding
from qpslide.halfspaces import plain_unit_rows
from qpslide.methods import enumeration


def outcome(call):  # type: ignore[no-untyped-def]
    """The answer of ``call()``, or its qpslide error as (class, argument, text)."""
    try:
        return call()
    except qpslide.QPSlideError as err:
        return (type(err), getattr(err, "argument", None), str(err))


def both_paths(monkeypatch, call):  # type: ignore[no-untyped-def]
    """``call()``'s outcome by the float path, then by the general path."""
    fast = outcome(call)
    with monkeypatch.context() as patch:
        patch.setattr(sliding.floats, "FAST_MAX_ROWS", 0)
        # the patch bites:
        assert sliding.floats.slide_floats([1.0, 0.0], [[1.0, 0.0]], None) is None
        general = outcome(call)
    return fast, general


def assert_same(fast, general, scale=1.0):  # type: ignore[no-untyped-def]
    if isinstance(general, tuple):  # an error: the same one
        assert fast == general
        return
    assert isinstance(fast, np.ndarray), fast
    assert fast.dtype == np.float64 and fast.shape == general.shape
    # the unit rows may differ by an ulp (Python sums the squares in order)
    np.testing.assert_allclose(fast, general, rtol=0, atol=1e-14 * scale)


def test_plain_unit_rows_are_the_constructors():
    rng = np.random.default_rng(5)
    for _ in range(500):
        A, b, _ = random_instance(rng, m_max=16)
        if rng.random() < 0.3:
            b = None
        expected = HalfSpaces(A, b).python_rows()
        for normals, offsets in (
            (A, b),
            (A.tolist(), None if b is None else b.tolist()),
            (tuple(map(tuple, A.tolist())), None if b is None else tuple(b.tolist())),
        ):
            rows, unit_b, demand, homogeneous = plain_unit_rows(
                normals, offsets, A.shape[1]
            )
            np.testing.assert_allclose(rows, expected[0], rtol=0, atol=3e-16)
            np.testing.assert_allclose(
                unit_b, expected[1], rtol=4e-16, atol=0, equal_nan=False
            )
            assert math.isclose(demand, expected[2], rel_tol=4e-16)
            assert homogeneous == expected[3]


def test_integer_rows_and_offsets_are_read_as_floats():
    got = plain_unit_rows([[3, 0, 4], [0, 2, 0]], [5, -2], 3)
    assert got == ([(0.6, 0.0, 0.8), (0.0, 1.0, 0.0)], [1.0, -1.0], 1.0, False)
    assert plain_unit_rows([[1, 1]], None, 2) == (
        [(1 / math.sqrt(2), 1 / math.sqrt(2))],
        [0.0],
        0.0,
        True,
    )


def test_slide_equals_the_general_path(monkeypatch):
    rng = np.random.default_rng(17)
    for k in range(400):
        A, b, v_u = random_instance(rng, m_max=30)
        form = k % 3  # arrays, lists, lists without offsets when b = 0
        if form == 0:
            args = (v_u, A, b)
        elif form == 1:
            args = (v_u.tolist(), A.tolist(), b.tolist())
        else:
            args = (v_u.tolist(), A.tolist(), None if not b.any() else b.tolist())
        fast, general = both_paths(monkeypatch, lambda a=args: qpslide.slide(*a))
        assert_same(fast, general, max(1.0, float(np.abs(v_u).max())))


def test_slide_answers_on_floats(monkeypatch):
    # the float path really answers ordinary calls: no HalfSpaces is built
    cases = [
        ([-1.0, 0.5, 0.2], [[1.0, 0.0, 0.0]], None),
        ([-1, 1, 0], [[1, 0, 0], [-1, 1, 0]], [0, -0.5]),
        (np.array([-1.0, -2.0, 0.5]), np.array([[1.0, 0, 0], [-1, 1, 0]]), None),
        ((-1.0, 1.0), ((1.0, 0.0),), (0.0,)),
    ]
    expected = [qpslide.solve(HalfSpaces(A, b), v).velocity for v, A, b in cases]

    def refuse(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("the general path was taken")

    monkeypatch.setattr(sliding.general, "HalfSpaces", refuse)
    for (v_u, A, b), v in zip(cases, expected, strict=True):
        np.testing.assert_allclose(qpslide.slide(v_u, A, b), v, atol=1e-15)


NAN, INF = math.nan, math.inf

#: Bad or unusual input: the float path must refuse it (None) and the general
#: path decide, so both give the same error, or the same answer.
UNUSUAL = [
    ([NAN, 0.0, 0.0], [[1.0, 0.0, 0.0]], None),
    ([INF, 0.0, 0.0], [[1.0, 0.0, 0.0]], None),
    ([0.0, 0.0, -INF], [[1.0, 0.0, 0.0]], None),
    ([1e308, 1e308, 1e308], [[1.0, 0.0, 0.0]], None),  # finite, its sum is not
    ([-1e155, 0.0, 0.0], [[1.0, 0.0, 0.0]], None),  # |v|^2 overflows
    ([-1e150, 0.0, 0.0], [[1.0, 0.0, 0.0]], None),  # beyond MAX_SCALE
    ([-(10**400), 0, 0], [[1, 0, 0]], None),  # an int beyond the floats
    ([0.0, 0.0, 0.0], [[NAN, 0.0, 0.0]], None),
    ([0.0, 0.0, 0.0], [[1.0, INF, 0.0]], None),
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], [NAN]),
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], [-INF]),
    ([-1.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], [1e151]),  # a demand beyond MAX_SCALE
    ([-1.0, 0.0, 0.0], [[1e-12, 0.0, 0.0]], [1e300]),  # b / |a| overflows
    ([0.0, 0.0, 0.0], [[0.0, 0.0, 0.0]], None),  # a zero normal
    ([0.0, 0.0, 0.0], [[1e-13, 0.0, 0.0]], None),  # shorter than MIN_NORMAL_NORM
    ([0.0, 0.0, 0.0], [[1e-200, 0.0, 0.0]], None),  # its square underflows
    ([-1.0, 0.0, 0.0], [[1e200, 0.0, 0.0]], None),  # its square overflows: hypot
    ([0.0, 0.0, 0.0], [[1.5e308, 1.5e308, 0.0]], None),  # |a| overflows
    ([0.0, 0.0, 0.0], [[1, 0, 10**400]], None),
    ([0.0, 0.0], [[1.0, 0.0, 0.0]], None),  # v of another length
    ([0.0, 0.0, 0.0], [[1.0, 0.0]], None),
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0], [1.0, 0.0]], None),  # ragged
    ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], None),  # 1-D normals
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], [0.0, 0.0]),  # offsets' length
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], 0.0),  # a scalar offset
    ([0.0, 0.0, 0.0], [["a", 0.0, 0.0]], None),
    ([0.0, 0.0, 0.0], ["abc"], None),
    ([0.0, 0.0, 0.0], [{1.0, 2.0, 3.0}], None),  # a set: no order
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], ["0"]),
    ([[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]], None),  # 2-D v
    ("abc", [[1.0, 0.0, 0.0]], None),
    ([1j, 0.0, 0.0], [[1.0, 0.0, 0.0]], None),
    ([0.0, 0.0, 0.0], [[1j, 0.0, 0.0]], None),
    ([True, False, 0.0], [[1.0, 0.0, 0.0]], None),  # bools: numpy reads them
    ([-1.0, 0.0, 0.0], [[True, 0, 0]], [False]),
    ([np.float64(-1.0), 0.0, 0.0], [[np.float32(1.0), 0.0, 0.0]], [np.int64(0)]),
    (np.array([-1.0, 0.0, 0.0], dtype=np.float32), np.eye(3, dtype=np.int64), None),
    (np.array([-1.0, 0.0, 0.0]), np.eye(3).T, np.zeros(3)),  # not contiguous
    (np.array([-1.0, 0.0, 0.0]), np.eye(3)[:, :2], None),  # (3, 2) rows
    (np.array([-1.0, 0.0, 0.0]), np.eye(3)[None], None),  # 3-D normals
    (np.array([-1.0, 0.0, 0.0]), np.eye(3), np.zeros((3, 1))),
    (np.array([-1.0, 0.0, 0.0]), np.eye(3), np.zeros(3, dtype=np.float32)),
    ([-1.0, 0.0, 0.0, 0.0], np.eye(4), None),  # the enumeration: R^2, R^3 only
    ([-1.0], [[1.0]], None),
    ([-1.0, 0.0, 0.0], np.zeros((0, 3)), None),  # no rows
    ([-1.0, 0.0, 0.0], [], None),
    ([0.0, 0.0, 0.0], [[1.0, 0.0, 0.0]], None),  # a zero velocity
    ([1e-300, 0.0, 0.0], [[-1.0, 0.0, 0.0]], None),  # a tiny one: rescaled
    ([-1.0, 0.0, 0.0], [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], [0.5, 0.5]),  # empty
    ([-1.0, 0.0, 0.0], [[1.0, 0, 0], [0, 0, 1]], [0.0, -1e9]),  # set aside
    ([0.0, 0.0, 0.01], [[1, 0, 0], [-1, 1e-3, 0], [0, -1, 1]], [0.01, 0, -5]),
    ([0.1] * 3, [[1.0, 0.0, 0.0]] * 65, None),  # beyond FAST_MAX_ROWS
    (iter([1.0, 0.0, 0.0]), [[1.0, 0.0, 0.0]], None),
    ([1.0, 0.0, 0.0], iter([[1.0, 0.0, 0.0]]), None),
    ([1.0, 0.0, 0.0], [iter([1.0, 0.0, 0.0])], None),
    (None, [[1.0, 0.0, 0.0]], None),
    ([1.0, 0.0, 0.0], None, None),
]


@pytest.mark.parametrize(("v_u", "A", "b"), UNUSUAL)
def test_unusual_input_gives_the_general_paths_error_or_answer(monkeypatch, v_u, A, b):
    fast, general = both_paths(monkeypatch, lambda: qpslide.slide(v_u, A, b))
    assert_same(fast, general)


@pytest.mark.parametrize(("v_u", "A", "b"), UNUSUAL)
def test_solve_on_unusual_input_gives_the_general_paths_outcome(monkeypatch, v_u, A, b):
    try:
        problem = HalfSpaces(A, b)
    except qpslide.QPSlideError:
        return  # the constructor's error: the same on every path
    fast, general = both_paths(
        monkeypatch, lambda: qpslide.solve(problem, v_u).velocity
    )
    assert_same(fast, general)


def test_the_float_path_lets_no_violating_answer_out(monkeypatch):
    # the gate runs on the float path too: a kernel answer that violates a
    # row is never returned (the general path's gate raises)
    wrong = (-0.5, 0.0, 0.0)
    monkeypatch.setattr(enumeration, "project3", lambda *args: wrong)
    with pytest.raises(qpslide.SolverFailedError, match="violates a row"):
        qpslide.slide([-1.0, 0.0, 0.0], [[1.0, 0.0, 0.0]])
    with pytest.raises(qpslide.SolverFailedError, match="violates a row"):
        qpslide.solve(HalfSpaces([[1.0, 0.0, 0.0]]), [-1.0, 0.0, 0.0])
