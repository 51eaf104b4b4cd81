"""rliable's stratified bootstrap with the statistic evaluated on all replications at once.

:func:`rliable.library.get_interval_estimates` calls the statistic once per replication (a
Mann-Whitney test per task per replication for the probability of improvement), which made the
benchmark's statistics take longer than its episodes. Here rliable's own resampler
(``StratifiedBootstrap`` / ``StratifiedIndependentBootstrap``, drawing from NumPy's global
generator) gives the same resamples in the same order; they are stacked along a leading
replication axis and the statistic is one array expression over them. The percentile interval is
arch's (``conf_int(method="percentile")``). ``tests/test_statistics.py`` checks the results against
``get_interval_estimates`` for each statistic.

Each statistic takes arrays of shape ``(reps, runs, tasks)`` and returns ``(reps, k)``.
"""

from __future__ import annotations

import numpy as np
from scipy import stats

CHUNK = 2**24  # pairwise differences held at once by improvement_probability


def iqm_and_gap(x: np.ndarray) -> np.ndarray:
    """IQM (25 % trimmed mean over runs and tasks) and optimality gap (gamma = 1): rliable's
    ``aggregate_iqm`` and ``aggregate_optimality_gap``."""
    flat = x.reshape(x.shape[0], -1)
    iqm = stats.trim_mean(flat, proportiontocut=0.25, axis=1)
    gap = 1.0 - np.mean(np.minimum(flat, 1.0), axis=1)
    return np.stack([iqm, gap], axis=1)


def improvement_probability(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) per task (the Mann-Whitney U of X over Y, divided by runs_x * runs_y; 0.5 where the
    two columns are equal), averaged over tasks: rliable's ``probability_of_improvement``."""
    step = max(1, CHUNK // max(1, x[0].size * y.shape[1]))
    u = np.concatenate([_u_statistic(x[i : i + step], y[i : i + step]) for i in range(0, len(x), step)])
    p = u / (x.shape[1] * y.shape[1])
    if x.shape[1] == y.shape[1]:
        p = np.where(np.all(x == y, axis=1), 0.5, p)
    return np.mean(p, axis=1)[:, None]


def _u_statistic(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mann-Whitney U of X over Y per replication and task: pairs with x > y, plus half the ties."""
    diff = x[:, :, None, :] - y[:, None, :, :]  # (reps, runs_x, runs_y, tasks)
    return (diff > 0).sum(axis=(1, 2)) + 0.5 * (diff == 0).sum(axis=(1, 2))


def score_distribution(taus) -> callable:
    """The fraction of scores above each tau (rliable's ``score_distributions``)."""
    taus = np.asarray(taus, dtype=float)

    def profile(x: np.ndarray) -> np.ndarray:
        flat = x.reshape(x.shape[0], -1)
        return np.mean(flat[:, :, None] > taus, axis=1)

    return profile


def interval_estimates(scores, statistic, reps: int, size: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """``(point, ci)`` of ``statistic`` on ``scores`` (one ``(runs, tasks)`` matrix, or a tuple of
    them resampled independently) as rliable's ``get_interval_estimates`` gives them: point of
    shape ``(k,)``, ci of shape ``(2, k)`` (lower, upper). Draws from NumPy's global generator."""
    from rliable.library import StratifiedBootstrap, StratifiedIndependentBootstrap

    args = tuple(scores) if isinstance(scores, tuple) else (scores,)
    args = tuple(np.asarray(a, dtype=float) for a in args)
    point = statistic(*(a[None] for a in args))[0]
    bs = StratifiedIndependentBootstrap(*args) if len(args) > 1 else StratifiedBootstrap(args[0])
    draws = [np.empty((reps, *a.shape)) for a in args]
    for r, (pos, _kw) in enumerate(bs.bootstrap(reps)):
        for d, a in zip(draws, pos):
            d[r] = a
    results = statistic(*draws)
    alpha = (1.0 - size) / 2
    lower, upper = np.percentile(results, [100 * alpha, 100 * (1.0 - alpha)], axis=0)
    return point, np.stack([lower, upper])
