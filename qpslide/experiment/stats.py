r"""Statistics of the simulated experiment: how big, not only whether.

For two conditions ``a`` and ``b`` (``stop`` and ``slide``) done by the same
participants, paired by participant (a participant's repeats averaged first):

* **Effect sizes with 95 % bootstrap confidence intervals**: the ratio of mean
  times :math:`\bar t_a / \bar t_b` and the mean paired differences of time
  and of the error score, each with a percentile interval from
  :data:`BOOTSTRAP` resamples of the *pairs* (participants), seeded.
* **Paired Wilcoxon signed-rank test** (``scipy.stats.wilcoxon``), one-tailed,
  ``a`` above ``b``: the test the paired design calls for.
* **Mann-Whitney U** (``scipy.stats.mannwhitneyu``), one-tailed, as the paper
  reports it (it ignores the pairing).
* **Complete separation**: when every ``a`` is above every ``b``, Mann-Whitney's
  p is at its floor and says only how many were run; the summary notes it. The
  floor is computed, not quoted: the p of the same test on the same pooled
  values split at their median (the top ``n`` as ``a``), so it counts the
  run's ties. Without ties scipy is exact up to 8 per group
  (:math:`1 / \binom{2n}{n}`, 7.8e-5 at n = 8) and uses the normal
  approximation above (8.2e-6 at n = 13; the exact floor there would be
  9.6e-8); ties, such as time-outs all at 150 s, lower it further.

Times of trials not completed count at the time-out (flagged, never left out):
they were at least that slow, and leaving them out would flatter the slower
condition.
"""

from __future__ import annotations

import numpy as np

#: Bootstrap resamples per interval.
BOOTSTRAP = 2000


def bootstrap_ci(
    values: np.ndarray, statistic, rng: np.random.Generator, level: float = 0.95
) -> tuple[float, float] | None:  # type: ignore[no-untyped-def]
    """Percentile interval of ``statistic`` over resamples of the rows of ``values``.

    Args:
        values: Shape (n, k): one row per pair (participant), resampled together.
        statistic: Maps an array of shape (B, n, k) to shape (B,).
        rng: Seeded generator.
        level: Coverage of the interval.

    Returns:
        ``(low, high)``, or None with fewer than 2 rows.
    """
    n = len(values)
    if n < 2:
        return None
    idx = rng.integers(0, n, size=(BOOTSTRAP, n))
    stats = statistic(values[idx])
    stats = stats[np.isfinite(stats)]
    if not stats.size:
        return None
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(stats, [tail, 100 - tail])
    return float(low), float(high)


def mean_ci(values: np.ndarray, rng: np.random.Generator) -> dict:
    """Mean, sd and 95 % bootstrap interval of the mean of ``values`` (n,)."""
    v = np.asarray(values, dtype=float)
    ci = bootstrap_ci(v[:, None], lambda s: s[:, :, 0].mean(axis=1), rng)
    return {
        "mean": float(v.mean()) if v.size else None,
        "sd": float(v.std(ddof=1)) if v.size > 1 else None,
        "ci95": list(ci) if ci else None,
    }


def compare(
    a_time: np.ndarray,
    b_time: np.ndarray,
    a_err: np.ndarray,
    b_err: np.ndarray,
    rng: np.random.Generator,
) -> dict:
    """Condition ``a`` against ``b``, paired row by row (same participant).

    Args:
        a_time: Times [s] under ``a``, shape (n,), one per pair (time-outs at
            the time-out).
        b_time: Times [s] under ``b`` of the same pairs, shape (n,).
        a_err: Error scores (or collisions) under ``a``, shape (n,).
        b_err: The same under ``b``, shape (n,).
        rng: Seeded generator of the bootstrap.

    Returns:
        ``time_ratio`` and its ``time_ratio_ci95``, ``time_difference_s`` and
        ``..._ci95``, ``error_difference`` and ``..._ci95``, the one-tailed p of
        ``wilcoxon_time_p`` / ``wilcoxon_error_p`` (paired, None if
        undefined) and ``mann_whitney_time_p``, ``separated`` (every ``a``
        slower than every ``b``), ``mann_whitney_floor`` (the smallest p
        Mann-Whitney gives on these pooled values), ``n``.
    """
    from scipy.stats import mannwhitneyu, wilcoxon

    a_t, b_t = np.asarray(a_time, float), np.asarray(b_time, float)
    a_e, b_e = np.asarray(a_err, float), np.asarray(b_err, float)
    pairs = np.column_stack([a_t, b_t, a_e, b_e])
    n = len(pairs)
    out: dict = {"n": n}
    out["time_ratio"] = float(a_t.mean() / b_t.mean())
    ci = bootstrap_ci(
        pairs, lambda s: s[:, :, 0].mean(axis=1) / s[:, :, 1].mean(axis=1), rng
    )
    out["time_ratio_ci95"] = list(ci) if ci else None
    out["time_difference_s"] = float((a_t - b_t).mean())
    ci = bootstrap_ci(pairs, lambda s: (s[:, :, 0] - s[:, :, 1]).mean(axis=1), rng)
    out["time_difference_s_ci95"] = list(ci) if ci else None
    out["error_difference"] = float((a_e - b_e).mean())
    ci = bootstrap_ci(pairs, lambda s: (s[:, :, 2] - s[:, :, 3]).mean(axis=1), rng)
    out["error_difference_ci95"] = list(ci) if ci else None
    out["wilcoxon_time_p"] = _wilcoxon(a_t - b_t, wilcoxon)
    out["wilcoxon_error_p"] = _wilcoxon(a_e - b_e, wilcoxon)
    out["mann_whitney_time_p"] = (
        float(mannwhitneyu(a_t, b_t, alternative="greater").pvalue) if n else None
    )
    out["separated"] = bool(n and a_t.min() > b_t.max())
    pooled = np.sort(np.concatenate([a_t, b_t]))  # the same values, separated
    out["mann_whitney_floor"] = (
        float(mannwhitneyu(pooled[n:], pooled[:n], alternative="greater").pvalue)
        if n
        else None
    )
    return out


def _wilcoxon(differences: np.ndarray, wilcoxon) -> float | None:  # type: ignore[no-untyped-def]
    """One-tailed p of the signed-rank test (None: fewer than 2 non-zero pairs)."""
    if np.count_nonzero(differences) < 2:
        return None
    return float(wilcoxon(differences, alternative="greater").pvalue)
