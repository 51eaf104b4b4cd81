"""The benchmark's progress estimate is steady: episodes weighted by their expected cost
(agents.bench.progress), checked on the shipped run's own episode times (docs/benchmark/)."""

import csv
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _shipped_jobs():
    from agents.bench.benchmark import Job, suite_seeds
    from riser_gym.scenarios import suite_episode_seconds

    s = json.loads((ROOT / "docs" / "benchmark" / "run.json").read_text())
    with open(ROOT / "docs" / "benchmark" / "episodes.csv", newline="") as f:
        wall = {
            (r["controller"], r["scenario"], int(r["seed"])): float(r["wall_s"]) for r in csv.DictReader(f)
        }
    jobs = [
        Job(c, sc, seed, suite_episode_seconds(sc, s["episode_seconds"]))
        for sc in s["scenarios"]
        for c in s["controllers"]
        for seed in suite_seeds(sc, s["seeds"])
    ]
    return jobs, np.array([wall[j.controller, j.scenario, j.seed] for j in jobs])


def _ema_total(dn, dt, alpha=0.3):
    """tqdm's default estimate of the total time (smoothing 0.3: an EMA of the recent rate)."""
    out, ema_n, ema_t, n, t = [], 0.0, 0.0, 0.0, 0.0
    for a, b in zip(dn, dt):
        ema_n, ema_t = alpha * a + (1 - alpha) * ema_n, alpha * b + (1 - alpha) * ema_t
        n, t = n + a, t + b
        out.append(t + (dn.sum() - n) * ema_t / ema_n)
    return np.array(out)


def test_weighted_progress_predicts_the_time_left_of_the_shipped_run():
    """Run in the benchmark's job order, the estimated total time from 10 % on stays within 25 %
    of the true total when episodes are weighted by expected cost and averaged over the run (the
    bar's settings); counted as episodes with tqdm's default smoothing it swings by more than a
    factor 3 (the issue's 9 min to 2 h)."""
    from agents.bench.progress import expected_cost

    jobs, wall = _shipped_jobs()
    elapsed = np.cumsum(wall)
    later = elapsed >= 0.1 * elapsed[-1]
    cost = np.cumsum([expected_cost(j) for j in jobs])
    weighted = elapsed / (cost / cost[-1]) / elapsed[-1]
    counted = _ema_total(np.ones(len(jobs)), wall) / elapsed[-1]
    assert 0.75 < weighted[later].min() and weighted[later].max() < 1.25
    assert counted[later].max() / counted[later].min() > 3


def test_progress_bar_counts_episodes_and_resumes(capsys):
    from agents.bench.benchmark import Job, episode_key
    from agents.bench.progress import EpisodeProgress, expected_cost

    jobs = [Job(c, "paper", s, 60.0) for c in ("zero", "ppo_sign", "mine:P") for s in (0, 1)]
    done = {episode_key(jobs[0])}
    bar = EpisodeProgress(jobs, done, episode_key)
    assert bar.n_done == 1 and bar.bar.n == expected_cost(jobs[0])
    bar.update(jobs[2])
    assert bar.bar.n == expected_cost(jobs[0]) + expected_cost(jobs[2])
    bar.close()
    err = capsys.readouterr().err
    assert "2/6 episodes" in err
    assert expected_cost(jobs[2]) > 5 * expected_cost(jobs[0])  # an agent costs several baselines
