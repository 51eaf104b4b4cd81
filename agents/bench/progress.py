"""The benchmark's progress bar: episodes weighted by their expected cost, so that its estimate of
the time left stays steady while cheap baselines and costly agents alternate.

An episode's cost is its length times its controller's cost per simulated second
(:data:`COST_PER_SECOND`, measured on the shipped run: the mean ``wall_s`` per controller in
docs/benchmark/episodes.csv, 200 s episodes, one torch thread). The zero controller and a torch
agent differ by a factor 30 there, and the jobs run controller by controller, so a bar that counts
episodes swung between 9 minutes and 2 hours. The bar shows the episodes done; its rate and time
left are in cost (smoothing 0: the average over the run).
"""

from __future__ import annotations

#: wall seconds per simulated second on the shipped run (mean wall_s / 200 s per controller)
COST_PER_SECOND = {
    "zero": 0.08 / 200,
    "pd": 0.10 / 200,
    "ftc": 0.31 / 200,
    "ftc-table1": 0.31 / 200,
    "ppo": 1.36 / 200,
    "ppo_known": 1.06 / 200,
    "ppo_lstm": 1.66 / 200,
    "ppo_rma": 2.24 / 200,
    "ppo_sign": 2.96 / 200,
    "ppo_student": 0.55 / 200,
    "sac": 1.63 / 200,
    "sac_known": 1.08 / 200,
    "sac_sign": 1.62 / 200,
    "sac_sign_sbx": 2.91 / 200,
}
#: a run folder or your own controller: about a torch agent's cost
OTHER_COST_PER_SECOND = 1.5 / 200


def expected_cost(job) -> float:
    """Expected wall seconds of one episode (``job``: controller, episode_seconds)."""
    return COST_PER_SECOND.get(job.controller, OTHER_COST_PER_SECOND) * float(job.episode_seconds)


class EpisodeProgress:
    """tqdm bar over the jobs' expected cost; ``update(job)`` when one finishes."""

    def __init__(self, jobs, done_keys, key, disable: bool = False, desc: str = "benchmark"):
        from tqdm import tqdm

        self.n_total = len(jobs)
        done = [j for j in jobs if key(j) in done_keys]
        self.n_done = len(done)
        total = sum(expected_cost(j) for j in jobs)
        self.bar = tqdm(
            total=total,
            initial=sum(expected_cost(j) for j in done),
            desc=desc,
            disable=disable,
            smoothing=0,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}<{remaining}]",
        )
        self._show()

    def _show(self) -> None:
        self.bar.set_postfix_str(f"{self.n_done}/{self.n_total} episodes", refresh=False)

    def update(self, job) -> None:
        self.n_done += 1
        self._show()
        self.bar.update(expected_cost(job))

    def close(self) -> None:
        self.bar.close()
