"""SlidingResult: diagnostics built when read are the ones built eagerly.

The one-shot calls hand the result what the solve already had (the active
indices, the problem's labels, the user's floats); ``active_labels``, the
``v_user`` array and ``modified`` are derived on first read. They must be
what the general path (numpy, built eagerly) reports, and the record must stay
immutable and independent of the caller's objects.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from instances import random_instance

import qpslide
from qpslide import HalfSpaces, sliding
from qpslide.result import SlidingResult


def diagnostics(result: SlidingResult) -> tuple:  # type: ignore[type-arg]
    return (
        result.velocity.tolist(),
        result.v_user.tolist(),
        result.active,
        result.active_labels,
        result.method,
        result.solver,
        result.modified,
        result.fallback,
        result.fallback_reason,
        result.relaxation,
    )


def test_the_float_path_reports_what_the_general_path_reports(monkeypatch):
    rng = np.random.default_rng(11)
    checked = 0
    for k in range(300):
        A, b, v_u = random_instance(rng, m_max=12)
        labels = [f"limit {i}" for i in range(len(b))]
        problem = HalfSpaces(A, b, labels)
        v_user = v_u.tolist() if k % 2 else v_u
        try:
            fast = qpslide.solve(problem, v_user)
        except qpslide.QPSlideError:
            continue
        with monkeypatch.context() as patch:
            patch.setattr(sliding.floats, "FAST_MAX_ROWS", 0)
            assert sliding.floats.enumerate_fast(problem, v_user) is None
            general = qpslide.solve(problem, v_user)
        np.testing.assert_allclose(fast.velocity, general.velocity, atol=1e-12)
        assert diagnostics(fast)[1:] == diagnostics(general)[1:]
        assert isinstance(fast.v_user, np.ndarray) and fast.v_user.dtype == float
        checked += 1
    assert checked > 200


def test_the_result_does_not_follow_the_callers_list():
    v_user = [-1.0, 0.5, 0.0]
    result = qpslide.solve(HalfSpaces([[1.0, 0.0, 0.0]]), v_user)
    v_user[0] = 7.0  # after the call, before v_user is first read
    assert result.v_user.tolist() == [-1.0, 0.5, 0.0]
    assert result.active_labels == ("row 0",) and result.modified


def test_the_result_is_immutable_and_pickles():
    result = qpslide.solve(
        HalfSpaces([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], labels=["wall", "table"]),
        [-1.0, -1.0, 0.2],
    )
    for name in ("velocity", "v_user", "active", "active_labels", "modified"):
        with pytest.raises(AttributeError):
            setattr(result, name, None)
    with pytest.raises(AttributeError):
        result.anything = 1  # type: ignore[attr-defined]
    for clone in (
        pickle.loads(pickle.dumps(result)),
        copy.copy(result),
        copy.deepcopy(result),
    ):
        assert diagnostics(clone) == diagnostics(result)
    assert result.active_labels == ("wall", "table")
    np.testing.assert_array_equal(result.removed, [-1.0, -1.0, 0.0])


def test_the_eager_constructor_still_works():
    # every field given, as the frozen dataclass took them
    result = SlidingResult(
        velocity=np.zeros(3),
        v_user=np.ones(3),
        active=(0,),
        active_labels=("a",),
        method="qp",
        solver="daqp",
        modified=True,
        certificate=None,
        fallback=True,
        fallback_reason="rejected",
        relaxation=None,
    )
    assert result.active_labels == ("a",) and result.modified and result.fallback
    assert "fallback=True" in repr(result)
    lazy = SlidingResult(
        np.zeros(3), (0.0, 0.0, 0.0), [1], None, "enumeration", labels=("x", "y")
    )
    assert lazy.active == (1,) and lazy.active_labels == ("y",)
    assert not lazy.modified and not lazy.fallback
