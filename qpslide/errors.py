"""Exceptions raised by qpslide.

Every error the library raises on purpose derives from :class:`QPSlideError`, so a
controller can catch one type. Each subclass carries the data that went wrong
(which rows, which solver, which value) as attributes, and its message says what to
do about it.
"""

from __future__ import annotations

from collections.abc import Sequence


class QPSlideError(Exception):
    """Root of every exception raised by qpslide."""


class InvalidInputError(QPSlideError, ValueError):
    """An argument has the wrong shape, a non-finite entry or a meaningless value.

    Attributes:
        argument: Name of the offending argument (``"normals"``, ``"q"`` ...).
    """

    def __init__(self, argument: str, message: str) -> None:
        super().__init__(f"{argument}: {message}")
        self.argument = argument


class UnknownMethodError(QPSlideError, ValueError):
    """The requested sliding method does not exist.

    Attributes:
        method: The name that was asked for.
        known: The names that exist.
    """

    def __init__(self, method: str, known: Sequence[str]) -> None:
        super().__init__(
            f"unknown method {method!r}; choose one of {', '.join(map(repr, known))}"
        )
        self.method = method
        self.known = tuple(known)


class UnknownSolverError(QPSlideError, ValueError):
    """The requested QP solver is not one qpslide or qpsolvers knows.

    Attributes:
        solver: The name that was asked for.
        known: Names qpslide accepts.
    """

    def __init__(self, solver: str, known: Sequence[str]) -> None:
        super().__init__(
            f"unknown QP solver {solver!r}; known solvers: {', '.join(known)}"
        )
        self.solver = solver
        self.known = tuple(known)


class SolverNotInstalledError(QPSlideError, ImportError):
    """A known QP solver was requested but its Python package is not installed.

    Attributes:
        solver: The solver's name.
        install: The pip command that installs it.
    """

    def __init__(self, solver: str, install: str, installed: Sequence[str]) -> None:
        super().__init__(
            f"QP solver {solver!r} is not installed; install it with `{install}` "
            f"(installed solvers: {', '.join(installed) or 'none'})"
        )
        self.solver = solver
        self.install = install


class SolverFailedError(QPSlideError, RuntimeError):
    """A QP backend failed, or returned an answer that did not pass the check.

    Raised only when the exact fallback is disabled or impossible (dimension other
    than 2 or 3). The rejected answer is never returned. The advice depends on
    what was tried: ``fallback=True`` is advised only when it was off and can
    help (the exact enumeration covers n = 2 and 3).

    Args:
        solver: The backend's (or method's) name.
        reason: What went wrong.
        fallback: Whether the exact fallback was enabled; ``None`` when it does
            not apply (or is not known).
        n: The problem's dimension, if known.
        advice: What to do, when the caller knows better than the defaults
            (the joint-space routes: their exact method is ``"active_set"``).

    Attributes:
        solver: The backend's name.
        reason: What went wrong (status, residual that failed ...).
        fallback: As given.
        n: As given.
    """

    def __init__(
        self,
        solver: str,
        reason: str,
        *,
        fallback: bool | None = None,
        n: int | None = None,
        advice: str | None = None,
    ) -> None:
        exact = n is None or n in (2, 3)  # can the enumeration answer?
        if advice is not None:  # the caller knows its routes (joint space)
            pass
        elif solver in ("enumeration", "paper", "active_set"):  # the gate refused it
            advice = (
                "this is a bug (or rounding on the edge of the floats' range): "
                "please report the problem"
            )
        elif fallback is False and exact:
            advice = (
                "Use method='enumeration' (n = 2 or 3), another solver, or "
                "fallback=True"
            )
        elif fallback is True and not exact:
            advice = (
                f"fallback=True was set, but the exact fallback covers n = 2 or 3 "
                f"only (n = {n}): use another solver"
            )
        elif not exact:
            advice = f"Use another solver (no exact route for n = {n})"
        else:
            advice = "Use method='enumeration' (n = 2 or 3) or another solver"
        methods = ("enumeration", "paper", "active_set")
        kind = "method" if solver in methods else "QP solver"
        super().__init__(f"{kind} {solver!r} failed: {reason}. {advice}")
        self.solver = solver
        self.reason = reason
        self.fallback = fallback
        self.n = n


class ConcurrentUseError(QPSlideError, RuntimeError):
    """An object made for one thread at a time was used by two threads at once.

    A :class:`~qpslide.SlidingController` (and the proximity state it keeps
    between ticks) refuses a second call while one is running instead of mixing
    the two calls' data. Scenes and robots may be shared; controllers may not:
    use one controller per thread.

    Attributes:
        what: The object that was in use (``"SlidingController"`` ...).
    """

    def __init__(self, what: str, message: str) -> None:
        super().__init__(f"{what}: {message}")
        self.what = what


class InfeasibleLimitationsError(QPSlideError):
    """No velocity satisfies every limitation ``a_i^T v >= b_i`` at once.

    This can only happen when some offsets are positive (a limitation asks the
    robot to move away). Pass ``on_infeasible="least_violation"`` to get the
    velocity that violates the set least instead.

    Attributes:
        rows: Indices of the rows that cannot be satisfied together.
        labels: Their labels.
        violation: Per-row violation ``max(0, b_i - a_i^T v)`` [same unit as b]
            of the least-violating velocity, for the rows in ``rows``.
    """

    def __init__(
        self,
        rows: Sequence[int],
        labels: Sequence[str],
        violation: Sequence[float],
    ) -> None:
        named = ", ".join(f"{i} ({lab})" for i, lab in zip(rows, labels, strict=True))
        super().__init__(
            f"the limitations are infeasible: rows {named} cannot hold together; "
            "lower their offsets or call with on_infeasible='least_violation'"
        )
        self.rows = tuple(rows)
        self.labels = tuple(labels)
        self.violation = tuple(violation)


class ConfigurationError(QPSlideError, ValueError):
    """A robot configuration is invalid (wrong size, outside the joint limits, NaN).

    Attributes:
        argument: The argument's name.
    """

    def __init__(self, argument: str, message: str) -> None:
        super().__init__(f"{argument}: {message}")
        self.argument = argument


class ModelError(QPSlideError):
    """A robot model could not be loaded or does not have what qpslide needs."""
