"""Random and adversarial sliding problems shared by the tests (seeded numpy)."""

from __future__ import annotations

import numpy as np


def random_instance(rng: np.random.Generator, n: int | None = None, m_max: int = 30):
    """One problem (A, b, v_u), sometimes adversarial.

    Normals are Gaussian or small integers, each row scaled by 10^U(-3, 3); some
    rows are exact duplicates, positive multiples or negations of others. Offsets
    are zero, non-positive, or mixed with positive entries (then the set may be
    empty). v_u is scaled by 10^U(-3, 3).
    """
    n = int(rng.choice([2, 3])) if n is None else n
    m = int(rng.integers(1, m_max + 1))
    if rng.random() < 0.3:
        A = rng.integers(-3, 4, size=(m, n)).astype(float)
        A[np.all(A == 0, axis=1), 0] = 1.0
    else:
        A = rng.standard_normal((m, n))
    for i in range(1, m):
        if rng.random() < 0.15:
            j = int(rng.integers(0, i))
            A[i] = A[j] * rng.choice([1.0, -1.0, 2.5, -0.1])
    A *= 10.0 ** rng.uniform(-3, 3, size=(m, 1))
    v_scale = 10.0 ** rng.uniform(-3, 3)
    v_u = rng.standard_normal(n) * v_scale
    kind = rng.choice(["zero", "nonpositive", "mixed"], p=[0.5, 0.3, 0.2])
    norms = np.linalg.norm(A, axis=1)
    if kind == "zero":
        b = np.zeros(m)
    elif kind == "nonpositive":
        b = -rng.exponential(v_scale, m) * norms
    else:
        b = rng.normal(-0.5 * v_scale, v_scale, m) * norms
    return A, b, v_u


#: Backend failures known and bounded (each is caught and never returned): the
#: message a backend's failure must contain to be one of them.
KNOWN_FAILURES = {
    # quadprog's dual method gives up on degenerate cones (repeated rows)
    "quadprog": "constraints are inconsistent",
    "qpsolvers:quadprog": "constraints are inconsistent",
    # through qpsolvers, ProxQP stops after a few iterations on some feasible
    # planar sets with many rows (found=False; 2 in 500 here); natively it does not
    "qpsolvers:proxqp": "found no solution",
}
